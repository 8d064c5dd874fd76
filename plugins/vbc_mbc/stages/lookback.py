"""The look-back: a cross the search saw, re-measured at full resolution from the buffer.

:func:`look_back` is pure in the sense that matters here: it reads the candidate and the
buffered frames, builds a FRESH :class:`~vbc_mbc.stages.window.WindowStage` (nothing shared
with any other stage, nothing to undo) and runs it over the frames from just before the
cross to the newest. It returns the window stage in the state those frames left it, the
moves it cut, and which seven of them are the cross, or which six are its last six
(:func:`find_cross`). The coordinator may then keep that window stage to follow the sender
live, or drop it.

A candidate a probe proposed carries the probe's own window stage and moves
(``CrossCandidate.measured``): the look-back continues that measurement (the probe's speed
cap, start point and frames) instead of guessing again, and measures afresh only when the
probe's moves hold no cross at the look-back's tolerances.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from ..params import MotionParams
from ..shifts import Stroke, path_length, split_corner, stroke_from_points
from ..toggle import CROSS_POINTS, CrossParams, match_cross
from .config import StagedConfig
from .painted import PaintedPixels
from .types import CrossCandidate, ToolStroke
from .window import WindowStage, run_window, window_box


@dataclass
class LookBack:
    """What the look-back measured: every move since just before the cross, the index in
    ``strokes`` of the cross's first stroke (None: no cross among them yet), how many of
    its strokes were measured (7, or 6: its last six, the first missed or spoiled), and
    the window stage that measured them (fed up to the newest buffered frame)."""

    strokes: list[ToolStroke]
    cross_at: int | None
    window: WindowStage
    cross_len: int = 7

    @property
    def cross(self) -> list[ToolStroke] | None:
        """The cross's strokes in order (all seven, or the last six), or None."""
        if self.cross_at is None:
            return None
        return self.strokes[self.cross_at:self.cross_at + self.cross_len]

    @property
    def after(self) -> list[ToolStroke]:
        """The moves after the cross (the lead-in first); empty without a cross."""
        return [] if self.cross_at is None else self.strokes[self.cross_at + self.cross_len:]

    def extend(self, strokes: Sequence[ToolStroke], candidate: CrossCandidate,
               config: StagedConfig, frame_dt: float) -> None:
        """Add the moves the window cut since (followed live), and look for the cross again."""
        self.strokes, self.cross_at, self.cross_len = find_cross(
            self.strokes + list(strokes), candidate, replay_params(config),
            end_offset_frames(config, frame_dt))


def as_stroke(s: ToolStroke, rho_step: int = 3) -> Stroke:
    """A tool stroke as the cross matcher's :class:`~vbc_mbc.shifts.Stroke`."""
    return stroke_from_points(s.points, s.frame_start, s.frame_end, s.t_start, s.t_end,
                              path_length(s.points, rho_step), s.end)


def split_tool_stroke(s: ToolStroke, rho_step: int = 3) -> list[ToolStroke]:
    """``s`` cut at its corner when it is two straight moves at about a right angle (a
    cross corner the arm rounded without a rest, :func:`~vbc_mbc.shifts.split_corner`),
    else ``[s]``; the two pieces share the corner's frame."""
    pieces = split_corner(as_stroke(s, rho_step), rho_step)
    if len(pieces) == 1:
        return [s]
    k = len(pieces[0].points) - 1  # the corner's row (the pieces share it)
    if not 1 <= k < len(s.points) - 1:
        return [s]

    def part(rows: slice, end: str) -> ToolStroke:
        return ToolStroke(frame_start=s.frame_start + rows.start,
                          frame_end=s.frame_start + rows.stop - 1, times=s.times[rows],
                          points=s.points[rows], measured=s.measured[rows], end=end,
                          info={**s.info, "cut": "corner"})

    return [part(slice(0, k + 1), "rest"), part(slice(k, len(s.points)), s.end)]


def find_cross(strokes: Sequence[ToolStroke], candidate: CrossCandidate,
               params: CrossParams, max_offset: int = 15
               ) -> tuple[list[ToolStroke], int | None, int]:
    """Where consecutive ``strokes`` form a cross (``params``: the re-measure's tolerances)
    ending nearest the candidate's last stroke, and within ``max_offset`` frames of it
    (moves long after the candidate are no part of it: the arcs that follow a cross could
    otherwise complete one): seven strokes, or the cross's last six, as
    :func:`~vbc_mbc.stages.calibration.calibrate_cross` takes them (a window that starts
    while the first stroke runs, or a passer-by over it, spoils only that one; the six
    must still fit the template's directions, lengths and ends). Seven win a tie.

    Returns the strokes, those up to the candidate's end cut at rounded corners
    (:func:`split_tool_stroke`; only there: an arc of several LVU may look like a corner),
    the index of the cross's first measured stroke among them (or None) and how many
    strokes it has (7 or 6).
    """
    whole = dataclasses.replace(params, allow_missing_first=False)
    last_six = dataclasses.replace(params, allow_missing_first=True, max_missing_first=1)
    cut: list[ToolStroke] = []
    for s in strokes:
        cut.extend(split_tool_stroke(s) if s.frame_start <= candidate.frame_end else [s])
    conv = [as_stroke(s) for s in cut]
    best: tuple[int, int] | None = None
    best_key = (math.inf, 0)
    for n, p in ((7, whole), (6, last_six)):
        for i in range(len(conv) - n + 1):
            fit = match_cross(conv[i:i + n], p)
            if fit is None or len(fit.strokes) != n:
                continue
            gap = abs(conv[i + n - 1].frame_end - candidate.frame_end)
            key = (gap, 7 - n)
            if gap <= max_offset and key < best_key:
                best, best_key = (i, n), key
    if best is None:
        return cut, None, 7
    return cut, best[0], best[1]


