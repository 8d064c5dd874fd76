"""Synthetic tool strokes of a real MBC session, for the reader's tests and bench (pure).

A session's path comes from the real encoder (:func:`vbc_mbc.encoder.encode`) and the real
sender timing (:func:`vbc_mbc.timing.execute`: speed scale, a controller that re-times every
move), then optionally warped the way other controllers drive it (no rest at a reversal: the
moves blended; an extra rest inside an arc), followed through a servo lag, seen by a pinhole
camera (640 px, 60 deg HFOV like ``vbc_sim``'s) at a distance, azimuth, elevation and roll,
sampled at the camera's frame rate with pixel noise, and cut into :class:`ToolStroke` moves
at its rests, as the window stage cuts them. A lagging servo after a short rest rounds the
cross's right-angle corners without stopping, so two of its strokes come as one; the session's
cross is then cut at its corners the way the pipeline's look-back cuts it
(:func:`~vbc_mbc.stages.lookback.split_tool_stroke`), so the reader gets the cross as the
pipeline hands it over. ``occlude`` marks stretches of frames as not
measured (bridged by a straight line, as a tracker predicts through an occlusion).

Everything random is drawn from ``seed``, so a condition is reproducible.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from ..encoder import Trajectory, encode
from ..params import MotionParams
from ..timing import SenderTiming, _follow, execute
from .types import CrossCandidate, ToolStroke


@dataclass(frozen=True)
class View:
    """How the camera sees the window plane."""

    distance: float = 2.0
    azimuth_deg: float = 0.0
    elevation_deg: float = 0.0
    roll_deg: float = 0.0
    #: Window centre in the image (px); the principal point is the image centre.
    at: tuple[float, float] = (320.0, 240.0)
    width: int = 640
    hfov_deg: float = 60.0
    fps: float = 30.0
    noise_px: float = 0.2

    @property
    def focal(self) -> float:
        return (self.width / 2.0) / math.tan(math.radians(self.hfov_deg) / 2.0)

    def project(self, xy: np.ndarray) -> np.ndarray:
        """Window-plane metres (N, 2) -> frame px (N, 2), through a pinhole camera."""
        az, el, roll = (math.radians(a) for a in (self.azimuth_deg, self.elevation_deg,
                                                  self.roll_deg))
        ry = np.array([[math.cos(az), 0, math.sin(az)], [0, 1, 0],
                       [-math.sin(az), 0, math.cos(az)]])
        rx = np.array([[1, 0, 0], [0, math.cos(el), -math.sin(el)],
                       [0, math.sin(el), math.cos(el)]])
        rot = rx @ ry
        f = self.focal
        cx, cy = self.width / 2.0, self.width * 3.0 / 8.0
        # The window centre's ray through the requested image point, at ``distance``.
        ray = np.array([(self.at[0] - cx) / f, (self.at[1] - cy) / f, 1.0])
        origin = ray / np.linalg.norm(ray) * self.distance
        plane = np.column_stack([xy[:, 0], -xy[:, 1], np.zeros(len(xy))])  # camera y is down
        cam = plane @ rot.T + origin
        u = f * cam[:, 0] / cam[:, 2]
        v = f * cam[:, 1] / cam[:, 2]
        c, s = math.cos(math.radians(self.roll_deg)), math.sin(math.radians(self.roll_deg))
        du, dv = u - (self.at[0] - cx), v - (self.at[1] - cy)
        return np.column_stack([self.at[0] + c * du - s * dv, self.at[1] + s * du + c * dv])


@dataclass(frozen=True)
class Sender:
    """How the sender drives the path: its timing, and warps of the executed path."""

    timing: SenderTiming = field(default_factory=SenderTiming)
    #: Servo lag (s) of the final follower (0: none); applied after the warps.
    lag: float = 0.0
    #: Remove the rest at every reversal between two arcs (moves blended).
    blend: bool = False
    #: Insert a rest of this many seconds in the middle of these arcs (symbol indices).
    rest_in: tuple[int, ...] = ()
    rest_s: float = 0.25


def session_path(lvus: Sequence[int], sender: Sender, protocol: MotionParams | None = None
                 ) -> Trajectory:
    """The executed path of a session carrying ``lvus`` (window-plane metres)."""
    traj = encode(list(lvus), protocol)
    timing = sender.timing
    if timing.retime:  # the lag is applied last, after the warps
        timing = SenderTiming(timing.speed_scale, True, timing.seed, timing.cruise,
                              timing.accel, timing.corner_rest, (0.0, 0.0))
    traj, _ = execute(traj, timing)
    params = traj.params or MotionParams()
    # Time warp: new time -> old time, as (new, old) knots of a piecewise-linear map.
    cuts: list[tuple[float, float]] = []  # (old time, extra seconds) >0 insert, <0 remove
    segs = traj.segments
    if sender.blend:
        for a, b, c in zip(segs[:-2], segs[1:-1], segs[2:], strict=True):
            if a.kind == "symbol" and b.kind == "dwell" and c.kind == "symbol":
                cuts.append((b.t0, -(c.t0 - b.t0)))
    for s in segs:
        if s.kind == "symbol" and s.symbol in sender.rest_in:
            cuts.append((0.5 * (s.t0 + s.t1), sender.rest_s))
    knots_new, knots_old = [0.0], [0.0]
    shift = 0.0
    for t_old, extra in sorted(cuts):
        knots_new.append(t_old + shift)
        knots_old.append(t_old)
        if extra > 0:
            knots_new.append(t_old + shift + extra)
            knots_old.append(t_old)
        else:
            knots_new.append(t_old + shift + 1e-9)
            knots_old.append(t_old - extra)
        shift += extra
    end_old = float(traj.t[-1])
    knots_new.append(end_old + shift)
    knots_old.append(end_old)
    # The warps move nothing before the first arc, the lag delays everything: the cross's
    # segments keep their times, delayed by the lag.
    cross = [replace(s, t0=s.t0 + sender.lag, t1=s.t1 + sender.lag)
             for s in segs if s.kind == "tc_open"]
    t_new = np.arange(0.0, end_old + shift, 1.0 / params.sample_rate)
    t_old = np.interp(t_new, knots_new, knots_old)
    xy = traj.position(t_old)
    if sender.lag > 0:
        hold = np.repeat(xy[-1:], int(3 * sender.lag * params.sample_rate) + 1, axis=0)
        xy = _follow(np.vstack([xy, hold]), params.sample_rate, sender.lag)
        t_new = np.arange(len(xy)) / params.sample_rate
    return Trajectory(t=t_new, xy=xy, segments=cross, params=params, lvus=traj.lvus)


def strokes_of(path: Trajectory, view: View, seed: int = 0,
               occlude: Sequence[tuple[float, float]] = (), rest_speed: float = 0.02,
               drop_before: float = 0.0) -> list[ToolStroke]:
    """``path`` seen through ``view``: sampled at its frame rate (a random phase), with
    pixel noise, cut into strokes at its rests (the frames where the true tool point moves
    less than ``rest_speed`` m/s... times the frame time, plus the rest frames either side).
    ``occlude``: (t0, t1) stretches whose frames are bridged by a straight line.
    ``drop_before``: frames before this time are not returned (the caller's part)."""
    rng = np.random.default_rng(seed)
    dt = 1.0 / view.fps
    t = np.arange(rng.uniform(0.0, dt), path.duration, dt)
    xy = path.position(t)
    px = view.project(xy) + rng.normal(0.0, view.noise_px, (len(t), 2))
    measured = np.ones(len(t), bool)
    for t0, t1 in occlude:
        measured &= ~((t >= t0) & (t <= t1))
    idx = np.flatnonzero(measured)
    if idx.size >= 2:
        for k in range(2):
            px[:, k] = np.where(measured, px[:, k], np.interp(t, t[idx], px[idx, k]))
    step = np.r_[0.0, np.hypot(*np.diff(xy, axis=0).T)]
    moving = step > rest_speed * dt
    strokes: list[ToolStroke] = []
    i, n = 0, len(t)
    while i < n:
        if not moving[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and moving[j + 1]:
            j += 1
        lo, hi = max(i - 1, 0), j
        if t[lo] >= drop_before:
            strokes.append(ToolStroke(lo, hi, t[lo:hi + 1].copy(), px[lo:hi + 1].copy(),
                                      measured[lo:hi + 1].copy(),
                                      end="rest" if j + 1 < n else "flush"))
        i = j + 1
    return strokes


def session_strokes(lvus: Sequence[int], sender: Sender | None = None,
                    view: View | None = None, seed: int = 0,
                    occlude: Sequence[tuple[float, float]] = ()
                    ) -> tuple[list[ToolStroke], list[ToolStroke]]:
    """(the opening cross's 7 strokes, every stroke after it) of one synthetic session; a
    cross whose rounded corners joined strokes is cut there (see the module docstring)."""
    path = session_path(lvus, sender or Sender())
    return opening_cross(strokes_of(path, view or View(), seed, occlude), path)


def opening_cross(strokes: Sequence[ToolStroke], path: Trajectory
                  ) -> tuple[list[ToolStroke], list[ToolStroke]]:
    """(the opening cross's strokes, every stroke after it) of ``strokes`` (of ``path``, a
    :func:`session_path`): the first seven, or, when a corner rounded without a rest joined
    two of the cross's strokes (fewer than seven start inside it), the cross as the pipeline
    hands it over: cut at the corners the look-back's
    :func:`~vbc_mbc.stages.lookback.split_tool_stroke` finds; a joined stroke it cannot cut
    (a corner of a few px in the noise) as the look-back's mended cross does
    (:func:`~vbc_mbc.stages.lookback.annotate_mended`: each stroke carries the cross tips it
    runs between, here from the path's own stroke times, and a joined one is left out)."""
    from .calibration import cross_tips
    from .lookback import split_tool_stroke  # the pipeline's own corner cut

    moves = [s for s in path.segments if s.kind == "tc_open"]
    t_end = max((s.t1 for s in moves), default=-math.inf)
    n = sum(1 for s in strokes if s.t_start < t_end)
    if n >= 7:
        return list(strokes[:7]), list(strokes[7:])
    cut = [p for s in strokes[:n] for p in split_tool_stroke(s)]
    rest = list(strokes[n:])
    if len(cut) >= 7:
        return cut[:7], cut[7:] + rest
    mids = [(0.5 * (m.t0 + m.t1), m.stroke) for m in moves if m.stroke is not None]
    tips = []
    for s in cut:
        inside = [k for t, k in mids if s.t_start <= t <= s.t_end]
        tips.append((min(inside), max(inside) + 1) if inside else None)
    if any(t is None for t in tips):
        return cut, rest
    mended = [replace(s, info={**s.info, "cross_tips": t, "cross_spoiled": t[1] - t[0] > 1})
              for s, t in zip(cut, tips, strict=True)]
    return (mended if cross_tips(mended) is not None else cut), rest


def cross_candidate(strokes: Sequence[ToolStroke],
                    centre: tuple[float, float] = (320.0, 240.0)) -> CrossCandidate:
    """A candidate for the session's cross (its first seven strokes) as the search proposes
    it: the cross's frames and d roughly (their median chord), for the look-back's tests."""
    cross = strokes[:7]
    d = float(np.median([s.chord for s in cross]))
    return CrossCandidate(centre=centre, d=d,
                          strokes=tuple((s.frame_start, s.frame_end) for s in cross),
                          size=6.0)
