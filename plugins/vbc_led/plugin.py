"""Registers the serial LED actuator (``vbc send --actuator led --port /dev/ttyACM0 MESSAGE``)."""

from __future__ import annotations

from typing import Any

from vbc_lbc.params import LedParams

from vbc_core.hookspecs import hookimpl
from vbc_core.interfaces import ActuatorSpec

from .actuator import LedActuator, LedActuatorError


def make_led_actuator(
    port: str | None = None,
    baudrate: int | None = None,
    timeout: float = 2.0,
    log: str | None = None,
    dry_run: bool | None = None,
    **led_options: Any,
) -> LedActuator:
    """Open the LED on ``port``; other options are :class:`LedParams` fields (pulse, ipi...).

    ``log`` also writes each schedule sent as a ``t,on`` CSV. Options meant for other
    actuators (``host``, ``window_pose``, ``out``) and ``dry_run`` are refused with a clear
    error rather than silently ignored.
    """
    foreign = sorted(k for k in led_options if k in ("host", "window_pose", "out"))
    if dry_run:
        foreign.append("dry_run")
    if foreign:
        raise LedActuatorError(
            f"the LED actuator does not take {', '.join(foreign)} (use vbc encode --led-schedule"
            " to see a schedule without a device)"
        )
    if not port:
        raise LedActuatorError("the LED actuator needs --port (e.g. /dev/ttyACM0)")
    params = LedParams.from_options(**led_options)
    return LedActuator(
        port, baudrate=baudrate or 115200, timeout=timeout, params=params, log_path=log
    )


@hookimpl
def vbc_actuators() -> list[ActuatorSpec]:
    return [
        ActuatorSpec(
            name="led",
            description="an LED on a serial microcontroller running the vbc_led firmware",
            modality="lbc",
            factory=make_led_actuator,
        )
    ]