def replay_params(config: StagedConfig) -> CrossParams:
    """The re-measured cross's acceptance: the search's timing, the look-back's directions,
    length spread, straightness and residual."""
    lb = config.lookback
    return dataclasses.replace(config.search.cross_params(),
                               angle_tolerance_deg=lb.angle_tolerance_deg,
                               length_tolerance=lb.length_tolerance,
                               min_straightness=lb.min_straightness,
                               max_residual=lb.max_residual)


def look_back(candidate: CrossCandidate, frames: Iterable[tuple[int, float, np.ndarray]],
              shape: tuple[int, int], config: StagedConfig | None = None,
              protocol: MotionParams | None = None, frame_dt: float = 1.0 / 30.0,
              painted: PaintedPixels | None = None) -> LookBack:
    """Re-measure ``candidate``'s cross (and what followed) in a fresh window stage over
    ``frames`` (full grey frames, oldest first, e.g. ``FrameBuffer.since``; those before
    :func:`look_back_start` are skipped) of a stream of frame size ``shape`` (h, w);
    ``painted``: the frames' painted pixels (read, not changed)."""
    config = config or StagedConfig()
    protocol = protocol or MotionParams()
    frames = list(frames)
    if candidate.measured is not None:
        # The probe's own window measured this cross: go on with it (no second guess at
        # where to start and how fast the sender may move).
        stage, probed = candidate.measured
        newer = [f for f in frames if f[0] > stage.last_index]
        lb = _found(candidate, stage, list(probed) + run_window(stage, newer, painted),
                    config, frame_dt)
        if lb.cross_at is not None:
            # The probe's tighter speed cap was for watching before the cross, while
            # people passed; the session's window takes what a sender's tool can do.
            stage.set_max_speed(config.window.max_speed)
            return lb
    first = look_back_start(candidate, config, frame_dt)
    frames = [f for f in frames if f[0] >= first]
    centre = np.asarray(candidate.centre, np.float64)
    # First the cross's frames: where the tool's corners are against the assumed path.
    cross = [f for f in frames if f[0] <= candidate.frame_end]
    stage, strokes = _measure(candidate, centre, cross, shape, config, protocol, frame_dt,
                              painted)
    off = stage.corner_offset
    limit = config.lookback.recentre * stage.radius
    if off is not None and config.lookback.recentre > 0 and math.hypot(*off) > limit:
        # The tool is not where the search's blob put it: measure again with the window
        # and its start point on the tool (the corners move with the tool, so their
        # offset from the integrated path is one vector). The corners of the moved window
        # must agree (their own offset at most half the first's, or within the limit):
        # they sit where the window's flow seeded them, on the tool or on the arm beside
        # it, and a window moved onto the arm seeds them elsewhere again.
        moved, moved_strokes = _measure(candidate, centre + off, cross, shape, config,
                                        protocol, frame_dt, painted)
        again = moved.corner_offset
        if again is not None and math.hypot(*again) <= max(limit, 0.5 * math.hypot(*off)):
            stage, strokes = moved, moved_strokes
    strokes += run_window(stage, frames[len(cross):], painted)
    return _found(candidate, stage, strokes, config, frame_dt)


def _found(candidate: CrossCandidate, stage: WindowStage, strokes: list[ToolStroke],
           config: StagedConfig, frame_dt: float) -> LookBack:
    """The look-back's result: the moves ``stage`` cut, and where the cross is among them."""
    cut, at, n = find_cross(strokes, candidate, replay_params(config),
                            end_offset_frames(config, frame_dt))
    return LookBack(cut, at, stage, n)


def _measure(candidate: CrossCandidate, centre: np.ndarray,
             frames: Sequence[tuple[int, float, np.ndarray]], shape: tuple[int, int],
             config: StagedConfig, protocol: MotionParams, frame_dt: float,
             painted: PaintedPixels | None) -> tuple[WindowStage, list[ToolStroke]]:
    """A fresh window stage on the circle about ``centre``, run over ``frames``."""
    box = window_box((float(centre[0]), float(centre[1])), candidate.d, candidate.size, shape,
                     config.window, protocol)
    # The tool starts the cross at its top tip: the window's first point.
    top = centre + CROSS_POINTS[0] * candidate.d
    stage = WindowStage(box, candidate.d, (float(top[0]), float(top[1])), config.window,
                        protocol, frame_dt)
    return stage, run_window(stage, frames, painted)


def end_offset_frames(config: StagedConfig, frame_dt: float) -> int:
    """``lookback.max_end_offset`` in frames."""
    return int(math.ceil(config.lookback.max_end_offset / max(frame_dt, 1e-3)))


def look_back_start(candidate: CrossCandidate, config: StagedConfig, frame_dt: float) -> int:
    """The first buffered frame the look-back reads: ``lookback.before`` seconds before
    the search's first cross stroke, and a whole stroke's time (at most the search's
    longest pause plus a second) earlier for each leading stroke the search missed."""
    missed = candidate.first - 1
    seconds = config.lookback.before + missed * (1.0 + config.search.cross_max_pause)
    return candidate.frame_start - int(math.ceil(seconds / max(frame_dt, 1e-3)))
