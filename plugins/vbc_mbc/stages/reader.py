"""The stroke reader: the tool strokes of an open MBC session in, LVU events out (pure).

It gets every :class:`~vbc_mbc.stages.types.ToolStroke` after the opening cross (the lead-in
first) and a :class:`~vbc_mbc.stages.calibration.Calibration` fitted on that cross. Every
point is taken into the rectified window plane (``Calibration.to_plane``), where the symbol
circle is a circle of r_c about the origin, and read as a radius ``r`` (units of r_c) and an
unwrapped angle ``theta``:

* **lead-in**: the radial move out to the circle; its end (where it reaches the circle) is a
  known point (r_c, 0) and its duration a stroke of known length, both refit the calibration.
  A lead-in the window did not see whole (a passer-by in front of the tool: frames read as
  still) leaves the tool short of the circle; the first arc, a move leaving that rest along
  the plane's +-y when it is due after the cross, then re-anchors it: its rest is (r_c, 0),
  and the missed motion is added to every later point (``first_arc_angle``);
* **symbols**: the angle, on the circle, is followed through the samples as one stream, so the
  strokes' rests do not matter (a controller that rests inside a move, or blends two moves
  with no rest at all, gives the same stream). A symbol ends where the rotation *reverses*:
  the angle has come back ``reversal_lvu`` from its extreme. Its LVU is the angle swept from
  the previous extreme to this one over one LVU's angle; its uncertainty comes from the
  measured point noise, the calibration's, and the stretches that were bridged rather than
  measured; the clock (the sender's pace, fitted on its own strokes of known length) only
  lowers the confidence when it disagrees. A symbol goes out at the next reversal, once the
  swing after it proved a symbol's: a swing back too short or too fast for the sender is the
  tracked point dragged by an occluder, and the arc it cut is a Gap (``_reversal``);
* **lead-out and closing cross**: the tool leaves the circle inwards and reaches the cross's
  top tip; then it must visit the centre, the left tip, the centre, the bottom tip, the centre,
  the right tip and the centre in that order: a :class:`~vbc_core.lvu.Toggle` closes the session.
* **position lost**: the tool point is the window stage's integrated motion, so what the tool
  did while it was not seen for longer than ``max_bridge_s`` (frames the caller lost, told by
  :meth:`StrokeReader.unseen`, or a stretch a stroke marks unmeasured) is missing from every
  later point: they are off by an unknown shift. The session is then one Gap from there on
  (nothing after a Gap is read by the parser either), and its closing cross is recognised by
  its shape alone: the eight tips visited in order, relative to a rest taken as its first
  tip (the lead-out ends at rest there).

What cannot be read is a :class:`~vbc_core.lvu.Gap` naming why, never a guessed symbol: a
stretch hidden long enough for a reversal to hide in it, an arc too uncertain, a sender whose
pace is outside ``[min_pace, max_pace]`` (its whole session is one Gap; the close is still
recognised).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from vbc_core.lvu import Gap, LVUEvent, Symbol, Toggle
from vbc_core.params import ParamError, check_fields, check_mapping, param

from ..params import MotionParams
from .calibration import CROSS_TIPS, Calibration, CalibrationConfig, move_time
from .types import ToolStroke

log = logging.getLogger(__name__)


class ReaderConfigError(ParamError):
    """A reader parameter is out of range."""


@dataclass(frozen=True)
class ReaderConfig:
    """The stroke reader's thresholds (geometry in units of r_c or of one LVU)."""

    #: How far (LVU) the angle must come back from its extreme before that extreme counts as
    #: a reversal: above the angle noise of a tool point tracked to a fraction of a px on a
    #: circle of 11 px (5 m), well below the shortest symbol (1 LVU).
    reversal_lvu: float = param(0.3, 0.05, 0.9)
    #: Largest move (LVU of path) between the end of one stroke and the start of the next
    #: that is still taken as the tool creeping at rest (a lagging servo catching up moves
    #: up to ~0.3 LVU there); a larger jump is motion nobody saw (bridged).
    still_lvu: float = param(0.5, 0.0, 5.0)
    #: A sample counts as on the circle within this band of radii (units of r_c): wide
    #: enough for a calibration from a cross of a few px before the arcs refine it.
    circle_lo: float = param(0.75, 0.3, 0.99)
    circle_hi: float = param(1.25, 1.01, 3.0)
    #: Extremes are looked for among samples at least this near the circle (r_c): the
    #: lead-out leaves the circle within 20 deg of the radial, so its first samples add no
    #: angle above this radius.
    extreme_lo: float = param(0.85, 0.3, 0.99)
    #: The tool has left the circle inwards (the lead-out) below this radius (r_c).
    lead_out_r: float = param(0.6, 0.1, 0.95)
    #: A lead-in stroke that ends at rest this far out (units of r_c, on the cross's
    #: calibration) is the whole lead-in, its end the point (r_c, 0): the cross's strokes,
    #: cut short by the rests' detection, may measure the plane's scale 30-50 % off.
    lead_in_lo: float = param(0.6, 0.1, 1.0)
    lead_in_hi: float = param(2.0, 1.0, 5.0)
    #: The lead-in reaches the circle within this angle (rad) of the plane's +x axis.
    lead_in_angle: float = param(0.4, 0.05, 1.5, unit="rad")
    #: A move that leaves a rest inside the circle heading within this angle (rad) of the
    #: plane's +-y axis, when the first arc is due (``first_arc_slack``), is the first arc:
    #: the rest it leaves is the lead-in's end, the known point (r_c, 0), however much of
    #: the lead-in was seen (a passer-by in front of the tool hid it). 0: off.
    first_arc_angle: float = param(0.6, 0.0, 1.5, off=0.0, unit="rad")
    #: The first arc is due the protocol's dwell, lead-in and dwell after the cross ends,
    #: at the sender's pace, within this (s at pace 1): under half of the next arc's
    #: shortest start (one LVU and a dwell later), so a later arc is never taken for it.
    first_arc_slack: float = param(0.28, 0.0, 2.0, unit="s")
    #: A cross tip or the centre counts as visited within this distance (units of d).
    tip_tolerance: float = param(0.4, 0.05, 1.0)
    #: How far (units of d) the closing cross may lie from where the calibration puts it
    #: and still be recognised by its shape: the tool point is integrated motion, and over
    #: a session it drifts (a re-timed sender at 3 m drew its closing cross 0.43 d off).
    close_drift: float = param(0.75, 0.0, 3.0)
    #: Readable pace range (the sender's speed over the protocol's, measured on its own
    #: strokes of known length, stroke-cutting included). Below ``min_pace`` a sender rests
    #: too long inside its moves for rests and motion to be told apart; above ``max_pace`` a
    #: cross stroke lasts under 5 frames at 30 fps. Outside: the session is a Gap.
    min_pace: float = param(0.25, 0.01, 1.0)
    max_pace: float = param(2.0, 1.0, 20.0)
    #: A bridged (unmeasured) stretch longer than this (s) may hide a reversal (a blended
    #: reversal at 1.25x takes ~0.2 s): the arc around it is a Gap.
    max_bridge_s: float = param(0.15, 0.0, 5.0, unit="s")
    #: An arc whose reading is more uncertain than this (LVU, one sigma) is a Gap: the
    #: likeliest count would hold under 73 % of the probability. Below it the reading is a
    #: Symbol whose confidence is that probability (the parser tries the alternatives).
    max_sigma: float = param(0.45, 0.05, 2.0)
    #: Largest angular speed of the tool (rad/s) at pace 1, to bound what a bridged stretch
    #: can hide: the protocol's cruise speed over r_c, with margin for a faster profile.
    max_rate: float = param(2.0, 0.1, 20.0, unit="rad/s")
    #: The clock's reading of an arc (from its duration at the sender's pace) may differ from
    #: the geometry's by this fraction of it (at least 1 LVU x this) before it lowers the
    #: confidence: re-timed controllers take 5-40 % longer on short moves.
    clock_tolerance: float = param(0.5, 0.05, 5.0)
    #: The confidence is multiplied by this when the clock disagrees (soft evidence).
    clock_penalty: float = param(0.7, 0.0, 1.0)
    #: What a reversal's shortfall (LVU, see ``StrokeReader``) may be: a servo lag of
    #: 0.1-0.2 s rounds a reversal short by up to ~0.15 LVU when it rests there, more when
    #: the moves are blended.
    max_loss: float = param(0.4, 0.0, 1.0)
    #: Its uncertainty before any arc was read (LVU per reversal).
    loss_sigma: float = param(0.15, 0.0, 1.0)
    #: Arcs read within this of a whole count (LVU) tell the shortfall: wide enough to
    #: learn a large one from the first arcs, narrow enough that a misread arc (off by
    #: about one) does not.
    loss_fit: float = param(0.4, 0.05, 0.5)
    #: The shortfall's estimate is shrunk towards 0 by this many reversals' worth.
    loss_prior: float = param(1.0, 0.0, 100.0)
    #: Until the arcs read span this angle (rad) of the circle, each stroke refits the
    #: plane before its angle is followed (see ``_symbols``): a half circle fixes the
    #: ellipse's shape whatever the cross's strokes measured.
    young_span: float = param(3.2, 0.0, 6.3, unit="rad")
    #: How far (units of r_c, one sigma) an arc's own points may move the centre it is
    #: read about from the session's (see ``StrokeReader._arc_centred``); 0: not moved.
    drift_prior: float = param(0.1, 0.0, 1.0)
    #: Calibration thresholds used by the refits.
    calibration: CalibrationConfig = CalibrationConfig()

    def __post_init__(self) -> None:
        check_fields(self, ReaderConfigError, "reader parameter")
        if self.circle_lo >= self.extreme_lo or self.lead_out_r >= self.circle_lo:
            raise ReaderConfigError("reader radii must be lead_out_r < circle_lo < extreme_lo",
                                    "circle_lo")
        if not isinstance(self.calibration, CalibrationConfig):
            raise ReaderConfigError("reader parameter calibration must be a CalibrationConfig",
                                    "calibration")

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any] | None) -> ReaderConfig:
        """Build from a config table (``calibration`` a nested table); an unknown key or a
        bad value is an error naming it."""
        mapping = dict(mapping or {})
        nested = mapping.pop("calibration", None)
        kw = check_mapping(cls, mapping, ReaderConfigError, "reader parameter")
        return cls(**kw, calibration=CalibrationConfig.from_mapping(nested))


