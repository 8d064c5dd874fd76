"""The human sender profile: how a person's hand departs from the ideal protocol path.

:func:`humanise` takes the ideal session path (``vbc_mbc.encoder.encode``) and re-draws it as
a person would trace it, seeded: each stroke and arc gets its own speed (log-normal spread)
with a bell-shaped, irregular velocity profile (minimum jerk under a random time warp); arcs
wobble off the circle and end a little short or long; cross strokes bow and miss their tips;
pauses at reversals and corners vary; the whole figure drifts slowly (the body moves) and a
physiological tremor is added. The result is a ``Trajectory`` with re-timed ground-truth
segments, so the simulator's ground truth stays exact.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from vbc_mbc.encoder import Segment, Trajectory

from .errors import HumanError


@dataclass(frozen=True)
class HumanProfile:
    """How irregular the person is (defaults: a careful adult following the guide)."""

    #: Mean hand speed along arcs and strokes (m/s).
    speed: float = 0.30
    #: Log-normal sigma of each arc's / stroke's own mean speed (between-arc variation).
    speed_spread: float = 0.25
    #: Amplitude of the random time warp inside one arc (0 = smooth minimum-jerk).
    speed_wobble: float = 0.35
    #: Cross strokes are short and deliberate: their speed is this fraction of ``speed``.
    stroke_speed_factor: float = 0.6
    #: Peak radial wobble of arcs, as a fraction of the circle radius.
    radial_wobble: float = 0.08
    #: Error of each arc's length, RMS in LVU (people end a little short or long).
    arc_error_lvu: float = 0.07
    #: Peak sideways bow of a straight stroke, as a fraction of its length.
    stroke_bow: float = 0.10
    #: Tip error of cross strokes and of the lead-in/out end points, RMS fraction of d.
    tip_error: float = 0.10
    #: Pause range at arc reversals and at corners (s).
    pause_reversal: tuple[float, float] = (0.15, 0.6)
    pause_corner: tuple[float, float] = (0.05, 0.35)
    #: Slow drift of the whole figure (the body sways and steps), peak metres.
    drift_m: float = 0.015
    #: Physiological tremor: RMS metres and frequency (Hz).
    tremor_m: float = 0.0008
    tremor_hz: float = 9.0

    def __post_init__(self) -> None:
        if not 0.05 <= self.speed <= 2.0:
            raise HumanError(f"speed must be in [0.05, 2] m/s, got {self.speed}")
        if not 0.0 <= self.speed_wobble < 0.9:
            raise HumanError(f"speed_wobble must be in [0, 0.9), got {self.speed_wobble}")
        for name in ("speed_spread", "radial_wobble", "arc_error_lvu", "stroke_bow",
                     "tip_error", "drift_m", "tremor_m"):
            if getattr(self, name) < 0:
                raise HumanError(f"{name} must be >= 0, got {getattr(self, name)}")
        if not 0.0 < self.stroke_speed_factor <= 2.0:
            raise HumanError("stroke_speed_factor must be in (0, 2]")
        for name in ("pause_reversal", "pause_corner"):
            lo, hi = getattr(self, name)
            if not 0.0 <= lo <= hi:
                raise HumanError(f"{name} must be a range 0 <= lo <= hi, got {(lo, hi)}")

    @classmethod
    def from_mapping(cls, options: dict | None) -> HumanProfile:
        """Build from keyword options; unknown names are a :class:`HumanError`."""
        opts = dict(options or {})
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(opts) - names)
        if unknown:
            raise HumanError(f"unknown human profile option(s): {', '.join(unknown)}")
        for name in ("pause_reversal", "pause_corner"):
            if name in opts:
                opts[name] = tuple(float(v) for v in opts[name])
        return cls(**opts)


def _min_jerk(u: np.ndarray) -> np.ndarray:
    """Minimum-jerk progress 0..1: the bell-shaped speed profile of human reaching."""
    return u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)


def _progress(n: int, wobble: float, rng: np.random.Generator) -> np.ndarray:
    """``n`` progress values in (0, 1] at uniform times: minimum jerk under a random warp."""
    u = np.arange(1, n + 1) / n
    if wobble > 0:
        m = int(rng.integers(1, 3))
        a = rng.uniform(-wobble, wobble)
        u = u + a * np.sin(2 * math.pi * m * u) / (2 * math.pi * m)  # monotone for |a| < 1
    return _min_jerk(np.clip(u, 0.0, 1.0))


def humanise(traj: Trajectory, profile: HumanProfile | None = None, *,
             seed: int = 0) -> Trajectory:
    """The session ``traj`` (encoder output) as a person traces it; deterministic per seed."""
    p = profile or HumanProfile()
    if not traj.segments or traj.params is None:
        raise HumanError("humanise needs an encoder trajectory (with segments and params)")
    mp = traj.params
    rng = np.random.default_rng([int(seed), 0x48554D])
    sr = mp.sample_rate
    r_c, d, lvu_angle = mp.r_c, mp.d, mp.lvu_length / mp.r_c
    t_chunks: list[np.ndarray] = [np.array([0.0])]
    xy_chunks: list[np.ndarray] = [np.asarray(traj.segments[0].start, float)[None, :]]
    pos = xy_chunks[0][0].copy()
    t = 0.0
    segments: list[Segment] = []
    prev_kind = ""
    for seg in traj.segments:
        t0 = t
        start = pos.copy()
        if seg.kind == "dwell":
            lo, hi = p.pause_reversal if prev_kind == "symbol" else p.pause_corner
            duration = float(rng.uniform(lo, hi))
            n = max(1, math.ceil(duration * sr))
            pts = np.repeat(pos[None, :], n, axis=0)
        else:
            factor = p.stroke_speed_factor if seg.kind != "symbol" else 1.0
            speed = p.speed * factor * math.exp(rng.normal(0.0, p.speed_spread))
            if seg.kind == "symbol":
                pts_of, length = _arc(seg, pos, r_c, lvu_angle, p, rng)
            else:
                target = np.asarray(seg.end, float) + rng.normal(0.0, p.tip_error * d, 2)
                pts_of, length = _stroke(pos, target, p, rng)
            # Minimum jerk peaks at 1.875x its mean speed; humans cruise near their mean.
            duration = max(0.25, length / speed)
            n = max(2, math.ceil(duration * sr))
            pts = pts_of(_progress(n, p.speed_wobble, rng))
        t_chunks.append(t0 + np.arange(1, len(pts) + 1) * (duration / len(pts)))
        xy_chunks.append(pts)
        t = float(t_chunks[-1][-1])
        pos = pts[-1].copy()
        segments.append(dataclasses.replace(seg, t0=t0, t1=t, start=tuple(start),
                                            end=tuple(pos)))
        prev_kind = seg.kind
    times = np.concatenate(t_chunks)
    xy = np.concatenate(xy_chunks)
    xy += _drift(times, p, rng) + _tremor(times, p, rng)
    out = Trajectory(t=times, xy=xy, segments=[], params=mp, lvus=traj.lvus)
    # Segment ends are where the hand really is, drift and tremor included.
    out.segments = [dataclasses.replace(s, start=tuple(map(float, out.position(s.t0))),
                                        end=tuple(map(float, out.position(s.t1))))
                    for s in segments]
    return out


def _arc(seg: Segment, pos: np.ndarray, r_c: float, lvu_angle: float, p: HumanProfile,
         rng: np.random.Generator):
    """A wobbly arc from ``pos`` sweeping ``seg.lvu`` LVU (+ the person's error)."""
    sign = 1.0 if seg.direction == "ccw" else -1.0
    theta0 = math.atan2(pos[1], pos[0])
    r0 = float(np.hypot(*pos))
    sweep = sign * max(0.2, (seg.lvu or 1) + rng.normal(0.0, p.arc_error_lvu)) * lvu_angle
    length = abs(sweep) * r_c
    cycles = max(0.5, length / 0.25) * rng.uniform(0.7, 1.3)
    phase = rng.uniform(0, 2 * math.pi)
    amp = p.radial_wobble * rng.uniform(0.5, 1.0)

    def pts_of(s: np.ndarray) -> np.ndarray:
        env = np.minimum(1.0, np.minimum(s, 1.0 - s) / 0.15)
        wob = amp * env * np.sin(2 * math.pi * cycles * s + phase)
        blend = np.clip(s / 0.2, 0.0, 1.0)
        r = r_c * (1.0 + wob) + (r0 - r_c) * (1.0 - blend)
        th = theta0 + sweep * s
        return np.stack([r * np.cos(th), r * np.sin(th)], axis=-1)

    return pts_of, length


def _stroke(a: np.ndarray, b: np.ndarray, p: HumanProfile, rng: np.random.Generator):
    """A slightly bowed straight move from ``a`` to ``b``."""
    delta = b - a
    length = float(np.hypot(*delta))
    normal = np.array([-delta[1], delta[0]]) / max(length, 1e-9)
    bow = p.stroke_bow * length * rng.uniform(-1.0, 1.0)

    def pts_of(s: np.ndarray) -> np.ndarray:
        return a + s[:, None] * delta + (bow * np.sin(math.pi * s))[:, None] * normal

    return pts_of, length


def _drift(times: np.ndarray, p: HumanProfile, rng: np.random.Generator) -> np.ndarray:
    """The figure's slow wander (sum of two slow sinusoids per axis, zero at the start)."""
    if p.drift_m <= 0:
        return np.zeros((times.size, 2))
    out = np.zeros((times.size, 2))
    for axis in range(2):
        for _ in range(2):
            period = rng.uniform(6.0, 16.0)
            phase = rng.uniform(0, 2 * math.pi)
            w = 2 * math.pi / period
            out[:, axis] += 0.5 * p.drift_m * (np.sin(w * times + phase) - math.sin(phase))
    return out


def _tremor(times: np.ndarray, p: HumanProfile, rng: np.random.Generator) -> np.ndarray:
    """Physiological tremor: three near-``tremor_hz`` sinusoids per axis, RMS ``tremor_m``."""
    if p.tremor_m <= 0:
        return np.zeros((times.size, 2))
    out = np.zeros((times.size, 2))
    for axis in range(2):
        for _ in range(3):
            f = p.tremor_hz * rng.uniform(0.85, 1.15)
            out[:, axis] += np.sin(2 * math.pi * f * times + rng.uniform(0, 2 * math.pi))
    # Each axis is a sum of three unit sinusoids (RMS sqrt(1.5)); scale to the 2-D RMS.
    return out * (p.tremor_m / math.sqrt(3.0))
