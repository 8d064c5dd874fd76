"""The motion parameters shared by the MBC encoder, the simulator and the decoder.

One frozen dataclass so that the sender and the receiver agree on the geometry by importing
the same object (the decoder needs the ratio ``lvu_length / d`` to turn a measured cross
stroke into one LVU). Values are SI units (metres, seconds, Hz).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

#: A UR5e's collaborative TCP speed limit used by the protocol (m/s).
MAX_SPEED = 0.25


class MotionParamsError(ValueError):
    """A motion parameter is missing, unknown or out of its valid range."""


@dataclass(frozen=True)
class MotionParams:
    """Geometry and kinematics of an MBC session (defaults fixed by the protocol)."""

    #: Radius of the symbol circle (m).
    r_c: float = 0.10
    #: Cross stroke length as a fraction of ``r_c`` (d = alpha * r_c).
    alpha: float = 1.0 / 3.0
    #: Arc length of one LVU along the circle (m).
    lvu_length: float = 0.05
    #: Cruise TCP speed (m/s), at most :data:`MAX_SPEED`.
    speed: float = 0.15
    #: Acceleration limit of the arm (m/s^2); the TCP stops at every corner and reversal.
    accel: float = 1.2
    #: Rest time at every corner / reversal (s).
    dwell: float = 0.12
    #: Waypoint sampling rate (Hz).
    sample_rate: float = 500.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise MotionParamsError(f"{f.name} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise MotionParamsError(f"{f.name} must be finite, got {value!r}")
            object.__setattr__(self, f.name, float(value))
        if self.r_c <= 0:
            raise MotionParamsError(f"r_c must be > 0 m, got {self.r_c}")
        if not 0.0 < self.alpha < 1.0:
            raise MotionParamsError(f"alpha must be in (0, 1), got {self.alpha}")
        if self.lvu_length <= 0:
            raise MotionParamsError(f"lvu_length must be > 0 m, got {self.lvu_length}")
        if not 0.0 < self.speed <= MAX_SPEED:
            raise MotionParamsError(f"speed must be in (0, {MAX_SPEED}] m/s, got {self.speed}")
        if self.accel <= 0:
            raise MotionParamsError(f"accel must be > 0 m/s^2, got {self.accel}")
        if self.dwell < 0:
            raise MotionParamsError(f"dwell must be >= 0 s, got {self.dwell}")
        if self.sample_rate <= 0:
            raise MotionParamsError(f"sample_rate must be > 0 Hz, got {self.sample_rate}")

    @property
    def d(self) -> float:
        """Length of one cross stroke (m)."""
        return self.alpha * self.r_c

    @property
    def lvu_per_d(self) -> float:
        """How many LVU one cross stroke is worth: the decoder's scale (1.5 at the defaults)."""
        return self.lvu_length / self.d

    @property
    def stop_distance(self) -> float:
        """Distance the TCP needs to brake from cruise speed to rest (m)."""
        return self.speed**2 / (2.0 * self.accel)

    def replace(self, **changes: Any) -> MotionParams:
        """A copy with some fields changed (validated like the constructor)."""
        unknown = set(changes) - {f.name for f in dataclasses.fields(self)}
        if unknown:
            raise MotionParamsError(f"unknown motion parameter(s): {', '.join(sorted(unknown))}")
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, float]:
        """The fields as a plain dict (for JSON ground truth and summaries)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any] | None) -> MotionParams:
        """Build from a config mapping (e.g. a TOML table); unknown keys are an error."""
        if mapping is None:
            return cls()
        if not isinstance(mapping, Mapping):
            raise MotionParamsError(f"motion parameters must be a mapping, got {type(mapping)}")
        return cls().replace(**dict(mapping))