def _straight(points: np.ndarray, tol: float) -> bool:
    """Whether every point lies within ``tol`` x the chord of the line from the first point
    to the last (a polyline's length would grow with the noise of its many samples)."""
    chord = points[-1] - points[0]
    n = float(np.hypot(*chord))
    if n <= 0:
        return False
    rel = points - points[0]
    off = np.abs(rel[:, 0] * chord[1] - rel[:, 1] * chord[0]) / n
    return float(off.max()) <= tol * n


def _rows(s: ToolStroke, lo: int, hi: int) -> ToolStroke:
    """Rows ``lo``..``hi - 1`` of ``s`` as a stroke of their own (the first piece ends at
    rest where the second begins: a stroke's end is where nothing more was seen)."""
    return ToolStroke(frame_start=s.frame_start + lo, frame_end=s.frame_start + hi - 1,
                      times=s.times[lo:hi], points=s.points[lo:hi],
                      measured=s.measured[lo:hi], end=s.end if hi == len(s.times) else "lost",
                      info=s.info)


def _phi(x: float) -> float:
    return 0.5 * (1.0 + math.erf(x / math.sqrt(2.0)))


class StrokeReader:
    """Reads one open session's strokes (see the module docstring); one instance per session."""

    def __init__(self, calibration: Calibration, protocol: MotionParams,
                 config: ReaderConfig | None = None, channel: str = "motion") -> None:
        self.cfg = config or ReaderConfig()
        self.protocol = protocol
        self.channel = channel
        self._initial = calibration
        self.reset()

    # -- public interface -------------------------------------------------------------------

    def reset(self) -> None:
        """Forget everything read; back to the state right after the opening cross."""
        self.calibration = self._initial
        self._phase = "lead_in"
        self._refused: str | None = None
        self._checked = False
        self._px = np.zeros((0, 2))
        # Added to every stroke's points: the motion a re-anchored lead-in missed (px).
        self._shift = np.zeros(2)
        self._t = np.zeros(0)
        self._frame = np.zeros(0, int)
        self._measured = np.zeros(0, bool)
        self._off = np.zeros(0, bool)  # seen off the circle during the symbols
        self._stroke_start = np.zeros(0, bool)
        self._stroke_end = np.zeros(0, bool)
        self._sym0 = 0  # first sample of the symbols phase
        self._bound: int | None = None  # index of the current arc's start extreme
        self._sense = 0
        self._arcs = 0
        self._scan = 0  # samples before this one are scanned
        self._arc0: int | None = None  # the first arc's first sample
        self._gap_from, self._gap_until = -1, -1  # the samples the last Gap covered
        self._tip = 0  # closing: the next cross tip to visit (1..7), 0: top not yet reached
        self._lead_out_at = 0  # the lead-out's first sample (the closing cross comes after)
        # Position lost (see the module docstring): samples before ``_lost_at`` s are not
        # the closing cross's; rests from then on are tried as its first tip, those that
        # failed are dead; which tips a rest may be (the top only, or also the left when
        # the position was lost after the symbols, inside the cross).
        self._lost_at: float | None = None
        self._anchor_tips: tuple[int, ...] = (0,)
        self._dead: set[tuple[int, int]] = set()
        self._closed = False
        self._last_end = "rest"
        # The last arc read, its events held until the swing after it is known to be a
        # symbol's (``_reversal``), and its first sample; None: nothing held.
        self._pending: list[LVUEvent] | None = None
        self._pending_from = 0
        # The angle (LVU) a reversal loses, fitted on the arcs read near a whole count:
        # (sum of their shortfalls, sum of the reversals they span).
        self._loss = (0.0, 0.0)

    @property
    def closed(self) -> bool:
        """Whether the closing cross was read (a Toggle was emitted)."""
        return self._closed

    @property
    def refused(self) -> str | None:
        """Why this session is not read (a sender outside the readable pace), or None."""
        return self._refused

    @property
    def phase(self) -> str:
        """``lead_in``, ``symbols``, ``lead_out``, ``closing``, ``lost`` (the tool's position
        is lost, only the closing cross is looked for) or ``closed``."""
        return self._phase

    def update(self, stroke: ToolStroke) -> list[LVUEvent]:
        """Read one more stroke; the events it completes."""
        events: list[LVUEvent] = []
        if self._closed:
            return events
        if not self._checked:
            self._checked = True
            self._check_pace(self.calibration.clock.pace, stroke, events)
        unseen = self._unseen_rows(stroke)
        if unseen is not None:
            # Read what was seen before the stretch, then lose the position.
            k, m = unseen
            if k > 0:
                events += self._update(_rows(stroke, 0, k))
            t0 = float(stroke.times[k - 1] if k > 0 else stroke.times[0])
            end = min(m + 1, len(stroke.times) - 1)
            events += self.unseen(t0, float(stroke.times[end]), stroke.frame_start + k,
                                  stroke.frame_start + m)
            if k > 0:
                stroke = _rows(stroke, k, len(stroke.times))
        return events + self._update(stroke)

    def unseen(self, t_start: float, t_end: float, frame_start: int, frame_end: int
               ) -> list[LVUEvent]:
        """Frames ``frame_start``..``frame_end`` were not seen at all (the caller lost
        them): ``t_start`` is the time of the last frame seen before them, ``t_end`` of the
        first after. Longer than ``max_bridge_s``, what the tool did then is missing from
        every later point (see the module docstring): a Gap, unless the symbols were read
        already, and from then on only the closing cross is looked for."""
        events: list[LVUEvent] = []
        if self._closed or t_end - t_start <= self.cfg.max_bridge_s:
            return events
        if self._phase == "lost":
            self._lost_at = max(t_end, self._lost_at or t_end)
            return events
        self._release_pending(events)
        if self._phase in ("lead_in", "symbols") and self._refused is None:
            frame0 = frame_start
            if self._phase == "symbols" and self._bound is not None:
                frame0 = min(frame0, int(self._frame[self._bound]))
            t0 = float(self._t[self._bound]) if self._bound is not None and \
                self._phase == "symbols" else t_start
            events.append(Gap(f"{frame_end - frame_start + 1} frame(s) not seen "
                              f"({t_end - t_start:.2f} s): the tool's position is lost, the "
                              "session's symbols after them are not read",
                              t_start=min(t0, t_start), t_end=t_end, frame_start=frame0,
                              frame_end=frame_end, channel=self.channel))
        else:
            # After the symbols: the closing cross may be under way, its left tip may be
            # the first rest seen again.
            self._anchor_tips = (0, 2)
        log.info("tool not seen for %.2f s in the %s phase: position lost", t_end - t_start,
                 self._phase)
        self._phase = "lost"
        self._lost_at = t_end
        return events

    def _update(self, stroke: ToolStroke) -> list[LVUEvent]:
        events: list[LVUEvent] = []
        start = len(self._t)
        self._append(stroke)
        if self._phase == "lead_in":
            self._lead_in(start, stroke, events)
        if self._phase == "symbols":
            self._symbols(events)
        if self._phase in ("lead_out", "closing"):
            self._closing(events)
            if not self._closed:
                self._closing_shape(events, since=self._lead_out_at)
        if self._phase == "lost":
            self._closing_shape(events)
        return events

    def _unseen_rows(self, s: ToolStroke) -> tuple[int, int] | None:
        """The first run of rows ``k``..``m`` of ``s`` that were not measured for longer
        than ``max_bridge_s`` (from the row seen before them to the row after; a run that
        starts the stroke from its own first row: the rest before a stroke was seen), or
        None."""
        ok = s.measured.astype(bool)
        t = s.times
        i, n = 0, len(ok)
        while i < n:
            if ok[i]:
                i += 1
                continue
            j = i
            while j + 1 < n and not ok[j + 1]:
                j += 1
            t0 = float(t[i - 1] if i > 0 else t[0])
            t1 = float(t[j + 1]) if j + 1 < n else float(t[j])
            if t1 - t0 > self.cfg.max_bridge_s:
                return i, j
            i = j + 1
        return None

    def finish(self) -> list[LVUEvent]:
        """At the end of the stream: an arc under way cannot be confirmed (its end may still
        have been coming), so it is a Gap."""
        events: list[LVUEvent] = []
        self._release_pending(events)
        if self._phase == "symbols" and self._bound is not None and self._sense != 0 \
                and self._refused is None:
            lo = self._bound
            events.append(self._gap("the stream ended inside an arc", lo, len(self._t) - 1))
        self._phase = "closed" if self._closed else self._phase
        return events

    # -- samples ----------------------------------------------------------------------------

    def _append(self, s: ToolStroke) -> None:
        measured = s.measured.astype(bool).copy()
        if len(self._t):
            gap_t = s.t_start - self._t[-1]
            ends = self.calibration.to_plane(np.vstack([self._px[-1], s.points[0] + self._shift]))
            jump = float(np.hypot(*(ends[1] - ends[0])))
            # Between two strokes the window stage saw the tool at rest; it may creep there
            # (a servo catching up), too slowly to turn and come back by a reversal's
            # threshold. A larger jump, or a stroke that ended lost, is unobserved motion.
            still = max(self.cfg.still_lvu * self.protocol.lvu_length,
                        7.0 * self._noise() * self.calibration.r_c)
            if gap_t > 0 and (jump > still or self._last_end == "lost"):
                # The tool moved while no stroke followed it: unobserved motion.
                self._measured[-1] = False
                measured[0] = False
        self._last_end = s.end
        self._px = np.vstack([self._px, s.points + self._shift])
        self._t = np.concatenate([self._t, s.times])
        self._frame = np.concatenate([self._frame, np.arange(s.frame_start, s.frame_end + 1)])
        self._measured = np.concatenate([self._measured, measured])
        self._off = np.concatenate([self._off, np.zeros(len(measured), bool)])
        edge = np.zeros(len(s.times), bool)
        start, end = edge.copy(), edge.copy()
        start[0], end[-1] = True, True
        self._stroke_start = np.concatenate([self._stroke_start, start])
        self._stroke_end = np.concatenate([self._stroke_end, end])

    def _polar(self, lo: int = 0, cal: Calibration | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
        """(r in units of r_c, wrapped angle) of samples ``lo``: in the rectified plane (of
        ``cal``, default the session's calibration)."""
        cal = cal or self.calibration
        m = cal.to_plane(self._px[lo:])
        return np.hypot(m[:, 0], m[:, 1]) / cal.r_c, np.arctan2(m[:, 1], m[:, 0])

    def _arc_centred(self, b: int, e: int) -> Calibration:
        """The calibration with its centre moved to fit the arc of samples ``b``..``e``
        (axes kept): the tool point is integrated motion and drifts over a session, so
        the centre the whole session's arcs give is off for this arc by the drift since
        the average. The move is shrunk towards 0 by a prior of ``drift_prior`` r_c (an
        arc of one LVU fixes the centre along its radius, not across it)."""
        cal = self.calibration
        sigma = self.cfg.drift_prior * cal.r_c
        idx = np.arange(b, e + 1)
        idx = idx[self._measured[idx]]
        if sigma <= 0 or idx.size < 5:
            return cal
        m = cal.to_plane(self._px[idx])
        keep = np.abs(np.hypot(m[:, 0], m[:, 1]) / cal.r_c - 1.0) <= self.cfg.calibration.arc_band
        m = m[keep]
        if len(m) < 5:
            return cal
        noise = max(self._noise() * cal.r_c, 1e-6)
        shift = np.zeros(2)
        for _ in range(5):
            q = m - shift
            rad = np.hypot(q[:, 0], q[:, 1])
            u = q / rad[:, None]  # d(rad)/d(shift) = -u
            res = np.concatenate([(rad - cal.r_c) / noise, shift / sigma])
            jac = np.vstack([-u / noise, np.eye(2) / sigma])
            step, *_ = np.linalg.lstsq(jac, -res, rcond=None)
            shift = shift + step
            if float(np.hypot(*step)) < 1e-4 * cal.r_c:
                break
        centre = cal.to_px(shift[None, :])[0]
        return replace(cal, centre=(float(centre[0]), float(centre[1])))

    def _noise(self) -> float:
        """Per-sample angular noise (rad) of the tool point: the robust spread of its second
        differences in the plane (sqrt 6 of a point's noise), over one r_c."""
        cal = self.calibration
        prior = max(cal.residual * cal.d / cal.r_c, 0.005)
        m = cal.to_plane(self._px)
        ok = self._measured
        if len(m) < 5:
            return prior
        d2 = m[2:] - 2.0 * m[1:-1] + m[:-2]
        d2 = d2[ok[2:] & ok[1:-1] & ok[:-2]]
        if len(d2) < 3:
            return prior
        mad = float(np.median(np.abs(d2 - np.median(d2, axis=0))))
        return max(1.4826 * mad / math.sqrt(6.0) / self.calibration.r_c, 1e-4)

    # -- lead-in ----------------------------------------------------------------------------

    def _lead_in(self, start: int, stroke: ToolStroke, events: list[LVUEvent]) -> None:
        cfg = self.cfg
        r, theta = self._polar(start)
        first_arc = self._first_arc(stroke, r)
        if not first_arc and not np.any(r >= cfg.lead_out_r):
            return  # still on the way out (a lead-in cut by a rest)
        whole = (not first_arc and start == 0 and stroke.end == "rest"
                 and stroke.measured_fraction == 1.0
                 and cfg.lead_in_lo <= r[-1] <= cfg.lead_in_hi
                 and _straight(stroke.points, 0.15))
        if whole:
            # Rest to rest from the centre to (r_c, 0): a known point (which also fixes the
            # scale the cross's short strokes measure least well) and a known duration.
            n = min(3, len(stroke.points))
            cal = self.calibration.with_known(stroke.points[-n:].mean(axis=0),
                                              (self.calibration.r_c, 0.0),
                                              cfg.calibration.lead_in_weight)
            cal = cal.with_clock([(move_time(self.protocol.r_c, self.protocol),
                                   stroke.duration)])
            self.calibration = cal
            self._check_pace(cal.clock.pace, stroke, events)
            r, theta = self._polar(start)
        elif first_arc:
            # The lead-in's end was not seen where it is: the rest this first arc leaves
            # is the known point (r_c, 0), and the motion the window missed on the way
            # out is missing from every later point alike (integrated motion).
            shift = self.calibration.to_px(np.array([[self.calibration.r_c, 0.0]]))[0] \
                - self._px[start]
            log.info("first arc from a rest %.2f r_c out: the lead-in's end re-anchored "
                     "(%.1f, %.1f px)", float(r[0]), float(shift[0]), float(shift[1]))
            self._shift = self._shift + shift
            self._px[start:] += shift
            r, theta = self._polar(start)
        on = np.flatnonzero(r >= cfg.circle_lo)
        if not on.size:
            return
        k = int(on[0])
        if abs(math.remainder(float(theta[k]), 2 * math.pi)) > cfg.lead_in_angle:
            events.append(self._gap(f"the lead-in reached the circle {math.degrees(theta[k]):.0f}"
                                    " deg off the protocol's +x axis", start, start + k))
        self._phase = "symbols"
        self._sym0 = start + k
        self._scan = self._sym0

    def _first_arc(self, stroke: ToolStroke, r: np.ndarray) -> bool:
        """Whether ``stroke`` (``r``: its samples' radii) is the first arc leaving a rest
        short of the circle (see ``first_arc_angle``): it starts measured, inside
        ``circle_lo``, when the first arc is due, and heads along +-y in the plane over
        its first ``reversal_lvu`` LVU of path."""
        cfg, cal, p = self.cfg, self.calibration, self.protocol
        if cfg.first_arc_angle <= 0 or r[0] >= cfg.circle_lo or not stroke.measured[0] \
                or not math.isfinite(cal.t_end) or cal.clock.pace <= 0:
            return False
        due = (2.0 * p.dwell + move_time(p.r_c, p)) / cal.clock.pace
        if abs(stroke.t_start - cal.t_end - due) > cfg.first_arc_slack / cal.clock.pace:
            return False
        m = cal.to_plane(stroke.points)
        far = np.flatnonzero(np.hypot(*(m - m[0]).T) >= cfg.reversal_lvu * p.lvu_length)
        if not far.size or not bool(np.all(stroke.measured[:far[0] + 1])):
            return False
        dx, dy = m[far[0]] - m[0]
        return abs(abs(math.atan2(dy, dx)) - 0.5 * math.pi) <= cfg.first_arc_angle

    def _check_pace(self, pace: float, s: ToolStroke, events: list[LVUEvent]) -> None:
        if self._refused is not None or self.cfg.min_pace <= pace <= self.cfg.max_pace:
            return
        why = "too slow" if pace < self.cfg.min_pace else "too fast"
        self._refused = why
        log.info("sender at %.2fx the protocol's pace: %s to read", pace, why)
        events.append(Gap(f"the sender moves at {pace:.2f}x the protocol's pace: {why} to read "
                          f"(readable: {self.cfg.min_pace:g}-{self.cfg.max_pace:g}x); its "
                          "symbols are not read", t_start=s.t_start, t_end=s.t_end,
                          frame_start=s.frame_start, frame_end=s.frame_end,
                          channel=self.channel))

    # -- symbols ----------------------------------------------------------------------------

    def _symbols(self, events: list[LVUEvent]) -> None:
        cfg = self.cfg
        lo = self._sym0
        if self._covered() < cfg.young_span:
            # Until the arcs read span enough of the circle, the plane is mostly the
            # cross's (and the lead-in's): strokes of a few px whose lengths may be off by
            # tens of percent along one axis. The arc under way spans the angles its
            # extremes are looked for at, so it refits the plane before they are: on a
            # stretched plane the arc's far points fall off the circle and its extreme
            # would be taken short of them.
            self._refine(len(self._t) - 1)
        r, wrapped = self._polar(lo)
        theta = np.unwrap(wrapped)
        usable = self._measured[lo:] & (r >= cfg.circle_lo) & (r <= cfg.circle_hi)
        # A reversal must stand out of the angle noise of two samples (6 sigma), and never
        # less than ``reversal_lvu``.
        h = max(cfg.reversal_lvu * self.calibration.lvu_angle, 6.0 * self._noise())
        n = len(r)
        i = self._scan - lo
        lead_out = None
        while i < n:
            if self._measured[lo + i] and r[i] < cfg.lead_out_r:
                lead_out = i
                break
            if not usable[i]:
                # Seen, but off the circle (a passer-by's blob taken for the tool, a bad
                # point): no angle to read there.
                self._off[lo + i] = self._measured[lo + i]
                i += 1
                continue
            if self._bound is None:
                self._bound = lo + i
            b = self._bound - lo
            if self._sense == 0:
                delta = theta[i] - theta[b]
                if abs(delta) > h:
                    self._sense = 1 if delta > 0 else -1
                    # The arc starts at the opposite extreme of what came before.
                    seg = np.arange(b, i + 1)
                    seg = seg[usable[seg] & (r[seg] >= cfg.extreme_lo)]
                    if seg.size:
                        self._bound = lo + int(seg[np.argmin(self._sense * theta[seg])])
                    else:
                        self._sense = 0  # no start near the circle yet: wait for one
                i += 1
                continue
            seg = np.arange(b, i + 1)
            seg = seg[usable[seg] & (r[seg] >= cfg.extreme_lo)]
            if seg.size:
                e = int(seg[np.argmax(self._sense * theta[seg])])
                if r[i] >= cfg.extreme_lo and self._sense * (theta[e] - theta[i]) > h:
                    self._reversal(theta, r, usable, b, e, events)
                    self._bound = lo + e
                    self._sense = -self._sense
                    continue  # rescan from the new boundary
            i += 1
        self._scan = lo + (lead_out if lead_out is not None else n)
        if lead_out is None:
            return
        self._release_pending(events)
        if self._bound is not None and self._sense != 0:
            b = self._bound - lo
            seg = np.arange(b, lead_out)
            seg = seg[usable[seg] & (r[seg] >= cfg.extreme_lo)]
            if seg.size:
                e = int(seg[np.argmax(self._sense * theta[seg])])
                # Less than half an LVU since the last reversal is the lead-out's own turn
                # off the circle, not an arc (the shortest arc is one LVU).
                if abs(theta[e] - theta[b]) >= 0.5 * self.calibration.lvu_angle:
                    self._emit(theta, r, usable, b, e, events, last=True)
        start = self._bound if self._bound is not None else lo
        end = lo + lead_out - 1
        while end > start and self._off[end]:  # the lead-out's own way off the circle
            end -= 1
        unseen = max(self._bridged(start, end), self._longest(self._off, start, end))
        if unseen > cfg.max_bridge_s and not self._gapped(start):
            events.append(self._gap(f"the tool was not followed on the circle for {unseen:.2f} s "
                                    "before the lead-out", start, lo + lead_out))
        self._phase = "lead_out"
        self._close_from = lo + lead_out
        self._lead_out_at = lo + lead_out

    def _reversal(self, theta: np.ndarray, r: np.ndarray, usable: np.ndarray, b: int, e: int,
                  events: list[LVUEvent]) -> None:
        """The arc from extreme ``b`` to extreme ``e`` (relative indices) ended at a
        reversal: read it, its events held until the next reversal shows that this swing
        was a symbol's (or until the lead-out, a lost position or the end of the stream).

        An arc cut in two: the sender's smallest symbol is 1 LVU at its own pace, so a swing
        shorter than half an LVU, or one swept in less than half the time the sender needs
        for it, is no symbol but the tracked point dragged back and forth (an occluder
        crossing in front of the tool), and the arcs either side of it, running the same way
        round, are pieces of one arc. Read at its first reversal, the first piece (a 1 read
        below 1, which the parser never doubts) would complete whatever message it could;
        instead it and the swing are one Gap.
        """
        lo = self._sym0
        swing = abs(float(theta[e] - theta[b])) / self.calibration.lvu_angle
        seconds = float(self._t[lo + e] - self._t[lo + b])
        by_clock = self.calibration.clock.length(seconds, self.protocol) / \
            self.protocol.lvu_length
        if self._pending is not None and (swing < 0.5 or by_clock < 0.5 * swing):
            start, self._pending = self._pending_from, None
            self._arcs += 1
            events.append(self._gap(f"the tool point swung back {swing:.2f} LVU in {seconds:.2f}"
                                    " s and turned again (an occluder in front of the tool?): "
                                    "the arc it cut is not read", start, lo + e))
            return
        self._release_pending(events)
        held: list[LVUEvent] = []
        self._emit(theta, r, usable, b, e, held)
        self._pending, self._pending_from = held, lo + b

    def _release_pending(self, events: list[LVUEvent]) -> None:
        if self._pending is not None:
            events.extend(self._pending)
            self._pending = None

    def _extreme(self, theta: np.ndarray, r: np.ndarray, usable: np.ndarray, e: int,
                 noise: float) -> tuple[float, int]:
        """The angle of the extreme at sample ``e`` (relative index): the median of the
        contiguous samples around it within a noise band of it (a rest at the reversal gives
        many, a blended reversal few), and how many."""
        band = max(3.0 * noise, 0.01)
        ok = usable & (r >= self.cfg.extreme_lo)
        lo = hi = e
        while lo - 1 >= 0 and ok[lo - 1] and abs(theta[e] - theta[lo - 1]) <= band:
            lo -= 1
        while hi + 1 < len(theta) and ok[hi + 1] and abs(theta[e] - theta[hi + 1]) <= band:
            hi += 1
        return float(np.median(theta[lo:hi + 1])), hi - lo + 1

    def _reversal_loss(self) -> tuple[float, float]:
        """The angle (LVU) the tool falls short of at a reversal, and its uncertainty: the
        confident arcs' shortfall per reversal, shrunk towards 0 by ``loss_prior`` reversals."""
        total, n = self._loss
        cfg = self.cfg
        n0 = cfg.loss_prior
        loss = float(np.clip(total / (n + n0), -cfg.max_loss, cfg.max_loss))
        return loss, cfg.loss_sigma / math.sqrt(1.0 + n)

    def _emit(self, theta: np.ndarray, r: np.ndarray, usable: np.ndarray, b: int, e: int,
              events: list[LVUEvent], last: bool = False) -> None:
        """Read the arc from extreme ``b`` to extreme ``e`` (indices relative to the symbols
        phase) and emit its Symbol or Gap."""
        cfg = self.cfg
        lo = self._sym0
        sense = self._sense
        self._arcs += 1
        if self._refused is not None:
            return
        if self._arc0 is None:
            self._arc0 = lo + b
        # The arc's own points refine the calibration before it is read: the angles it
        # spans are the ones its reading needs right.
        self._refine(lo + e)
        r, wrapped = self._polar(lo, self._arc_centred(lo + b, lo + e))
        theta = np.unwrap(wrapped)
        usable = self._measured[lo:] & (r >= cfg.circle_lo) & (r <= cfg.circle_hi)
        noise = self._noise()
        v0, n0 = self._extreme(theta, r, usable, b, noise)
        v1, n1 = self._extreme(theta, r, usable, e, noise)
        unit = self.calibration.lvu_angle
        measured_raw = sense * (v1 - v0) / unit
        # A servo that lags rounds every reversal short of its extreme, by the same angle at
        # each: the arcs already read tell how much (decision-directed, shrunk to 0).
        ends = (1.0 if self._arcs > 1 else 0.0) + (1.0 if not last else 0.0)
        loss, loss_sigma = self._reversal_loss()
        raw = measured_raw + ends * loss
        # Uncertainty (LVU): the two extremes' noise, the calibration's, bridged stretches.
        var = (noise ** 2 / n0 + noise ** 2 / n1) / unit ** 2
        # An error of the calibration distorts angles periodically: each extreme's angle is
        # off by up to its angle error, whatever the arc's length.
        var += 2.0 * (self.calibration.angle_sigma / unit) ** 2 + (ends * loss_sigma) ** 2
        # A plane whose shape is off shows as the arc's points off the circle by about as
        # much as its angles are off (beyond the points' noise): the fit's covariance
        # cannot see a wrong point among the cross's ends, the arc itself can.
        on = np.arange(b, e + 1)
        on = on[usable[on]]
        shape = 0.0
        if on.size:
            off = float(np.sqrt(np.mean((r[on] - 1.0) ** 2)))
            shape = math.sqrt(max(off * off - noise * noise, 0.0))
            var += 2.0 * (shape / unit) ** 2
        bridged = max(self._bridged(lo + b, lo + e), self._longest(self._off, lo + b, lo + e))
        if bridged > cfg.max_bridge_s:
            events.append(self._gap(f"the tool was not seen for {bridged:.2f} s inside an arc "
                                    "(a reversal may hide there)", lo + b, lo + e))
            return
        rate = cfg.max_rate * self.calibration.clock.pace
        var += (0.5 * rate * bridged / unit) ** 2
        sigma = math.sqrt(var)
        log.debug("arc %.2f +- %.2f LVU: noise %.4f rad (%d, %d at the ends), calibration "
                  "%.4f rad, shape %.4f, shortfall %.2f +- %.2f, bridged %.2f s", raw, sigma,
                  noise, n0, n1, self.calibration.angle_sigma, shape, loss, loss_sigma,
                  bridged)
        if sigma > cfg.max_sigma:
            events.append(self._gap(f"arc too uncertain to read ({raw:.2f} +- {sigma:.2f} LVU)",
                                    lo + b, lo + e))
            return
        if raw < 0.5:
            events.append(self._gap(f"a reversal after {raw:.2f} LVU: no whole symbol",
                                    lo + b, lo + e))
            return
        k = max(1, int(round(raw)))
        conf = _phi((k + 0.5 - raw) / sigma) - _phi((k - 0.5 - raw) / sigma)
        seconds, single = self._arc_seconds(lo + b, lo + e, theta[b:e + 1])
        clock = self.calibration.clock
        if single and seconds > 0:
            by_clock = clock.length(seconds, self.protocol) / self.protocol.lvu_length
            log.debug("arc %.2f LVU by geometry, %.2f by the clock (%.2f s at pace %.3f)",
                      raw, by_clock, seconds, clock.pace)
            if abs(by_clock - raw) > cfg.clock_tolerance * max(raw, 1.0):
                conf *= cfg.clock_penalty
            elif conf >= 0.9 and abs(raw - k) < 0.25:
                self.calibration = self.calibration.with_clock(
                    [(move_time(k * self.protocol.lvu_length, self.protocol), seconds)])
        if abs(raw - k) < cfg.loss_fit and ends > 0:
            total, n = self._loss
            self._loss = (total + (k - measured_raw), n + ends)
        t0, t1 = float(self._t[lo + b]), float(self._t[lo + e])
        events.append(Symbol(lvu=k, raw=float(raw), confidence=float(min(max(conf, 0.0), 1.0)),
                             t_start=t0, t_end=t1, frame_start=int(self._frame[lo + b]),
                             frame_end=int(self._frame[lo + e]), channel=self.channel))

    def _covered(self) -> float:
        """The angle (rad) the arcs read so far span about the centre (0 before the first):
        how much of the circle's shape the calibration has seen."""
        if self._arc0 is None or self._bound is None or self._arcs == 0:
            return 0.0
        idx = np.arange(self._arc0, self._bound + 1)
        idx = idx[self._measured[idx]]
        if idx.size < 2:
            return 0.0
        m = self.calibration.to_plane(self._px[idx])
        theta = np.unwrap(np.arctan2(m[:, 1], m[:, 0]))
        return float(theta.max() - theta.min())

    def _refine(self, upto: int) -> None:
        """Refit the calibration on the arc points measured so far."""
        idx = np.arange(self._arc0 if self._arc0 is not None else self._sym0, upto + 1)
        idx = idx[self._measured[idx]]
        if idx.size >= 8:
            self.calibration = self.calibration.refined(self._px[idx], self.cfg.calibration)

    def _arc_seconds(self, b: int, e: int, theta: np.ndarray) -> tuple[float, bool]:
        """The arc's moving time, and whether it is one stroke rest to rest (only then does
        the clock, which times rest-to-rest moves, apply). ``theta`` is the angle (rad) of
        each sample from ``b`` on.

        An extreme is the median of the rest around a reversal, so the rest's samples may
        straddle the cut between two strokes: a cut whose both sides lie within
        ``reversal_lvu`` of the arc's start (or end) angle is that rest, and the arc's
        stroke starts (ends) there. Any other cut inside the arc is a stop mid-arc: the arc
        is more than one move and the clock does not time it.
        """
        unit = self.calibration.lvu_angle
        near = self.cfg.reversal_lvu * unit
        s0: int | None = None
        s1: int | None = None
        for i in range(b, e):
            if not (self._stroke_end[i] and self._stroke_start[i + 1]):
                continue
            a0, a1 = float(theta[i - b]), float(theta[i + 1 - b])
            if max(abs(a0 - theta[0]), abs(a1 - theta[0])) <= near and s1 is None:
                s0 = i + 1
            elif max(abs(a0 - theta[e - b]), abs(a1 - theta[e - b])) <= near:
                if s1 is None:
                    s1 = i
            else:
                return 0.0, False
        if s0 is None:
            # The stroke holding the arc's start: from its first sample.
            s0 = b
            while s0 > 0 and not self._stroke_start[s0]:
                s0 -= 1
        if s1 is None:
            s1 = e
            while s1 + 1 < len(self._t) and not self._stroke_end[s1]:
                s1 += 1
        starts = np.flatnonzero(self._stroke_start[s0 + 1:s1 + 1])
        ends = np.flatnonzero(self._stroke_end[s0:s1])
        if starts.size or ends.size:
            return 0.0, False
        return float(self._t[s1] - self._t[s0]), True

    def _bridged(self, b: int, e: int) -> float:
        """The longest stretch (s) of unmeasured samples that touches samples ``b``..``e``,
        from the measured sample before it to the one after (the time between two strokes
        is a rest the window stage saw, not a bridge)."""
        m = self._measured
        lo, hi = b, e
        while lo > 0 and not m[lo - 1]:
            lo -= 1
        while hi + 1 < len(m) and not m[hi + 1]:
            hi += 1
        return self._longest(~m, lo, hi)

    def _longest(self, mask: np.ndarray, lo: int, hi: int) -> float:
        """The longest time (s) from the sample before a run of ``mask`` samples within
        ``lo``..``hi`` to the sample after it."""
        longest, i = 0.0, lo
        while i <= hi:
            if not mask[i]:
                i += 1
                continue
            j = i
            while j + 1 <= hi and mask[j + 1]:
                j += 1
            t0 = self._t[i - 1] if i > 0 else self._t[i]
            t1 = self._t[j + 1] if j + 1 < len(mask) else self._t[j]
            longest = max(longest, float(t1 - t0))
            i = j + 1
        return longest

    # -- lead-out and closing cross ---------------------------------------------------------

    def _closing(self, events: list[LVUEvent]) -> None:
        cal = self.calibration
        d = cal.d
        tol = self.cfg.tip_tolerance * d
        lo = self._close_from
        m = cal.to_plane(self._px[lo:])
        targets = CROSS_TIPS * d
        for j in range(len(m)):
            if not self._measured[lo + j]:
                continue
            if float(np.hypot(*m[j])) > (self.cfg.circle_lo * cal.r_c) and self._tip > 0:
                # Back out towards the circle after the lead-out: not the closing cross.
                events.append(self._gap("the tool went back out during the closing cross",
                                        lo, lo + j))
                self._tip = 0
                continue
            if float(np.hypot(*(m[j] - targets[self._tip]))) <= tol:
                self._tip += 1
                if self._tip == 1:
                    self._phase = "closing"
                if self._tip == len(targets):
                    self._closed = True
                    self._phase = "closed"
                    events.append(Toggle(t=float(self._t[lo + j]),
                                         frame=int(self._frame[lo + j]), channel=self.channel,
                                         info={"closes": True, "symbols": self._arcs,
                                               **self.calibration.info()}))
                    return
        self._close_from = lo + len(m)

    def _closing_shape(self, events: list[LVUEvent], since: int | None = None) -> None:
        """The closing cross by its shape. Each rest (a stroke's first or last sample) seen
        since the loss (or from sample ``since`` on, when the position is not lost) is
        tried as the cross's first tip (or, after a loss past the symbols, its left tip),
        which fixes a shift; from there the remaining tips must be visited in order, within
        ``tip_tolerance`` d, without going back out towards the circle (then the rest was
        none of the cross's and is not tried again). With the position lost the shift is
        anything; otherwise at most ``close_drift`` d (what the integrated tool point
        drifts over a session)."""
        cal = self.calibration
        d = cal.d
        tol = self.cfg.tip_tolerance * d
        out = self.cfg.circle_lo * cal.r_c
        lost = since is None
        if lost:
            assert self._lost_at is not None
        m = cal.to_plane(self._px)
        targets = CROSS_TIPS * d
        ok = self._measured
        rest = (self._stroke_start | self._stroke_end) & ok
        rest &= (self._t >= self._lost_at) if lost else (np.arange(len(ok)) >= since)
        anchors = self._anchor_tips if lost else (0,)
        for a in np.flatnonzero(rest):
            for first in anchors:
                if (int(a), first) in self._dead:
                    continue
                shift = m[a] - targets[first]
                if not lost and float(np.hypot(*shift)) > self.cfg.close_drift * d:
                    self._dead.add((int(a), first))
                    continue
                tip = first + 1
                for j in range(int(a) + 1, len(m)):
                    if not ok[j]:
                        continue
                    p = m[j] - shift
                    if float(np.hypot(*p)) > out:
                        self._dead.add((int(a), first))
                        break
                    if float(np.hypot(*(p - targets[tip]))) <= tol:
                        tip += 1
                        if tip == len(targets):
                            self._closed = True
                            self._phase = "closed"
                            px = cal.to_px(shift[None, :])[0] - np.asarray(cal.centre)
                            shifted = {"shift_px": [round(float(v), 2) for v in px]}
                            events.append(Toggle(
                                t=float(self._t[j]), frame=int(self._frame[j]),
                                channel=self.channel,
                                info={"closes": True, "symbols": self._arcs,
                                      **({"position_lost": True} if lost else {}),
                                      **shifted, **cal.info()}))
                            return

    def _gapped(self, start: int) -> bool:
        """Whether a Gap already covers the samples from ``start`` on."""
        return self._gap_until >= start and self._gap_until >= 0 and \
            self._gap_from <= start

    def _gap(self, reason: str, lo: int, hi: int) -> Gap:
        hi = min(max(hi, lo), len(self._t) - 1)
        self._gap_from, self._gap_until = lo, hi
        return Gap(reason, t_start=float(self._t[lo]), t_end=float(self._t[hi]),
                   frame_start=int(self._frame[lo]), frame_end=int(self._frame[hi]),
                   channel=self.channel)

