"""Registers the ``ur5e`` and ``sim`` actuators (motion-based communication)."""

from __future__ import annotations

from typing import Any

from vbc_core.hookspecs import hookimpl
from vbc_core.interfaces import ActuatorSpec


def _ur5e(**options: Any) -> Any:
    from .ur5e import UR5eActuator

    return UR5eActuator(**options)


def _sim(**options: Any) -> Any:
    from .sim_actuator import SimArmActuator

    return SimArmActuator(**options)


@hookimpl
def vbc_actuators() -> list[ActuatorSpec]:
    return [
        ActuatorSpec(
            name="ur5e",
            description="Universal Robots UR5e through ur_rtde (servoL at 500 Hz, pre-flight,"
            " safety gates; --dry-run needs no robot)",
            modality="mbc",
            factory=_ur5e,
        ),
        ActuatorSpec(
            name="sim",
            description="a UR5e motion model: same pre-flight, servo tracking with speed and"
            " acceleration limits; its TCP path goes to the camera simulator",
            modality="mbc",
            factory=_sim,
        ),
    ]
