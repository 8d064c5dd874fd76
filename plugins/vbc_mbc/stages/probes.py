"""Probes: where part of a cross showed, a window at full resolution looks for the whole.

A passer-by walking right behind the sender merges with it in the search's downscaled
flow, so no search track sees the cross's seven strokes in a row: the track belongs to the
person for a while, then to the arm again. But any two consecutive strokes of the cross
(no two consecutive pairs point alike) tell which strokes they are and so where the
cross's centre is. A *probe* is a fresh :class:`~vbc_mbc.stages.window.WindowStage` placed
there: the window stage follows corners on the tool at full resolution and leaves out
motion faster than a sender, so a person behind the tool does not move its point. It is
run over the buffered frames from before the cross, then live on every frame, until its
own strokes hold a whole cross (seven consecutive moves with the cross's directions,
straightness, equal lengths and the template's ends, at the look-back's tolerances) or
the time the rest of the cross needs has run out.

:class:`ProbeSet` owns the probes (``propose`` / ``update`` / ``reset``). Of the probes
that saw a cross within a few frames of each other, the one whose cross is the largest is
the sender's tool (at 1 m the elbow is a blob of its own that traces a cross a third of the
tool's size, ending with it): :meth:`ProbeSet.update` returns it as a
:class:`~vbc_mbc.stages.types.CrossCandidate`, placed by the window's own measurement,
for the look-back to re-measure and the calibration to accept or refuse.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from vbc_core.params import ranges_of

from ..inplace import InPlace
from ..params import MotionParams
from ..shifts import Stroke
from ..toggle import CROSS_DIRECTIONS, CROSS_POINTS, CrossFit, CrossParams, match_cross, roi_radius
from .config import SearchConfig, WindowConfig
from .lookback import as_stroke, match_mended, split_tool_stroke
from .types import CrossCandidate, ToolStroke
from .window import WindowStage, window_box

log = logging.getLogger(__name__)

#: The largest ``window.max_blob_offset`` its declared range allows: a probe widens the
#: offset for its guessed centre, but never past what a user could configure.
_MAX_BLOB_OFFSET = float(ranges_of(WindowConfig)["max_blob_offset"].hi)

#: The smallest box side (px) a probe's own search looks at (OpenCV's DIS refuses an
#: image under 12 px a side; the search pads its changed box by as much).
_LOOK_AROUND_MIN_SIDE = 24

#: ``frames_since(index) -> (index, t, full grey frame)`` oldest first: the buffer.
FrameSource = Callable[[int], Iterable[tuple[int, float, np.ndarray]]]


@dataclass(frozen=True)
class Hypothesis:
    """Where a search track's last strokes put a cross: its centre and stroke length (frame
    px), which cross strokes they were (``first``: 0-based number of the first of them;
    ``last_first``: the latest numbering they also fit, the angle tolerance lets a pair
    fit more than one), when they ran, the track and the sender's size (blob radius, px)."""

    centre: tuple[float, float]
    d: float
    first: int
    count: int
    t_start: float
    t_end: float
    frame_start: int
    track_id: int
    size: float
    last_first: int = -1

    @property
    def latest(self) -> int:
        return max(self.first, self.last_first)


def hypothesis(strokes: Sequence[Stroke], offset: np.ndarray, params: CrossParams,
               count: int, track_id: int, size: float, max_ratio: float = 2.0,
               min_d: float | None = None) -> Hypothesis | None:
    """The cross that the last ``count`` of a track's ``strokes`` are consecutive strokes
    of (each pointing its way within the angle tolerance, straight, the longest at most
    ``max_ratio`` times the shortest, d in the plausible range), or None. ``offset``
    moves the integrated path to where the track's blob is (frame px)."""
    last = list(strokes)[-count:]
    if len(last) < count:
        return None
    cos_tol = math.cos(math.radians(params.angle_tolerance_deg))
    fits = [j for j in range(0, 8 - count)
            if all(s.chord > 0 and s.straightness >= params.min_straightness
                   and (s.dx * e[0] + s.dy * e[1]) / s.chord >= cos_tol
                   for s, e in zip(last, CROSS_DIRECTIONS[j:j + count], strict=True))]
    if not fits:
        return None
    first = fits[0]
    lengths = np.array([s.rho for s in last])
    measured = float(np.median(lengths))
    if not (params.min_d if min_d is None else min_d) <= measured <= params.max_d:
        return None
    if lengths.max() > max_ratio * lengths.min():
        return None
    # The centre lies on the path the strokes were measured on (read short, it is short
    # throughout); the window is sized for a cross of at least the smallest d.
    centre = last[-1].stop - measured * CROSS_POINTS[first + count] + offset
    d = max(measured, params.min_d)
    return Hypothesis(centre=(float(centre[0]), float(centre[1])), d=d, first=first,
                      count=count, t_start=last[0].t_start, t_end=last[-1].t_end,
                      frame_start=last[0].frame_start, track_id=track_id, size=size,
                      last_first=fits[-1])


