"""The look-back: a cross the search saw, re-measured at full resolution from the buffer.

:func:`look_back` is pure in the sense that matters here: it reads the candidate and the
buffered frames, builds a FRESH :class:`~vbc_mbc.stages.window.WindowStage` (nothing shared
with any other stage, nothing to undo) and runs it over the frames from just before the
cross to the newest. It returns the window stage in the state those frames left it, the
moves it cut, and which seven of them are the cross (:func:`find_cross`). The coordinator
may then keep that window stage to follow the sender live, or drop it.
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
    ``strokes`` of the cross's first stroke (None: no cross among them yet), and the
    window stage that measured them (fed up to the newest buffered frame)."""

    strokes: list[ToolStroke]
    cross_at: int | None
    window: WindowStage

    @property
    def cross(self) -> list[ToolStroke] | None:
        """The seven cross strokes, in order, or None."""
        if self.cross_at is None:
            return None
        return self.strokes[self.cross_at:self.cross_at + 7]

    @property
    def after(self) -> list[ToolStroke]:
        """The moves after the cross (the lead-in first); empty without a cross."""
        return [] if self.cross_at is None else self.strokes[self.cross_at + 7:]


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
               ) -> tuple[list[ToolStroke], int | None]:
    """Where seven consecutive ``strokes`` form a cross (``params``: the re-measure's
    tolerances, all seven strokes required) ending nearest the candidate's last stroke, and
    within ``max_offset`` frames of it (moves long after the candidate are no part of it:
    the arcs that follow a cross could otherwise complete one).

    Returns the strokes, those up to the candidate's end cut at rounded corners
    (:func:`split_tool_stroke`; only there: an arc of several LVU may look like a corner),
    and the index of the cross's first stroke among them, or None.
    """
    p = dataclasses.replace(params, allow_missing_first=False)
    cut: list[ToolStroke] = []
    for s in strokes:
        cut.extend(split_tool_stroke(s) if s.frame_start <= candidate.frame_end else [s])
    conv = [as_stroke(s) for s in cut]
    best, best_gap = None, math.inf
    for i in range(len(conv) - 6):
        if match_cross(conv[i:i + 7], p) is None:
            continue
        gap = abs(conv[i + 6].frame_end - candidate.frame_end)
        if gap <= max_offset and gap < best_gap:
            best, best_gap = i, gap
    return cut, best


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
    cut, at = find_cross(strokes, candidate, replay_params(config),
                         end_offset_frames(config, frame_dt))
    return LookBack(cut, at, stage)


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
