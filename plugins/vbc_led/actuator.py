"""The LED actuator: loads an LBC schedule into the vbc_led firmware over a serial port and
runs it. The port is opened with ``serial.serial_for_url`` so a device path, a pty or any
pyserial URL works. Every failure surfaces as a :class:`LedActuatorError` with one line saying
what happened (port missing, device gone mid-schedule, device error reply, no firmware).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import serial
from vbc_lbc.encoder import LedSchedule, encode
from vbc_lbc.params import LedParams

from .protocol import (
    PROTO_VERSION,
    LedActuatorError,
    LedDeviceError,
    LedProtocolError,
    Reply,
    format_command,
    parse_reply,
    schedule_steps_us,
)

log = logging.getLogger(__name__)

__all__ = [
    "LedActuator", "LedActuatorError", "LedDeviceError", "LedProtocolError", "LedSendResult"
]


class LedActuator:
    """One vbc_led device on ``port``. Use as a context manager or call :meth:`close`.

    ``timeout`` bounds every wait for a reply (s). Opening checks that the firmware answers
    ``PING`` and speaks protocol version 1 (a board that resets on open gets ``boot_wait`` s).
    ``log_path``: every schedule sent is also written there as a ``t,on`` CSV.
    """

    def __init__(
        self,
        port: str,
        baudrate: int = 115200,
        timeout: float = 2.0,
        *,
        boot_wait: float = 2.5,
        params: LedParams | None = None,
        log_path: str | None = None,
    ) -> None:
        self.port = port
        self.log_path = log_path
        self.timeout = float(timeout)
        self.params = params or LedParams()
        self._buf = bytearray()
        self._events: list[Reply] = []
        self._steps_us = 0  # total duration of the loaded schedule
        self.max_steps = 0  # from VERSION at the handshake
        try:
            self._ser = serial.serial_for_url(
                port, baudrate=baudrate, timeout=0.05, write_timeout=self.timeout
            )
        except (serial.SerialException, OSError, ValueError) as exc:
            raise LedActuatorError(f"cannot open LED port {port}: {exc}") from None
        try:
            self._handshake(boot_wait)
        except BaseException:
            self._ser.close()
            raise

    # -- lifecycle -------------------------------------------------------------------------

    def __enter__(self) -> LedActuator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the port (the LED keeps whatever the firmware does; stop() first to darken)."""
        try:
            self._ser.close()
        except (serial.SerialException, OSError):
            pass

    # -- line I/O --------------------------------------------------------------------------

    def _vanished(self, exc: BaseException) -> LedActuatorError:
        return LedActuatorError(f"LED port {self.port} vanished: {exc}")

    def _write(self, data: bytes) -> None:
        try:
            self._ser.write(data)
            self._ser.flush()
        except (serial.SerialException, OSError) as exc:
            raise self._vanished(exc) from None

    def _readline(self, deadline: float) -> str | None:
        """The next line from the device, or None once ``deadline`` (monotonic) has passed."""
        while True:
            nl = self._buf.find(b"\n")
            if nl >= 0:
                raw = bytes(self._buf[:nl])
                del self._buf[: nl + 1]
                return raw.decode("ascii", errors="replace").strip("\r")
            if time.monotonic() >= deadline:
                return None
            try:
                chunk = self._ser.read(max(1, self._ser.in_waiting))
            except (serial.SerialException, OSError) as exc:
                raise self._vanished(exc) from None
            self._buf.extend(chunk)

    def _next_reply(self, deadline: float, what: str) -> Reply | None:
        """The next OK/ERR reply; EVT lines are queued; None at the deadline."""
        while True:
            line = self._readline(deadline)
            if line is None:
                return None
            if not line.strip():
                continue
            reply = parse_reply(line)
            if reply.kind == "EVT":
                log.debug("LED event: %s", reply.text)
                self._events.append(reply)
                continue
            return reply

    def command(self, word: str, *args: int | str) -> Reply:
        """Send one command and return its ``OK`` reply; ``ERR`` raises :class:`LedDeviceError`."""
        data = format_command(word, *args)
        self._write(data)
        text = data.decode().strip()
        reply = self._next_reply(time.monotonic() + self.timeout, text)
        if reply is None:
            raise LedActuatorError(f"no reply from the LED on {self.port} to {text!r}")
        if reply.kind == "ERR":
            raise LedDeviceError(reply.word, reply.text, text)
        if reply.word != word.upper() and not (word.upper() == "PING" and reply.word == "PONG"):
            raise LedProtocolError(f"reply {reply.text!r} does not answer {text!r}")
        return reply

    def _handshake(self, boot_wait: float) -> None:
        """Wait for the firmware to answer PING (boards reset when the port opens)."""
        deadline = time.monotonic() + max(boot_wait, self.timeout)
        last = ""
        while time.monotonic() < deadline:
            self._write(b"\nPING\n")
            try:
                reply = self._next_reply(min(deadline, time.monotonic() + 0.5), "PING")
            except LedProtocolError as exc:
                last = str(exc)
                reply = None
            if reply is not None and reply.kind == "OK" and reply.word == "PONG":
                break
        else:
            detail = f" ({last})" if last else ""
            raise LedActuatorError(f"no vbc_led firmware answered on {self.port}{detail}")
        self._buf.clear()
        info = self.version()
        if info.get("proto") != str(PROTO_VERSION):
            raise LedProtocolError(
                f"LED firmware speaks protocol {info.get('proto')}, the host {PROTO_VERSION}"
            )
        self.max_steps = int(info.get("max_steps", "0"))

    # -- commands --------------------------------------------------------------------------

    def version(self) -> dict[str, str]:
        """``{'fw': ..., 'proto': ..., 'max_steps': ...}`` from the firmware."""
        return dict(self.command("VERSION").fields)

    def status(self) -> dict[str, str]:
        """``{'state': IDLE|LOADING|READY|RUNNING|DONE, 'loaded', 'expected', 'index', 'led'}``."""
        return dict(self.command("STATUS").fields)

    def load(self, schedule: LedSchedule) -> int:
        """Load ``schedule`` (acknowledged step by step); return the number of steps."""
        steps = schedule_steps_us(schedule.steps())
        if len(steps) > self.max_steps:
            raise LedActuatorError(
                f"schedule has {len(steps)} steps, the firmware holds at most {self.max_steps}"
            )
        self.command("LOAD", len(steps))
        for i, (level, us) in enumerate(steps):
            reply = self.command("STEP", level, us)
            if reply.args != (str(i),):
                raise LedProtocolError(f"step {i} acknowledged as {reply.text!r}")
        self._steps_us = sum(us for _, us in steps)
        return len(steps)

    def start(self) -> None:
        """Start the loaded schedule now."""
        self._events = [e for e in self._events if e.word != "DONE"]
        self.command("START")

    def wait(self, timeout: float | None = None) -> dict[str, str]:
        """Block until the firmware reports the schedule done; return the DONE fields."""
        limit = self._steps_us / 1e6 + self.timeout if timeout is None else timeout
        deadline = time.monotonic() + limit
        while True:
            for i, ev in enumerate(self._events):
                if ev.word == "DONE":
                    del self._events[i]
                    return dict(ev.fields)
            line = self._readline(deadline)
            if line is None:
                raise LedActuatorError(
                    f"the LED on {self.port} did not finish within {limit:.1f} s"
                )
            if line.strip():
                reply = parse_reply(line)
                if reply.kind != "EVT":
                    raise LedProtocolError(f"unexpected reply while running: {reply.text!r}")
                self._events.append(reply)

    def stop(self) -> None:
        """Stop a running schedule and turn the LED off."""
        self.command("STOP")

    def send(
        self,
        message: LedSchedule | Sequence[int],
        *,
        wait: bool = True,
        meta: dict[str, Any] | None = None,
    ) -> LedSendResult:
        """Send one session: a schedule, or LVUs encoded with this actuator's params.

        With ``wait`` the call returns when the LED is done; Ctrl-C stops the LED before
        propagating. ``meta`` (message text, LVUs) is carried into the result.
        """
        schedule = (
            message if isinstance(message, LedSchedule) else encode(list(message), self.params)
        )
        if self.log_path is not None:
            schedule.write_csv(self.log_path)
        n = self.load(schedule)
        self.start()
        result = LedSendResult(self.port, n, schedule.duration, None, dict(meta or {}))
        if not wait:
            return result
        try:
            done = self.wait()
        except KeyboardInterrupt:
            try:
                self.stop()
            finally:
                raise
        result.device_s = int(done.get("us", "0")) / 1e6
        return result


@dataclass
class LedSendResult:
    """What :meth:`LedActuator.send` did: steps loaded, nominal and device-measured duration."""

    port: str
    steps: int
    nominal_s: float
    device_s: float | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        out = {"actuator": "led", "port": self.port, "steps": self.steps,
               "nominal_s": round(self.nominal_s, 6)}
        if self.device_s is not None:
            out["device_s"] = round(self.device_s, 6)
        return {**out, **self.meta}
