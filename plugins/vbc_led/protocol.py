"""The host side of the LED firmware's line protocol (docs/led-firmware.md): pure formatting
and parsing, no I/O, so it is testable alone and shared by the actuator and tools.

Commands are ASCII lines ``WORD [ARG...]\\n``; every command gets exactly one reply line
``OK WORD ...`` or ``ERR CODE message``; ``EVT ...`` lines arrive unasked (boot, schedule done).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

PROTO_VERSION = 1
LINE_MAX = 48
MAX_STEP_US = 2**31 - 1
ERROR_CODES = ("SYNTAX", "UNKNOWN", "RANGE", "STATE", "BUSY", "TOOLONG")


class LedActuatorError(RuntimeError):
    """Anything that went wrong talking to the LED (port, protocol, device error)."""


class LedProtocolError(LedActuatorError):
    """The device said something that is not this protocol (wrong firmware, line noise)."""


class LedDeviceError(LedActuatorError):
    """The device answered ``ERR CODE message``."""

    def __init__(self, code: str, message: str, command: str = "") -> None:
        self.code = code
        self.message = message
        self.command = command
        where = f" to {command!r}" if command else ""
        super().__init__(f"LED device error {code}{where}: {message}")


@dataclass(frozen=True)
class Reply:
    """One parsed line: ``kind`` is OK/ERR/EVT, ``word`` the reply word or error code."""

    kind: str
    word: str
    args: tuple[str, ...] = ()
    fields: dict[str, str] = field(default_factory=dict)
    text: str = ""


def format_command(word: str, *args: int | str) -> bytes:
    """One command line as bytes; refuses what the firmware would reject as too long."""
    line = " ".join([word, *(str(a) for a in args)])
    if len(line) > LINE_MAX:
        raise LedProtocolError(f"command line longer than {LINE_MAX} characters: {line[:20]}...")
    if not line.isascii() or "\n" in line or "\r" in line:
        raise LedProtocolError(f"command must be one ASCII line: {line!r}")
    return (line + "\n").encode("ascii")


def parse_reply(line: str) -> Reply:
    """Parse one reply line (without its newline)."""
    text = line.strip()
    parts = text.split()
    if len(parts) < 2 or parts[0] not in ("OK", "ERR", "EVT"):
        raise LedProtocolError(f"not a vbc_led reply: {text[:60]!r}")
    kind, word, rest = parts[0], parts[1], parts[2:]
    if kind == "ERR":
        message = text.split(None, 2)[2] if len(parts) > 2 else ""
        return Reply(kind, word, tuple(rest), {}, message)
    fields = dict(p.split("=", 1) for p in rest if "=" in p)
    return Reply(kind, word, tuple(p for p in rest if "=" not in p), fields, text)


def schedule_steps_us(steps: list[tuple[int, float]]) -> list[tuple[int, int]]:
    """``(level, seconds)`` steps -> ``(level, microseconds)`` for the firmware.

    Step boundaries are rounded as absolute times and then differenced, so rounding errors do
    not accumulate over a long schedule; equal neighbours are merged.
    """
    if not steps:
        raise LedProtocolError("an LED schedule needs at least one step")
    levels = [int(v) for v, _ in steps]
    if any(v not in (0, 1) for v in levels):
        raise LedProtocolError("LED step levels must be 0 or 1")
    durations = np.array([d for _, d in steps], dtype=np.float64)
    if np.any(~np.isfinite(durations)) or np.any(durations < 0):
        raise LedProtocolError("LED step durations must be finite and >= 0")
    edges = np.rint(np.concatenate(([0.0], np.cumsum(durations))) * 1e6).astype(np.int64)
    out: list[tuple[int, int]] = []
    for level, us in zip(levels, np.diff(edges).tolist(), strict=True):
        if us <= 0:
            continue
        if out and out[-1][0] == level:
            out[-1] = (level, out[-1][1] + us)
        else:
            out.append((level, us))
    if not out:
        raise LedProtocolError("the LED schedule is empty (all steps shorter than 1 us)")
    for _, us in out:
        if us > MAX_STEP_US:
            raise LedProtocolError(f"an LED step of {us} us exceeds the firmware's {MAX_STEP_US}")
    return out