@dataclass
class Probe:
    """One window looking for a whole cross (see the module docstring)."""

    hyp: Hypothesis
    window: WindowStage
    t_expire: float
    strokes: list[ToolStroke] = field(default_factory=list)
    #: The whole cross its strokes hold (index of its first stroke), and the frame it was
    #: seen at; None: not yet.
    cross_at: int | None = None
    ready_index: int | None = None
    fit: CrossFit | None = None
    #: The newest frame the window has measured.
    last_index: int = -1
    #: An in-place probe (:meth:`ProbeSet.propose_in_place`): any cross its window sees
    #: counts, and is then placed (a probe of the usual size where the tool drew it).
    in_place: bool = False
    #: The first frame (index, time) it measured, and whether its window looks for the
    #: sender's blob as far as its centre may be off (:meth:`ProbeSet._window`).
    start: int = 0
    t_first: float = 0.0
    wide: bool = False


def whole_cross(strokes: Sequence[ToolStroke], params: CrossParams,
                accept: Callable[[int, CrossFit], bool] | None = None
                ) -> tuple[int, CrossFit] | None:
    """The latest seven consecutive ``strokes`` that form a whole cross (``params``), or
    the latest six that form its last six (a window opened while the first stroke ran
    misses it: the look-back, which starts earlier, re-measures it), or else the latest
    mended cross (:func:`~vbc_mbc.stages.lookback.match_mended`: a passer-by spoiled one
    middle stroke, or two ran together), that ``accept(index of its first stroke, fit)``
    takes: that index and the fit (a mended one's ``numbers`` say which cross strokes its
    strokes begin), or None."""
    conv = [as_stroke(s) for s in strokes]
    for n in (7, 6):
        p = dataclasses.replace(params, allow_missing_first=n == 6, max_missing_first=1)
        for i in range(len(conv) - n, -1, -1):
            fit = match_cross(conv[i:i + n], p)
            if fit is not None and len(fit.strokes) == n and (accept is None
                                                             or accept(i, fit)):
                return i, fit
    for n in (7, 6):
        for i in range(len(conv) - n, -1, -1):
            mended = match_mended(conv[i:i + n], params)
            if mended is not None and (accept is None or accept(i, mended.fit)):
                return i, mended.fit
    return None


def explains(hyp: Hypothesis, strokes: Sequence[ToolStroke], at: int, fit: CrossFit,
             max_ratio: float, max_lag: float) -> bool:
    """Whether the cross ``strokes[at:at + 7]`` (``fit``) is the one ``hyp`` proposed:
    one of its strokes began within ``max_lag`` s of the search's first, or ended within
    ``max_lag`` s of the search's last, and its d is within ``max_ratio`` of the search's
    (both ways). A probe's window may see some other cross (a passer-by's pieces, the
    elbow's); only the one whose strokes proposed it counts. (Any of its strokes: the
    search's pair may fit another numbering than the cross's, when an arm's blob bends its
    strokes at an angle of view. Either end: a window that misses the cross's first
    stroke, which the search's pair began with, still saw the second, which it ended
    with.)"""
    own = strokes[at:at + len(fit.strokes)]
    return (any(abs(s.t_start - hyp.t_start) <= max_lag
                or abs(s.t_end - hyp.t_end) <= max_lag for s in own)
            and 1.0 / max_ratio <= fit.d / hyp.d <= max_ratio)


