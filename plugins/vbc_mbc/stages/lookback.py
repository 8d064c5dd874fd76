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

from vbc_core.lvu import Symbol

from ..params import MotionParams
from ..shifts import Stroke, path_length, split_corner, stroke_from_points
from ..toggle import CROSS_DIRECTIONS, CROSS_POINTS, CrossFit, CrossParams, match_cross
from .calibration import Calibration, calibrate_cross
from .config import StagedConfig
from .painted import Box, PaintedPixels
from .reader import StrokeReader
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
    must still fit the template's directions, lengths and ends), or else a mended cross
    (:func:`match_mended`: one middle stroke spoiled, or two run together). Seven win a
    tie, a mended cross comes last.

    Returns the strokes, those up to the candidate's end cut at rounded corners
    (:func:`split_tool_stroke`; only there: an arc of several LVU may look like a corner),
    the index of the cross's first measured stroke among them (or None) and how many
    strokes it has (7 or 6). The strokes of a mended cross are returned annotated
    (:func:`annotate_mended`) so that the calibration leaves the spoiled one out.
    """
    whole = dataclasses.replace(params, allow_missing_first=False)
    last_six = dataclasses.replace(params, allow_missing_first=True, max_missing_first=1)
    cut: list[ToolStroke] = []
    for s in strokes:
        cut.extend(split_tool_stroke(s) if s.frame_start <= candidate.frame_end else [s])
    conv = [as_stroke(s) for s in cut]
    best: tuple[int, int, MendedCross | None] | None = None
    best_key = (math.inf, 0)
    for rank, n in enumerate((7, 6, 7, 6)):
        for i in range(len(conv) - n + 1):
            mended = None
            if rank < 2:
                fit = match_cross(conv[i:i + n], whole if n == 7 else last_six)
                if fit is None or len(fit.strokes) != n:
                    continue
            else:
                mended = match_mended(conv[i:i + n], params)
                if mended is None:
                    continue
            gap = abs(conv[i + n - 1].frame_end - candidate.frame_end)
            key = (gap, rank)
            if gap <= max_offset and key < best_key:
                best, best_key = (i, n, mended), key
    if best is None:
        return cut, None, 7
    at, n, mended = best
    if mended is not None:
        cut[at:at + n] = annotate_mended(cut[at:at + n], mended)
    return cut, at, n


#: A mended cross's measured strokes, but for the one left out, must fit more tightly than
#: a whole cross's: their directions within this angle (deg) of the template's, their
#: lengths within this fraction of their median, their ends within this RMS (units of d)
#: of the template's tips, and their starts within this fraction of the cross's own
#: period of an even rhythm. Fewer strokes carry the evidence, so each must carry more.
MENDED_ANGLE_DEG = 20.0
MENDED_LENGTH_TOLERANCE = 0.25
MENDED_RESIDUAL = 0.2
MENDED_RHYTHM = 0.25


@dataclass(frozen=True)
class MendedCross:
    """A cross of which one measured stroke (``spoiled``, its index) is left out: seven
    strokes, one of them spoiled (a passer-by bent it), or six, one of them two of the
    cross's run together (a corner the window did not cut, or a stroke it missed while
    its point stood still). ``tips[k]``: the cross tips (:data:`CROSS_POINTS` rows)
    stroke k runs from and to; ``fit`` the cross the other strokes make."""

    fit: CrossFit
    tips: tuple[tuple[int, int], ...]
    spoiled: int


def match_mended(strokes: Sequence[Stroke], params: CrossParams) -> MendedCross | None:
    """The mended cross (:class:`MendedCross`) that ``strokes`` (7 or 6) make, or None.

    Every layout with one middle stroke left out is tried: of seven, any of strokes 2-6
    spoiled; of six, one covering two consecutive cross strokes among 2-6, or the first
    move standing for strokes 1-2 whatever its length and start (a passer-by merged with
    the tool as the cross began: the window cut one long move from before the cross to
    the end of its second stroke; the five after it hold ten ends). The strokes
    that count (at least five: ten ends for the calibration's six unknowns and a residual)
    must point their way, be straight, of one length (the first may be short), fit the
    template's tips and start in the cross's even rhythm, all at the tighter ``MENDED_*``
    limits; the one left out must lie in its own time slot(s) of that rhythm and be at
    most one stroke longer than the cross strokes it stands for (a single spoiled stroke
    must also point its way). A cross drawn rest to rest repeats its moves to within a
    frame, so sequences of other moves seldom meet all of this (see the tests)."""
    n = len(strokes)
    if n == 7:
        layouts = [(j, 1) for j in range(1, 6)]
    elif n == 6:
        layouts = [(j, 2) for j in range(0, 5)]
    else:
        return None
    for j, span in layouts:
        tips = tuple((k, k + 1) if k < j else (j, j + span) if k == j else
                     (k + span - 1, k + span) for k in range(n))
        found = _mended(strokes, tips, j, params)
        if found is not None:
            return found
    return None


def _mended(strokes: Sequence[Stroke], tips: tuple[tuple[int, int], ...], bad: int,
            params: CrossParams) -> MendedCross | None:
    good = [k for k in range(len(strokes)) if k != bad]
    cos_tol = math.cos(math.radians(min(MENDED_ANGLE_DEG, params.angle_tolerance_deg)))
    for k in good:
        s, e = strokes[k], CROSS_DIRECTIONS[tips[k][0]]
        if not (s.chord > 0 and (s.dx * e[0] + s.dy * e[1]) / s.chord >= cos_tol
                and s.straightness >= params.min_straightness):
            return None
    rho = np.array([strokes[k].rho for k in good])
    d = float(np.median(rho))
    if not params.min_d <= d <= params.max_d:
        return None
    ratio = rho / d
    if good[0] == 0:  # the first stroke starts from rest: it may be short
        ratio[0] = max(ratio[0], min(1.0, ratio[0] / params.first_stroke_shortfall))
    if np.any(np.abs(ratio - 1.0) > MENDED_LENGTH_TOLERANCE):
        return None
    pauses = [b.t_start - a.t_end for a, b in zip(strokes, strokes[1:], strict=False)]
    if max(pauses) > params.max_gap or strokes[-1].t_end - strokes[0].t_start > params.max_duration:
        return None
    # The rhythm: stroke k of the cross starts at t0 + k * period.
    slot = np.array([tips[k][0] for k in good], float)
    start = np.array([strokes[k].t_start for k in good])
    period, t0 = np.polyfit(slot, start, 1)
    if period <= 0 or np.any(np.abs(start - (t0 + period * slot)) > MENDED_RHYTHM * period):
        return None
    s, (a, b) = strokes[bad], tips[bad]
    span = b - a
    length = float(np.median([strokes[k].t_end - strokes[k].t_start for k in good]))
    # A first move that stands for the first two strokes is where a passer-by merged with
    # the tool as the cross began: it may have begun before the cross and run anywhere;
    # the five strokes after it carry the cross.
    opening = bad == 0
    if (not opening and s.t_start < t0 + (a - 0.5) * period) or \
            s.t_end > t0 + (b - 1) * period + length + 0.5 * period:
        return None
    if not opening and s.rho > (span + 1) * d:
        return None
    if span == 1:
        e = CROSS_DIRECTIONS[a]
        if not (s.chord > 0 and (s.dx * e[0] + s.dy * e[1]) / s.chord
                >= math.cos(math.radians(params.angle_tolerance_deg))):
            return None
    pts = np.vstack([p for k in good for p in (strokes[k].start, strokes[k].stop)])
    tmpl = np.vstack([CROSS_POINTS[t] for k in good for t in tips[k]])
    centre = (pts - d * tmpl).mean(axis=0)
    residual = float(np.sqrt(np.mean(np.sum((pts - centre - d * tmpl) ** 2, axis=1)))) / d
    if residual > min(MENDED_RESIDUAL, params.max_residual):
        return None
    fit = CrossFit(centre=(float(centre[0]), float(centre[1])), d=d, residual=residual,
                   strokes=tuple(strokes), numbers=tuple(a + 1 for a, _ in tips))
    return MendedCross(fit=fit, tips=tips, spoiled=bad)


def annotate_mended(strokes: Sequence[ToolStroke], mended: MendedCross) -> list[ToolStroke]:
    """``strokes`` (a mended cross's) with ``info["cross_tips"]``, the tips each runs
    between, and ``info["cross_spoiled"]`` on the one to leave out (read by
    :func:`~vbc_mbc.stages.calibration.calibrate_cross`)."""
    return [dataclasses.replace(s, info={**s.info, "cross_tips": mended.tips[k],
                                         "cross_spoiled": k == mended.spoiled})
            for k, s in enumerate(strokes)]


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


@dataclass
class ReadBack:
    """A session read back from a later cross (:func:`read_back`): its opening cross
    (seven strokes), its calibration, the moves from the cross on (the later cross's among
    them, the last), and whether a reader fed them read the later cross as the session's
    closing cross."""

    cross: list[ToolStroke]
    calibration: Calibration
    after: list[ToolStroke]
    closed: bool


class _Reversed:
    """A :class:`PaintedPixels` seen by a window fed frames backwards: frame ``index`` is
    ``last - index`` (which pixels step between two frames does not depend on the order)."""

    def __init__(self, painted: PaintedPixels, last: int) -> None:
        self._painted, self._last = painted, last

    def between(self, box: Box, index: int, prev: int | None) -> np.ndarray | None:
        return self._painted.between(box, self._last - index,
                                     None if prev is None else self._last - prev)


def _forward(s: ToolStroke, last: int, t_last: float) -> ToolStroke:
    """A move a backwards-fed window cut, as it ran forwards in time."""
    return ToolStroke(frame_start=last - s.frame_end, frame_end=last - s.frame_start,
                      times=(t_last - s.times)[::-1].copy(), points=s.points[::-1].copy(),
                      measured=s.measured[::-1].copy(), flow_length=s.flow_length,
                      end="rest", info={**s.info, "read_back": True})


def moves_before(cross: Sequence[ToolStroke], frames: Sequence[tuple[int, float, np.ndarray]],
                 box: Box, d: float, config: StagedConfig, protocol: MotionParams,
                 frame_dt: float, painted: PaintedPixels | None = None) -> list[ToolStroke]:
    """The tool's moves before ``cross`` (a cross of stroke ``d`` px a window on ``box``
    measured), oldest first, measured by a FRESH window stage on ``box`` fed ``frames``
    (full grey frames, oldest first, up to the cross's last) backwards in time from the
    cross's last frame, its tool point started where the cross ended: the window is locked
    on the tool there, so a passer-by behind the sender earlier drags it less than one
    that had to find the tool as the session began. It stops when the tool has not moved
    for ``window.lost_timeout`` (no session rests that long) or ``lookback.read_back``
    seconds before the cross."""
    end = cross[-1]
    last, t_last = end.frame_end, end.t_end
    reach = t_last - config.lookback.read_back
    tip = end.points[-1]
    stage = WindowStage(box, d, (float(tip[0]), float(tip[1])), config.window, protocol,
                        frame_dt)
    back = _Reversed(painted, last) if painted is not None else None
    moves: list[ToolStroke] = []
    prev: int | None = None
    for index, t, grey in reversed(frames):
        if index > last:
            continue
        if t < reach:
            break
        i, tt = last - index, t_last - t
        invalid = back.between(stage.box, i, prev) if back is not None else None
        moves.extend(stage.update(stage.crop(grey), tt, i, invalid))
        prev = i
        if tt - stage.last_motion_t > config.window.lost_timeout:
            break
    moves.extend(stage.flush("rest"))
    out = [_forward(s, last, t_last) for s in reversed(moves)]
    return [s for s in out if s.frame_end <= cross[0].frame_start]


def read_back(cross: Sequence[ToolStroke], frames: Sequence[tuple[int, float, np.ndarray]],
              box: Box, d: float, config: StagedConfig | None = None,
              protocol: MotionParams | None = None, frame_dt: float = 1.0 / 30.0,
              painted: PaintedPixels | None = None) -> ReadBack | None:
    """The whole session that ``cross`` (a cross of stroke ``d`` px that a window on
    ``box`` measured, seven or six strokes) closes, read back from the buffered ``frames``
    before it, or None.

    The moves before it (:func:`moves_before`) must hold a whole opening cross (seven
    strokes at the look-back's tolerances) that calibrates, and a FRESH reader on that
    calibration, fed the moves after it and then ``cross``, must leave its lead-in, read at
    least one symbol and close (the later cross read as the session's closing cross). Of
    several such crosses the latest wins. Nothing is shared with the caller's stages."""
    config = config or StagedConfig()
    protocol = protocol or MotionParams()
    if not config.lookback.read_back or not cross:
        return None
    moves = moves_before(cross, frames, box, d, config, protocol, frame_dt, painted)
    if not moves:
        return None
    # The cross among them that ends last (seven strokes, its last six, or a mended one: the
    # look-back's acceptance, :func:`find_cross`), at most a session before the later one.
    end = cross[0].frame_start
    anchor = CrossCandidate(centre=(0.0, 0.0), d=d, strokes=((end, end),), size=0.0)
    cut, at, n = find_cross(moves, anchor, replay_params(config), end - moves[0].frame_start)
    if at is None:
        return None
    opening = cut[at:at + n]
    cal = calibrate_cross(opening, protocol, config.reader.calibration)
    if cal is None:
        return None
    after = cut[at + n:] + list(cross)
    read = _trial_read(cal, after, protocol, config)
    if read is None:
        return None
    return ReadBack(opening, cal, after, read)


def _trial_read(cal: Calibration, moves: Sequence[ToolStroke], protocol: MotionParams,
                config: StagedConfig) -> bool | None:
    """Whether a fresh reader on ``cal`` fed ``moves`` closed, if it left its lead-in and
    read a symbol (refusing none of it); None if not."""
    reader = StrokeReader(cal, protocol, config.reader)
    symbols = 0
    for s in moves:
        symbols += sum(isinstance(e, Symbol) for e in reader.update(s))
        if reader.closed:
            break
    if not symbols or reader.refused is not None:
        return None
    return reader.closed
