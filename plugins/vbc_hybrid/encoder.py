"""LVU sessions -> what a hybrid sender does: an arm path (MBC) and an LED schedule (LBC).

The LED sits on the end effector, so both channels run on one clock: the LED schedule's time 0
is the trajectory's first sample. In the redundant mode both carry the same session; with
``lbc_lvus`` the LED carries a second, independent session. For light alone (``lbc`` in the
simulator) the arm holds still at the window centre while the LED plays (a static end effector).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from vbc_lbc.encoder import LedSchedule
from vbc_lbc.encoder import encode as encode_led
from vbc_lbc.params import LedParams
from vbc_mbc.encoder import Trajectory
from vbc_mbc.encoder import encode as encode_motion
from vbc_mbc.params import MotionParams


class HybridEncodeError(ValueError):
    """A session the hybrid encoder cannot express (bad LVUs, unknown parameters)."""


def led_schedule_path(path: str | Path) -> Path:
    """Where :meth:`HybridSession.write_csv` puts the LED schedule next to the waypoints."""
    p = Path(path)
    return p.with_name(p.stem + ".led.csv")


@dataclass(frozen=True)
class HybridSession:
    """One hybrid transmission: the TCP path and the LED schedule played from its start."""

    trajectory: Trajectory
    schedule: LedSchedule
    #: True when the LED carries the same LVUs as the arm (the receiver may cross-check).
    redundant: bool

    @property
    def lvus(self) -> tuple[int, ...]:
        """The motion channel's symbols."""
        return tuple(self.trajectory.lvus)

    @property
    def lbc_lvus(self) -> tuple[int, ...]:
        """The light channel's symbols."""
        return tuple(self.schedule.lvus)

    @property
    def duration(self) -> float:
        """Seconds until both channels have finished."""
        return max(self.trajectory.duration, float(self.schedule.duration))

    def write_csv(self, path: str | Path) -> Path:
        """Waypoints (``t,x,y``) to ``path`` and the LED schedule (``t,on``) beside it.

        The schedule goes to :func:`led_schedule_path` (``X.csv`` -> ``X.led.csv``).
        """
        out = self.trajectory.write_csv(path)
        self.schedule.write_csv(led_schedule_path(path))
        return out

    def summary(self) -> dict[str, Any]:
        """Both channels' summaries and the total duration (``duration_s``)."""
        return {"duration_s": round(self.duration, 6), "redundant": self.redundant,
                "mbc": self.trajectory.summary(), "lbc": self.schedule.summary(),
                "led_schedule": "<waypoints stem>.led.csv"}


def _lvus(values: Sequence[Any]) -> list[int]:
    out = []
    for k in values:
        k = getattr(k, "lvu", k)  # Symbols or ints
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 1:
            raise HybridEncodeError(f"a symbol is a whole number >= 1 of LVU, got {k!r}")
        out.append(int(k))
    if not out:
        raise HybridEncodeError("a session needs at least one symbol")
    return out


def encode(lvus: Sequence[Any], lbc_lvus: Sequence[Any] | None = None,
           motion: Mapping[str, Any] | None = None, led: Mapping[str, Any] | None = None,
           **_: Any) -> HybridSession:
    """The hybrid sender's output for ``lvus`` on the arm and ``lbc_lvus`` (default: the same).

    ``motion`` / ``led`` are :class:`MotionParams` / :class:`LedParams` fields.
    """
    arm = _lvus(lvus)
    light = arm if lbc_lvus is None else _lvus(lbc_lvus)
    try:
        traj = encode_motion(arm, MotionParams.from_mapping(dict(motion or {})))
        sched = encode_led(light, LedParams.from_options(**dict(led or {})))
    except ValueError as exc:
        raise HybridEncodeError(str(exc)) from exc
    return HybridSession(traj, sched, redundant=(light == arm))


def static_trajectory(duration: float, xy: tuple[float, float] = (0.0, 0.0),
                      rate: float = 50.0) -> Trajectory:
    """An arm holding still at ``xy`` for ``duration`` s (the LED alone on a static effector)."""
    n = max(2, int(np.ceil(duration * rate)) + 1)
    t = np.linspace(0.0, max(duration, 1.0 / rate), n)
    return Trajectory(t=t, xy=np.tile(np.asarray(xy, np.float64), (n, 1)))