class ProbeSet:
    """The live probes of one search; ``propose`` a hypothesis, ``update`` every frame."""

    def __init__(self, config: SearchConfig, window: WindowConfig, params: CrossParams,
                 protocol: MotionParams | None = None) -> None:
        self.cfg = config
        self.window_cfg = window
        self.params = params
        self.protocol = protocol or MotionParams()
        self.probes: list[Probe] = []
        self.opened = 0
        #: In-place probes opened so far (a diagnostic, like ``opened``).
        self.in_place_opened = 0
        #: Places an in-place probe looked at: (centre, reach px, until when).
        self._tried: list[tuple[tuple[float, float], float, float]] = []
        self._frames: FrameSource | None = None
        self._shape: tuple[int, int] = (0, 0)
        self._frame_dt = 1.0 / 30.0

    def reset(self) -> None:
        self.probes.clear()
        self._tried.clear()

    def covers(self, centre: tuple[float, float], d: float) -> bool:
        """Whether a live probe looks near ``centre`` already (within two stroke lengths)
        for a cross of about this size: its d within ``probe_length_ratio`` of ``d`` either
        way. A probe takes only a cross of its own size (:func:`explains`), so one sized for
        a passer-by's stride looks past the sender's cross drawn beside it, and must not
        keep a probe of the sender's size from opening there."""
        ratio = self.cfg.probe_length_ratio
        return any(math.hypot(p.hyp.centre[0] - centre[0], p.hyp.centre[1] - centre[1])
                   < 2.0 * max(d, p.hyp.d) and d <= ratio * p.hyp.d and p.hyp.d <= ratio * d
                   for p in self.probes)

    def propose(self, hyp: Hypothesis, t: float, frame_dt: float, shape: tuple[int, int],
                frames: FrameSource, placed: bool = False) -> bool:
        """Open a probe on ``hyp`` (unless one looks there already or ``probe_max`` are
        live; ``placed``: a cross an in-place probe saw, opened regardless, it lives only
        while it re-measures that cross) and measure it over the buffered ``frames``;
        whether one was opened."""
        c = self.cfg
        self._frames, self._shape, self._frame_dt = frames, shape, frame_dt
        if not placed and (len(self.probes) >= c.probe_max or self.covers(hyp.centre, hyp.d)):
            return False
        per_stroke = max(frame_dt, (hyp.t_end - hyp.t_start) / hyp.count)
        # What is left of the cross if the strokes were its first (their numbering may be
        # wrong: see :func:`explains`).
        remaining = 7 - hyp.count
        t_first = hyp.t_start - c.probe_patience * hyp.latest * per_stroke - c.probe_before
        start = hyp.frame_start - int(math.ceil((hyp.t_start - t_first) / frame_dt))
        self.opened += 1
        log.debug("probe on track %d at (%.0f, %.0f), d %.1f px: strokes %d-%d of a cross",
                  hyp.track_id, hyp.centre[0], hyp.centre[1], hyp.d, hyp.first + 1,
                  hyp.first + hyp.count)
        self.probes.append(self._measure(
            hyp, t + c.probe_patience * remaining * per_stroke + c.probe_cut_delay,
            start, t_first, frame_dt, wide=False))
        return True

    def _measure(self, hyp: Hypothesis, t_expire: float, start: int, t_first: float,
                 frame_dt: float, wide: bool) -> Probe:
        """A probe on ``hyp`` measured over the buffered frames from ``t_first`` on."""
        c = self.cfg
        assert self._frames is not None
        reach = hyp.size + c.probe_slack * hyp.d
        if wide and hyp.d <= c.probe_far_d:
            reach = max(reach, c.probe_wide_reach * roi_radius(hyp.d, self.protocol.alpha))
        box = window_box(hyp.centre, hyp.d, reach, self._shape, self.window_cfg, self.protocol)
        stage = self._window(box, hyp.centre, hyp.d, reach if wide else 0.0, frame_dt)
        probe = Probe(hyp, stage, t_expire, start=start, t_first=t_first, wide=wide)
        for index, ft, grey in self._frames(start):
            if ft >= t_first:
                self._step(probe, grey, ft, index)
        return probe

    def update(self, grey: np.ndarray, t: float, index: int) -> CrossCandidate | None:
        """Step every live probe on the full grey frame; the largest cross seen, once the
        first one seen has waited ``probe_wait_frames`` for a larger one."""
        for probe in list(self.probes):
            if probe.cross_at is None and t > probe.t_expire:
                self.probes.remove(probe)
                self._look_wider(probe)
                continue
            if probe.last_index < index:
                self._step(probe, grey, t, index)
            if probe.in_place and probe.cross_at is not None:
                self.probes.remove(probe)
                self._place(probe, t)
        ready = [p for p in self.probes if p.ready_index is not None]
        if not ready or min(p.ready_index for p in ready) + self.cfg.probe_wait_frames > index:
            return None
        best = max(ready, key=lambda p: p.fit.d if p.fit is not None else 0.0)
        self.probes.remove(best)
        return self._candidate(best, t, index)

    def _step(self, probe: Probe, grey: np.ndarray, t: float, index: int) -> None:
        w = probe.window
        probe.last_index = index
        new = w.update(w.crop(grey), t, index)
        if new and probe.cross_at is not None:
            probe.strokes.extend(new)  # after the cross: handed over with it, uncut
            return
        if not new:
            return
        for s in new:
            probe.strokes.extend(split_tool_stroke(s))
        c = self.cfg

        def ok(at: int, fit: CrossFit) -> bool:
            return probe.in_place or explains(probe.hyp, probe.strokes, at, fit,
                                              c.probe_length_ratio, c.probe_max_lag)

        found = whole_cross(probe.strokes, self.params, ok)
        if found is not None:
            probe.cross_at, probe.fit = found
            probe.ready_index = index
            log.info("probe on track %d saw a whole cross (d %.1f px)", probe.hyp.track_id,
                     probe.fit.d)

    def _look_wider(self, probe: Probe) -> None:
        """A probe that saw no cross in its time is measured once more over the same
        buffered frames, its window looking for the sender's blob as far as the probe's
        centre may be off (``wide``); a probe far off (d at most ``probe_far_d``) for each
        of ``probe_wide_rungs`` guesses of d in turn (the search's, then
        ``in_place_rung_ratio`` times less each, down to ``cross_min_d``), until one sees
        the cross, and failing all, around (:meth:`_look_around`).

        Its window looks only near its guessed tool point first: a passer-by's blob
        farther off, taken while the tool rests, spoils a stroke (at 5 m, with people
        behind the sender); but where the guess is off by more than that (the arm's
        blob's centroid is not the tool) it never saw the sender move. And far off the
        search's d is off by half either way (a tool seen end on moves along its own
        edges, which the downscaled flow hardly sees), while the window's thresholds
        scale with d: sized for a d half as large again, it seeded no corners on the
        tool's slower strokes and cut none of them."""
        if probe.wide or probe.in_place or self._frames is None:
            return
        c = self.cfg
        far = probe.hyp.d <= c.probe_far_d
        for i in range(c.probe_wide_rungs if far else 1):
            d = max(self.params.min_d, probe.hyp.d * c.in_place_rung_ratio ** i)
            if i and d >= probe.hyp.d * c.in_place_rung_ratio ** (i - 1):
                break  # at the smallest d already
            hyp = dataclasses.replace(probe.hyp, d=d)
            wide = self._measure(hyp, probe.t_expire, probe.start, probe.t_first,
                                 self._frame_dt, wide=True)
            if wide.cross_at is not None:
                log.debug("probe on track %d saw the cross looking wider (d %.1f px)",
                          probe.hyp.track_id, d)
                self.probes.append(wide)
                return
        if far and c.probe_look_around:
            self._look_around(probe)

    def _look_around(self, probe: Probe) -> None:
        """A probe that saw no cross looking wider: a search of its own at full resolution
        over the wide look's box and frames, and a cross one of its tracks drew there
        placed (:meth:`propose`, ``placed``) where the tool drew it. Far off in dim light
        the search's blob may be the arm's forearm alone, whose motion is no cross (the
        wrist's joints turn it sideways as the tool goes down) and whose centroid is two
        circle radii from the tool: the window's blob nearest the guessed point is then
        the forearm's again, while at full resolution the tool's own pixels pass the gate
        and form a track of their own."""
        from .search import SearchStage  # the search owns the probes: imported late

        c = self.cfg
        assert self._frames is not None
        hyp = probe.hyp
        reach = max(hyp.size + c.probe_slack * hyp.d,
                    c.probe_wide_reach * roi_radius(hyp.d, self.protocol.alpha))
        x0, y0, x1, y1 = window_box(hyp.centre, hyp.d, reach, self._shape, self.window_cfg,
                                    self.protocol)
        if min(x1 - x0, y1 - y0) < _LOOK_AROUND_MIN_SIDE:
            return  # clipped by the frame's edge to less than a search can look at
        local = SearchStage(dataclasses.replace(
            c, scale=1.0, probe_strokes=0, in_place_seconds=0.0, probe_hold=0.0,
            cross_min_d=min(c.cross_min_d, c.probe_min_d)), None, self.window_cfg,
            self.protocol)
        times: dict[int, float] = {}
        for index, ft, grey in self._frames(probe.start):
            if ft < probe.t_first:
                continue
            times[index] = ft
            cand = local.update(np.ascontiguousarray(grey[y0:y1, x0:x1]), ft, index)
            if cand is None or cand.frame_start not in times:
                continue
            first, last = cand.strokes[0], cand.strokes[-1]
            found = Hypothesis(
                centre=(cand.centre[0] + x0, cand.centre[1] + y0),
                d=max(cand.d, self.params.min_d), first=cand.first - 1,
                count=len(cand.strokes), t_start=times[first[0]],
                t_end=times.get(last[1], ft), frame_start=first[0],
                track_id=hyp.track_id, size=hyp.size)
            if self._placed(found, ft):
                log.info("probe on track %d: a cross at full resolution at (%.0f, %.0f), "
                         "d %.1f px", hyp.track_id, found.centre[0], found.centre[1],
                         found.d)
                return

    def _window(self, box: tuple[int, int, int, int], centre: tuple[float, float], d: float,
                reach: float, frame_dt: float) -> WindowStage:
        """A probe's window stage on ``box``, its tool point started at the top tip of a
        cross of ``d`` about ``centre``, motion capped at ``probe_max_speed``. Its centre
        is a guess off by up to ``reach`` px (the box is padded by as much: the search
        places a cross by the arm's blob, whose centroid is not the tool), so the sender's
        blob may be looked for that far from the guessed point too, not only
        ``window.max_blob_offset`` d (at 5 m that is a few px, less than the guess's
        error, and the window then saw no move at all), capped at the largest offset the
        window's configuration allows (a guess of d far below the blob's size would ask for
        more); 0: not."""
        top = np.asarray(centre) + CROSS_POINTS[0] * d
        cfg = dataclasses.replace(
            self.window_cfg, max_speed=self.cfg.probe_max_speed,
            max_blob_offset=min(_MAX_BLOB_OFFSET,
                                max(self.window_cfg.max_blob_offset, reach / max(d, 1e-6))))
        return WindowStage(box, d, (float(top[0]), float(top[1])), cfg, self.protocol,
                           frame_dt)

    def propose_in_place(self, ip: InPlace, track_id: int, t: float, frame_dt: float,
                         shape: tuple[int, int], frames: FrameSource) -> bool:
        """Look for a cross where a search track moves in place (:mod:`vbc_mbc.inplace`:
        passers-by spoiled the sender's strokes for the search, but its track stays where
        the sender is), unless a probe or a recent in-place probe looked there: a window
        around the track's median centre, padded by its extent, measured over the last
        ``in_place_replay`` s of buffered frames for each guess of the cross's d in turn
        (``in_place_d_per_size`` of the track's size, then ``in_place_rung_ratio`` times
        less: a window sized for a d too large takes in the passers-by). A cross one of
        them sees is placed (:meth:`_place`); if none does, the middle guess's window stays
        live for ``in_place_live`` s. Whether a probe was opened or placed."""
        c = self.cfg
        self._frames, self._shape, self._frame_dt = frames, shape, frame_dt
        self._tried = [e for e in self._tried if e[2] > t]
        reach = max(ip.extent, 2.0 * ip.size)
        near = [(p.hyp.centre, 2.0 * p.hyp.d + p.hyp.size) for p in self.probes]
        near += [(xy, r) for xy, r, _ in self._tried]
        if any(math.hypot(xy[0] - ip.centre[0], xy[1] - ip.centre[1]) < reach + r
               for xy, r in near):
            return False
        self._tried.append((ip.centre, reach, t + c.in_place_cooldown))
        self.in_place_opened += 1
        log.debug("in-place probe on track %d at (%.0f, %.0f): extent %.1f px, size %.1f px",
                  track_id, ip.centre[0], ip.centre[1], ip.extent, ip.size)
        slack = min(ip.extent, 2.0 * ip.size)
        keep: Probe | None = None
        for i in range(c.in_place_rungs):
            d = max(self.params.min_d, ip.size * c.in_place_d_per_size
                    * c.in_place_rung_ratio ** i)
            hyp = Hypothesis(centre=ip.centre, d=d, first=0, count=0, t_start=t, t_end=t,
                             frame_start=-1, track_id=track_id, size=ip.size)
            box = window_box(ip.centre, d, ip.size + slack, shape, self.window_cfg,
                             self.protocol)
            stage = self._window(box, ip.centre, d, ip.size + slack, frame_dt)
            probe = Probe(hyp, stage, t + c.in_place_live, in_place=True, wide=True)
            t_first = t - c.in_place_replay
            for index, ft, grey in frames(0):
                if ft >= t_first and probe.cross_at is None:
                    self._step(probe, grey, ft, index)
            if probe.cross_at is not None:
                if self._place(probe, t):
                    return True
            elif i == c.in_place_rungs // 2:
                keep = probe
        if keep is not None and len(self.probes) < c.probe_max:
            self.probes.append(keep)
            return True
        return False

    def _place(self, probe: Probe, t: float) -> bool:
        """A probe of the usual size on the cross an in-place ``probe`` saw, centred where
        its window measured it (plus the tool's corners' offset): its centre was a guess,
        and the window a session reads is sized by the cross. It must see that cross
        again (:func:`explains` of its strokes' times) to be proposed."""
        fit = probe.fit
        assert fit is not None and probe.cross_at is not None and self._frames is not None
        cross = probe.strokes[probe.cross_at:probe.cross_at + len(fit.strokes)]
        centre = np.asarray(fit.centre, np.float64)
        off = probe.window.corner_offset
        if off is not None:
            centre = centre + np.asarray(off)
        first = (fit.numbers[0] - 1) if fit.numbers else 7 - len(cross)
        hyp = Hypothesis(centre=(float(centre[0]), float(centre[1])), d=float(fit.d),
                         first=first, count=len(cross), t_start=cross[0].t_start,
                         t_end=cross[-1].t_end, frame_start=cross[0].frame_start,
                         track_id=probe.hyp.track_id, size=probe.hyp.size)
        if not self._placed(hyp, t):
            log.debug("in-place probe on track %d: no cross where its tool was (%.0f, %.0f)",
                      hyp.track_id, hyp.centre[0], hyp.centre[1])
            return False
        log.info("in-place probe on track %d: the cross at (%.0f, %.0f), d %.1f px",
                 hyp.track_id, hyp.centre[0], hyp.centre[1], fit.d)
        return True

    def _placed(self, hyp: Hypothesis, t: float) -> bool:
        """Whether a probe on ``hyp`` (a cross seen there: :meth:`propose`, ``placed``) saw
        that cross again in the buffered frames; it is kept only then."""
        assert self._frames is not None
        before = len(self.probes)
        self.propose(hyp, t, self._frame_dt, self._shape, self._frames, placed=True)
        placed = self.probes[-1] if len(self.probes) > before else None
        if placed is not None and placed.cross_at is None:
            self.probes.remove(placed)
            return False
        return placed is not None

    def _candidate(self, probe: Probe, t: float, index: int) -> CrossCandidate:
        """The probe's cross as a candidate, placed where its window measured it (the
        tool's corners, when tracked, correct the guessed start point)."""
        fit = probe.fit
        assert fit is not None and probe.cross_at is not None
        centre = np.asarray(fit.centre, np.float64)
        off = probe.window.corner_offset
        if off is not None:
            centre = centre + np.asarray(off)
        n = len(fit.strokes)
        cross = probe.strokes[probe.cross_at:probe.cross_at + n]
        return CrossCandidate(
            centre=(float(centre[0]), float(centre[1])), d=float(fit.d),
            strokes=tuple((s.frame_start, s.frame_end) for s in cross),
            size=probe.hyp.size, track_id=probe.hyp.track_id, residual=float(fit.residual),
            first=fit.numbers[0] if fit.numbers else 8 - n, index=index, t=t,
            measured=(probe.window, list(probe.strokes)))
