"""How a real sender's controller times the protocol's path: speed scaling and re-timing.

The encoder gives the *commanded* path at the protocol's speed and acceleration. An arm
executes it its own way: a speed slider or reduced mode scales every move's speed
(``speed_scale``), and a controller that plans each move itself (``retime``) drives it at
its own cruise speed and acceleration with its own rest-to-rest profile (trapezoid or
S-curve), rests longer at corners and reversals, and its servo follows the plan with a lag.
:func:`execute` turns a commanded :class:`~vbc_mbc.encoder.Trajectory` into the executed
one; it is pure (every random draw comes from ``seed``), so the simulator's clips and the
tests are reproducible. The geometry (the cross, the circle, each arc's angle) is the
commanded one; only the timing, and under lag the corners' sharpness, change.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from .encoder import (
    PROFILES,
    Kinematics,
    Segment,
    Trajectory,
    _Move,
    _sample_moves,
)


class TimingError(ValueError):
    """A sender timing option is out of range."""


@dataclass(frozen=True)
class SenderTiming:
    """A sender's timing: the protocol's scaled by ``speed_scale``, optionally re-timed.

    ``speed_scale`` F multiplies every move's speed by F and its acceleration by F^2, so
    each move takes 1/F of its time (the path is unchanged; rests are not scaled: they are
    waits, not motion). ``retime`` draws, from ``seed``, one controller per session: cruise
    speed ``cruise`` x and acceleration ``accel`` x the (scaled) protocol's, a trapezoid or
    S-curve profile, an extra rest of ``corner_rest`` s after every move (drawn per move),
    and a servo lag of ``lag`` s (a critically damped second-order follower of that mean
    delay: it rounds corners where the rest is short).
    """

    speed_scale: float = 1.0
    retime: bool = False
    seed: int = 0
    cruise: tuple[float, float] = (0.8, 0.97)
    accel: tuple[float, float] = (0.6, 1.0)
    corner_rest: tuple[float, float] = (0.1, 0.3)
    lag: tuple[float, float] = (0.1, 0.2)

    def __post_init__(self) -> None:
        f = self.speed_scale
        if isinstance(f, bool) or not isinstance(f, (int, float)) or not math.isfinite(f) \
                or not 0.05 <= f <= 10.0:
            raise TimingError(f"speed scale must be a number in [0.05, 10], got {f!r}")
        for name in ("cruise", "accel", "corner_rest", "lag"):
            lo, hi = getattr(self, name)
            if not 0.0 <= lo <= hi or (name in ("cruise", "accel") and lo <= 0.0):
                raise TimingError(f"{name} range must be 0 <= low <= high (cruise and accel "
                                  f"> 0), got ({lo}, {hi})")

    @property
    def nominal(self) -> bool:
        """Whether this is the protocol's own timing (nothing to do)."""
        return self.speed_scale == 1.0 and not self.retime


@dataclass(frozen=True)
class Controller:
    """The controller one session drew (``SenderTiming.retime``); the identity otherwise."""

    cruise: float = 1.0
    accel: float = 1.0
    profile: str = "trapezoid"
    lag: float = 0.0
    corner_rest: tuple[float, ...] = ()

    def to_dict(self) -> dict:
        return asdict(self)


def draw_controller(timing: SenderTiming, moves: int) -> Controller:
    """The controller ``timing`` stands for, for a path of ``moves`` moves (seeded)."""
    if not timing.retime:
        return Controller(corner_rest=(0.0,) * moves)
    rng = np.random.default_rng(timing.seed)
    cruise = float(rng.uniform(*timing.cruise))
    accel = float(rng.uniform(*timing.accel))
    profile = str(rng.choice(sorted(PROFILES)))
    lag = float(rng.uniform(*timing.lag))
    rests = tuple(float(r) for r in rng.uniform(*timing.corner_rest, size=moves))
    return Controller(cruise=cruise, accel=accel, profile=profile, lag=lag, corner_rest=rests)


def _moves(traj: Trajectory) -> tuple[list[_Move], list[float]]:
    """The commanded moves of ``traj`` (from its segments) and the rest after each."""
    moves: list[_Move] = []
    dwells: list[float] = []
    for seg in traj.segments:
        if seg.kind == "dwell":
            if moves:
                dwells[-1] += seg.duration
            continue
        mv = _Move(seg.kind, seg.start, seg.end, seg.length, lvu=seg.lvu, symbol=seg.symbol,
                   stroke=seg.stroke)
        if seg.direction is not None:  # an arc about the window centre
            mv.radius = math.hypot(*seg.start)
            mv.theta0 = math.atan2(seg.start[1], seg.start[0])
            mv.sign = 1.0 if seg.direction == "ccw" else -1.0
        moves.append(mv)
        dwells.append(0.0)
    return moves, dwells


def _follow(xy: np.ndarray, rate: float, lag: float) -> np.ndarray:
    """``xy`` (sampled at ``rate`` Hz) through a critically damped follower of mean delay
    ``lag`` s (two first-order stages of lag / 2 each), starting at rest on the first pose."""
    from scipy.signal import lfilter

    a = 1.0 - math.exp(-2.0 / (lag * rate))
    out = xy - xy[0]
    for _ in range(2):
        out = lfilter([a], [1.0, a - 1.0], out, axis=0)
    return out + xy[0]


def execute(traj: Trajectory, timing: SenderTiming) -> tuple[Trajectory, Controller]:
    """The path ``traj`` (an encoder output, with segments) as a sender timed by ``timing``
    executes it, and the controller drawn. Segment times are the executed motion's (the
    planned ones delayed by the servo lag), so ground truth built from them stays right.
    """
    if not traj.segments or traj.params is None:
        raise TimingError("re-timing needs an encoded path (its segments and parameters)")
    params = traj.params
    moves, dwells = _moves(traj)
    ctl = draw_controller(timing, len(moves))
    if timing.nominal:
        return traj, ctl
    f = timing.speed_scale
    kin = Kinematics(params.speed * f * ctl.cruise, params.accel * f * f * ctl.accel,
                     ctl.profile)
    rests = [d + r for d, r in zip(dwells, ctl.corner_rest, strict=True)]
    if ctl.lag > 0:  # hold the last pose while the servo catches up
        rests[-1] += 3.0 * ctl.lag
    times, xy, segments = _sample_moves(moves, params, rests, [kin] * len(moves))
    if ctl.lag > 0:
        xy = _follow(xy, params.sample_rate, ctl.lag)
        segments = [Segment(s.kind, s.t0 + ctl.lag, s.t1 + ctl.lag, s.start, s.end, s.length,
                            s.lvu, s.symbol, s.direction, s.stroke) for s in segments]
    return Trajectory(t=times, xy=xy, segments=segments, params=params, lvus=traj.lvus), ctl
