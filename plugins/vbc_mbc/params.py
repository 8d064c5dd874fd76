"""The motion parameters shared by the MBC encoder, the simulator and the decoder.

One frozen dataclass so that the sender and the receiver agree on the geometry by importing
the same object (the decoder needs the ratio ``lvu_length / d`` to turn a measured cross
stroke into one LVU). Values are SI units (metres, seconds, Hz).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from vbc_core.params import ParamError, check_fields, param

#: A UR5e's collaborative TCP speed limit used by the protocol (m/s).
MAX_SPEED = 0.25


class MotionParamsError(ParamError):
    """A motion parameter is missing, unknown or out of its valid range."""


@dataclass(frozen=True)
class MotionParams:
    """Geometry and kinematics of an MBC session (defaults fixed by the protocol)."""

    #: Radius of the symbol circle (m).
    r_c: float = param(0.10, 0.0, 1.0, lo_open=True, unit="m")
    #: Cross stroke length as a fraction of ``r_c`` (d = alpha * r_c).
    alpha: float = param(1.0 / 3.0, 0.0, 1.0, lo_open=True, hi_open=True)
    #: Arc length of one LVU along the circle (m).
    lvu_length: float = param(0.05, 0.0, 1.0, lo_open=True, unit="m")
    #: Cruise TCP speed (m/s), at most :data:`MAX_SPEED`.
    speed: float = param(0.15, 0.0, MAX_SPEED, lo_open=True, unit="m/s")
    #: Acceleration limit of the arm (m/s^2); the TCP stops at every corner and reversal.
    accel: float = param(1.2, 0.0, 20.0, lo_open=True, unit="m/s^2")
    #: Rest time at every corner / reversal (s).
    dwell: float = param(0.12, 0.0, 10.0, unit="s")
    #: Waypoint sampling rate (Hz); bounded, since a session's path has a sample every 1/rate s.
    sample_rate: float = param(500.0, 0.0, 10000.0, lo_open=True, unit="Hz")

    def __post_init__(self) -> None:
        check_fields(self, MotionParamsError, "motion parameter")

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
            raise MotionParamsError(f"unknown motion parameter(s): {', '.join(sorted(unknown))}",
                                    sorted(unknown)[0])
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
