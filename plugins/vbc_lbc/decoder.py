"""Frames -> LVU events for light-based communication (LBC).

Pipeline per frame: an HSV in-range mask for the LED's colour and a saturation-blind mask for
its blown-out core; every core blob with the LED's colour around it is a light (white lamps
have no coloured fringe, coloured surfaces no saturated core). Lights are tracked, and each
track gets an on/off sample per frame. A track's samples become runs whose edges are placed
halfway between the frames either side (so timing comes from the video's timestamps, not an
assumed frame rate), runs become bursts split at dark runs surely longer than the IPI
threshold, and bursts become ToggleCommunications (TC: long pulses) or symbols (LVU = pulses
per burst). Until a TC is seen every light in the whole frame is tracked; once one has
signalled TC the decoder locks on it and looks only at a window around it until the closing
TC, a loss of signal, or the end of the stream.

Soft information: ``Symbol.raw`` is the LVU count the burst's total duration implies and
``Symbol.confidence`` the worst fit of any pulse, gap, the whole burst and the IPI after it to
the nominal timing, allowing for the frame-quantisation uncertainty of each edge.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np

from vbc_core.lvu import Gap, LVUEvent, SignalLost, Symbol, Toggle
from vbc_core.params import ParamError, Range, check_table, spec

from .bloom import bloom_kernel, bloom_touches
from .levels import LedLevels, SceneLevel
from .params import LedParams

log = logging.getLogger(__name__)

#: Decoder options a ``--config`` TOML may set (LED timing/colour come from LedParams), each
#: with its type and range (``vbc_core.params``): HSV thresholds are OpenCV's 0..255, pixel
#: counts and sizes are bounded so that no value makes a frame's work unbounded.
DECODER_FIELDS: dict[str, Range] = {
    "v_min": spec(100, 0, 255),
    "s_min": spec(60, 0, 255),
    "locked_s_min": spec(50, 0, 255),
    #: the ceiling of the automatic core threshold (a blown-out core; see vbc_lbc.levels)
    "core_v": spec(230, 0, 255),
    #: how far above the scene's bright level a light's core must be (grey levels)
    "core_margin": spec(8, 0, 255),
    "min_area": spec(3, 1, 10000, unit="px"),
    "min_color_px": spec(3, 0, 10000, unit="px"),
    "min_core_px": spec(2, 0, 10000, unit="px"),
    "bloom_px": spec(2, 1, 32, unit="px"),
    "track_radius": spec(10.0, 0.0, 1000.0, lo_open=True, unit="px"),
    "window": spec(32, 4, 1024, unit="px"),
    "max_tracks": spec(32, 1, 1024),
    #: 0: 2.5 IPI, at least 1 s.
    "lost_after": spec(0.0, 0.0, 600.0, unit="s"),
}
DECODER_DEFAULTS: dict[str, Any] = {k: r.default for k, r in DECODER_FIELDS.items()}


#: A locked track whose last step was at most this (px) is a still LED.
_STILL_PX = 1.5

#: A search track lit in fewer frames than this is a speck (noise) when tracks must be dropped:
#: a pulse of the protocol holds 3 frames at 30 FPS.
_SPECK_FRAMES = 3

#: How much (grey levels, brightest channel) a pixel's light must add to its box's background
#: for its hue to be read (see ``LbcDecoder._added_colour``), and how much colour (its
#: brightest less its weakest channel) the added light must carry: noise of a few levels has
#: none, and neither has a neutral light over a tinted background.
_ADDED_V = 24

#: How far (px, beyond bloom_px) a search box reaches around a core blob at most.
_SEARCH_BOX_PX = 4

#: A core of one pixel is a light's (with the LED's colour around it) if that pixel is at
#: least this bright: an LED far away has a core under two pixels wide, one of them
#: saturated, while sensor noise never reaches saturation from a room's level.
_SATURATED_V = 250

#: Once locked on an LED whose own core is at most this many pixels (a far one), a core of
#: one pixel at or above the LED's own threshold is a light too: the LED's threshold there
#: is calibrated from its own on and off levels, and such an LED turned far off its axis
#: from the camera keeps a single pixel under :data:`_SATURATED_V` though above that
#: threshold: without this, whole symbols were lost (the measured case: docs/protocol-lbc.md,
#: "a far LED's single core pixel").
_FAR_CORE_PX = 8.0

#: Above this many core blobs in an image the colour mask is made once for all of it.
_MANY_CORES = 12
#: the LED's colour signature: the median saturation of the ring 2-3 px outside its core
#: blob (its bloom). A locked LED's light is one whose ring keeps at least _PALE_FRACTION of
#: the ring saturation learnt from its own whole-core frames (after _RING_LEARN of them);
#: a white speck or a specular highlight on the arm has a grey ring however bright its core,
#: while the LED's ring keeps its colour in its half-exposed frames too. The fraction is well
#: under one half because a moving LED's ring pales when it leaves the surface it signalled
#: its TC over for another (the measured rings and the fractions tried: docs/hybrid.md,
#: session 33)
_PALE_FRACTION = 0.35
_RING_LEARN = 3


class LbcDecodeError(ParamError):
    """Input the LBC decoder cannot use (not a BGR image, time going backwards...)."""


@dataclass
class _Run:
    """A stretch of constant LED state; ``unc`` is the summed half-widths of its two edges."""

    on: bool
    start: float
    end: float
    unc: float
    frame_start: int
    frame_end: int

    @property
    def duration(self) -> float:
        return self.end - self.start


@dataclass
class _Burst:
    pulses: list[_Run]
    gaps: list[_Run]
    #: Seconds of darkness after the last pulse (>= the IPI threshold unless truncated) and
    #: its uncertainty; a tail shorter than the IPI lowers the confidence.
    tail: float
    frame: int
    tail_unc: float = 0.0  # 0: the dark had not ended (timeout, end of stream)
    #: The dark before the first pulse ``(seconds, uncertainty)``, if it was measured.
    head: tuple[float, float] | None = None
    #: The dark after it was nearer a gap, a lost pulse and a gap than an IPI: the burst and
    #: the next one may be one symbol whose middle pulse the camera lost.
    split: bool = False
    #: The dark before it, less how much the pulses either side of it fell short of their
    #: nominal length, is of a split symbol's kind (see :func:`_split_dark`), and the dark
    #: after the burst before did not already say so: a Gap goes before this one.
    split_before: bool = False
    #: The dark before it is long enough to hide a whole symbol (see :func:`_lost_dark`):
    #: a Gap goes before this one.
    lost_before: bool = False


class _Channel:
    """One light's on/off samples -> runs -> bursts. Pure bookkeeping, O(1) per frame."""

    def __init__(self, params: LedParams, max_on: float) -> None:
        self.p = params
        self.max_on = max_on
        self.state: bool | None = None
        self.prev_t = 0.0
        self.prev_frame = 0
        #: the last frame's lit fraction (None: not measured)
        self.prev_frac: float | None = None
        self.run_start: float | None = None
        self.start_unc = 0.0
        self.run_frame = 0
        self.pulses: list[_Run] = []
        self.gaps: list[_Run] = []
        self.steady = False
        self.head: tuple[float, float] | None = None
        #: A burst is closed at the latest once the dark has lasted this long for sure.
        self.timeout = params.ipi + params.pulse + params.gap
        #: How much the last pulse of the burst closed last fell short of its nominal length
        #: (None: none, or it was a TC), and whether the dark after it was flagged a split.
        self.last_short: float | None = None
        self.last_split = False

    def begin(self, on: bool, t: float, index: int, known_start: float | None) -> None:
        """First sample; ``known_start`` is the time the state began if known (else unknown)."""
        self.state, self.prev_t, self.prev_frame = on, t, index
        self.run_start, self.run_frame = known_start, index
        self.start_unc = 0.0 if known_start is None else t - known_start

    def dark_for(self, t: float) -> float:
        """Seconds the light has surely been off at ``t`` (0 if it is on)."""
        if self.state or self.run_start is None:
            return 0.0
        return t - self.run_start - self.start_unc

    def _edge(self, t: float, frac: float | None) -> tuple[float, float]:
        """Where the state changed between the last frame and this one, and the half-width of
        its uncertainty.

        Without lit fractions, halfway between the two frames. With them (the frames'
        integrated brightness over a fully lit frame's, see :func:`lit_fraction`), the lit
        time the two frames hold, counted from the edge, as if each exposure spanned its
        frame period: a frame straddling the edge says where in its period the edge was
        (exact for a full-period exposure; for a shorter one the error stays under the
        frame period less the exposure, half a period or less where midpoints err by up to
        one). A rising edge lies ``(f_prev + f_now)`` periods before this frame, a falling
        one that many periods after the last frame's period began.
        """
        period = t - self.prev_t
        mid, half = 0.5 * (self.prev_t + t), 0.5 * period
        if frac is None or self.prev_frac is None or period <= 0:
            return mid, half
        lit = min(2.0, max(0.0, self.prev_frac + frac))
        edge = t - lit * period if not self.state else self.prev_t - period + lit * period
        return min(t, max(self.prev_t - period, edge)), half

    def sample(self, on: bool, t: float, index: int,
               frac: float | None = None) -> _Burst | None:
        """Feed one frame's state; returns a burst once the dark after it is known.

        The burst is closed when the light returns after a dark longer than the IPI threshold
        (a shorter dark is a gap), or once the dark has surely lasted an IPI plus a pulse
        period (the sender paused or the session ended). The dark's length, compared with the
        IPI, goes into the confidence: too short and the IPI may have been a long gap, too long
        and a pulse may have been lost next to it.
        """
        if self.state is None:
            self.begin(on, t, index, None)
            self.prev_frac = frac
            return None
        burst = None
        if on != self.state:
            edge, half = self._edge(t, frac)
            if self.run_start is not None:
                run = _Run(self.state, self.run_start, edge, self.start_unc + half,
                           self.run_frame, self.prev_frame)
                if not run.on and self.pulses and run.duration >= self.p.off_threshold:
                    # the dark, less how much the pulse before it fell short: an LED the
                    # camera lost for a moment takes its time from the pulses beside the
                    # lost one too (docs/protocol-lbc.md has the case that showed it)
                    burst = self._close(index, run.duration, run.unc)
                    burst.split = (self.last_short is not None and _split_dark(
                        run.duration - self.last_short, run.unc, self.p))
                    self.last_split = burst.split
                else:
                    self._completed(run)
                if not run.on and not self.pulses:
                    self.head = (run.duration, run.unc)  # the dark before the next burst
            else:
                self._reset()
                self.head = None
                self.last_short = None
            self.state, self.run_start, self.start_unc, self.run_frame = on, edge, half, index
        self.prev_t, self.prev_frame, self.prev_frac = t, index, frac
        if self.state and self.run_start is not None and t - self.run_start > self.max_on:
            if not self.steady:
                self.steady = True
                self._reset()
        if not self.state and self.pulses:
            dark = self.dark_for(t)
            # a TC is known once the dark after it is surely no gap: closing it then, not an
            # IPI and a pulse later, locks the decoder before the first symbol begins, so that
            # symbol is seen by the locked window (issue 29: a 2 whose first pulse fell in the
            # search, on a moving arm, lost it)
            if dark >= self.timeout or (
                    dark >= self.p.off_threshold
                    and _is_tc([r.duration for r in self.pulses], self.p,
                               [g.duration for g in self.gaps])):
                return self._close(index, dark, 0.0)
        return burst

    def flush(self, t: float, index: int) -> _Burst | None:
        """End of stream: the pending burst, if any, with whatever dark followed it."""
        if not self.state and self.pulses:
            return self._close(index, self.dark_for(t), 0.0)
        return None

    def _close(self, index: int, tail: float, tail_unc: float) -> _Burst:
        burst = _Burst(self.pulses, self.gaps, tail, index, tail_unc, self.head)
        if self.head is not None and self.last_short is not None and not self.last_split:
            # the dark before this burst, less how short the pulses either side of it were
            first = self._edge_short(last=False, tail=tail if tail_unc > 0 else None)
            burst.split_before = _split_dark(self.head[0] - self.last_short - first,
                                             self.head[1], self.p)
        if self.head is not None:
            burst.lost_before = _lost_dark(self.head[0], self.p)
        tc = _is_tc([r.duration for r in self.pulses], self.p, [g.duration for g in self.gaps])
        # (a lone pulse whose loss already explained the split before it lost it there, not
        # at its other edge: counted twice, one lost pulse at 5 m raised three Gaps)
        lone_split = burst.split_before and len(self.pulses) == 1
        self.last_short = None if tc else 0.0 if lone_split else self._edge_short(last=True)
        self.last_split = False
        self._reset()
        self.head = None
        return burst

    def _reset(self) -> None:
        self.pulses, self.gaps = [], []

    def _edge_short(self, last: bool, tail: float | None = None) -> float:
        """How much of the current burst's last (or first) pulse's shortfall lies at its
        outer edge, beside the dark between bursts: its shortfall less how much longer than
        nominal the dark on its other side was (a gap, or for a lone pulse the dark before it
        or ``tail`` after it), where the rest of the loss shows: an arm that hides the start
        of a burst's second pulse lengthens the gap inside the burst, not the IPI."""
        run = self.pulses[-1] if last else self.pulses[0]
        short = _shortfall(run, self.p)
        if not short:
            return 0.0
        if self.gaps:
            other = (self.gaps[-1] if last else self.gaps[0]).duration - self.p.gap
        else:
            dark = self.head[0] if last and self.head is not None else (
                None if last else tail)
            other = 0.0 if dark is None else dark - self.p.ipi
        return max(0.0, short - max(0.0, other))

    def _completed(self, run: _Run) -> None:
        if run.on:
            self.steady = False
            if run.duration > self.max_on:
                self._reset()
            else:
                self.pulses.append(run)
        elif self.pulses and run.duration < self.p.off_threshold:
            self.gaps.append(run)


#: How far a locked LED may be found from its last position: this many of its core radii
#: (at 1 m, r ~6 px, the cap track_radius applies; 8 radii lost the LED at 2 m behind the
#: moving arm's smeared bloom), never under _MIN_REACH_PX.
_REACH_PER_R = 12.0
_MIN_REACH_PX = 10.0

#: A light under 1/2.5 of a locked LED's core size within this many core radii of it is a
#: bolt head beside it lit by its bloom (measured at 1 m: 20 px from an LED of r ~5.7); one
#: farther out is the LED itself, moved and smeared by the arm (dim light, 1 m: the LED's
#: core shrank from 63-100 px to 25 as it moved 37 px in an IPI, and was left behind).
_BESIDE_PER_R = 5.0


#: How long (s) a light seen in the locked window while the LED was dark is remembered as
#: another light. Another device's LED blinks on its own rhythm: it may be dark in the
#: locked LED's last dark frame and light up just as the LED's next pulse is due, inside
#: the reach the LED's speed grew over the IPI, and a memory of one frame then took it for
#: the LED and read the rest of the session from it (docs/protocol-lbc.md has the case).
#: The memory spans a slow device blink's whole cycle plus an IPI, so such a light has
#: been seen lit in some dark of the LED's;
#: the LED never lights in its own darks, and on the arm it leaves a place faster.
_OTHER_MEMORY_S = 2.5

#: At most this many remembered lights (a bound on each frame's work).
_OTHER_MEMORY_ROWS = 256

#: Grid cells (4 px each) around a blown-out light left out of the scene's bright level: its
#: glow (a lamp of 16 px radius glows some 30 px out).
_GLOW_CELLS = 8


def _bright_level(frame: np.ndarray, blown: float = 255.0) -> float:
    """The 99.9th percentile of the brightest channel on a 1-in-16 grid of ``frame``, leaving
    out the lights: every cell at or above ``blown`` and its glow (:data:`_GLOW_CELLS`).

    The level says how bright the room is, so that a light is what stands above it. Lamps,
    glints and a sunlit window's blown-out patches are lights, not the room: counted in, one
    lamp of 0.1 % of the frame put the level at 255 and the threshold at its ceiling, and a
    small LED beside it kept a single core pixel, or none when diffused (widened DEV, dim
    rooms with a lamp at 2-5 m: no session found). Everything blown out: ``blown``'s level.
    """
    grid = np.ascontiguousarray(frame[::4, ::4])
    if not grid.size:
        return math.nan
    v = cv2.max(cv2.max(grid[..., 0], grid[..., 1]), grid[..., 2])
    lights = cv2.inRange(v, int(math.ceil(blown)), 255)
    room = None
    if cv2.countNonZero(lights):
        k = 2 * _GLOW_CELLS + 1
        room = cv2.bitwise_not(cv2.dilate(lights, np.ones((k, k), np.uint8)))
        if not cv2.countNonZero(room):
            return float(blown)
    cum = np.cumsum(cv2.calcHist([v], [0], room, [256], [0, 256]).ravel())
    level = float(np.searchsorted(cum, 0.999 * cum[-1]))
    # the room's top is its brightest 0.1 %, which noise lifts across any margin smaller
    # than itself: the level is raised by 3 sigma of the grid's pixel-to-pixel differences
    # (texture counts too: the safe side). Dim room, auto-exposure at gain ~3 (sigma ~18):
    # a patch of wall at the room's top flickered over a threshold 8 above it and signalled
    # a TC with no sender in view (widened DEV no-sender run).
    d = cv2.absdiff(v[:, 1:], v[:, :-1])
    sigma = 1.4826 * float(np.median(d if room is None else d[room[:, 1:] > 0])) / math.sqrt(2)
    return level + 3.0 * sigma


def _quartiles(values: np.ndarray) -> tuple[float, float, float]:
    """``np.percentile(values, (25, 50, 75))`` (linear interpolation, as NumPy computes it),
    without its overhead: this runs for every lit light in every frame."""
    s = np.sort(values.ravel()).astype(np.float64)
    n = len(s)
    out = []
    for q in (0.25, 0.5, 0.75):
        pos = q * (n - 1)
        lo = int(pos)
        hi = min(lo + 1, n - 1)
        f = pos - lo
        d = s[hi] - s[lo]
        out.append(float(s[hi] - d * (1.0 - f) if f >= 0.5 else s[lo] + d * f))
    return out[0], out[1], out[2]


def lit_energy(img: np.ndarray, x: float, y: float, half: int,
               others: np.ndarray | None = None) -> float:
    """A light's integrated brightness in the box of half-size ``half`` around ``(x, y)``:
    the brightest channel's excess over the box's border (its median, plus a noise margin
    of twice the border's spread and at least 8 grey levels), summed over the pixels nearer
    to it than to any of ``others`` (rows ``(x, y, ...)``: other lights, whose bloom may
    reach into the box).

    It grows with how long the exposure saw the light lit (roughly linearly: the halo does not
    saturate where the core does; a level of 0.5 measures 0.56-0.65 of a full frame's, from
    0.7 to 3 px cores), so over a fully lit frame's energy it is the frame's lit fraction.
    """
    h, w = img.shape[:2]
    cx, cy = int(round(x)), int(round(y))
    x0, y0 = max(cx - half, 0), max(cy - half, 0)
    x1, y1 = min(cx + half + 1, w), min(cy + half + 1, h)
    if x1 - x0 < 3 or y1 - y0 < 3:
        return 0.0
    box = img[y0:y1, x0:x1]
    v = cv2.max(cv2.max(box[..., 0], box[..., 1]), box[..., 2])
    border = np.concatenate((v[0], v[-1], v[1:-1, 0], v[1:-1, -1]))
    q1, med, q3 = _quartiles(border)
    base = med + max(8.0, 2.0 * (q3 - q1))
    excess = np.clip(v.astype(np.float64) - base, 0.0, None)
    if others is not None and len(others) and excess.any():
        # a pixel of the box is nearer to another light than to this one only if that
        # light lies within twice the box's farthest corner (the others beyond cannot matter)
        far = 2.0 * math.hypot(max(x - x0, x1 - 1 - x), max(y - y0, y1 - 1 - y)) + 1.0
        near = [(ox, oy) for ox, oy in np.asarray(others, np.float64)[:, :2]
                if 3.0 < math.hypot(ox - x, oy - y) <= far]  # (3 px: its own light)
        if near:
            # (only the pixels that count: the light's few lit ones, not the whole box)
            ys, xs = np.nonzero(excess)
            yy = (ys + y0).astype(np.float32)
            xx = (xs + x0).astype(np.float32)
            mine = (xx - x) ** 2 + (yy - y) ** 2
            keep = np.ones(len(xs), bool)
            for ox, oy in near:
                keep &= ~((xx - ox) ** 2 + (yy - oy) ** 2 < mine)
            excess[ys[~keep], xs[~keep]] = 0.0
    return float(excess.sum())


#: A frame at most this fraction as bright as the LED's fully lit frames is dark (its light
#: integrated over less than half the exposure): the gap between two pulses at distance,
#: where the bloom of a short dark still shows a core above threshold.
_LIT_HALF = 0.5

#: A locked LED's light whose core is at least this fraction of the LED's usual core size is
#: fully lit (a frame lit for part of its exposure shows a smaller core).
_WHOLE_CORE = 0.6

#: The lit fraction is used only while fully lit frames' energies spread by at most this
#: fraction of their mean (see ``_Track.lit_fraction``).
_LIT_STEADY = 0.15


def _predicted(tr: _Track, t: float, cap: float) -> tuple[float, float]:
    """Where a locked track's last velocity puts it at ``t`` (at most ``cap`` px away)."""
    if tr.t_seen is None:
        return tr.x, tr.y
    dx, dy = tr.vx * (t - tr.t_seen), tr.vy * (t - tr.t_seen)
    d = math.hypot(dx, dy)
    if d > cap:
        dx, dy = dx * cap / d, dy * cap / d
    return tr.x + dx, tr.y + dy


def _travel(tr: _Track, t: float, locked: bool = True) -> float:
    """How far (px) a track's last speed can have taken it since it was last followed: its
    velocity's, or for a ``locked`` LED :data:`_SPEED_MARGIN` times its speed between
    consecutive lit frames, if that is more."""
    if tr.t_seen is None:
        return 0.0
    speed = math.hypot(tr.vx, tr.vy)
    if locked:
        speed = max(speed, _SPEED_MARGIN * tr.speed)
    return speed * max(0.0, t - tr.t_seen)


#: A track's core size is learnt from this many lights before a much bigger one is "merged":
#: one half-exposed frame would set it too small, and the LED's full cores after it would be
#: refused as merged.
_AREA_LEARN = 3

#: A locked LED's reach grows at this many times its speed between consecutive lit frames:
#: its velocity, measured across the darks, is the chord of a path that turns (the arm's
#: circle turns about a radian in an IPI), so it lags the LED's speed, and an approach move
#: may speed it up in the dark (the dev cases are in docs/protocol-lbc.md).
_SPEED_MARGIN = 1.5

#: Time constant (s) of the smoothing of a locked LED's consecutive-frame speed.
_SPEED_TAU = 0.3

#: How far (px) a still light's core centroid wanders from frame to frame (noise, partly lit
#: frames): a step that short is no motion (read as speed, a still LED's jitter grows its
#: reach over a blinking neighbour, whose merged bloom the track then follows).
_JITTER_PX = 0.5


#: The local threshold (see ``_ring_median``) never asks for more than this: a saturated
#: core, 255, must stay above it.
_LOCAL_CAP = 250.0


def _ring_median(frame: np.ndarray, x: float, y: float, r: float) -> float:
    """The median of the brightest channel on the border of the box of half-size ``2 r + 4``
    around ``(x, y)``: the background around a light of core radius ``r`` (its core does not
    reach the border; a neighbour covering less than half of it does not move a median)."""
    h, w = frame.shape[:2]
    half = int(2.0 * r) + 4
    cx, cy = int(round(x)), int(round(y))
    x0, y0, x1, y1 = max(cx - half, 0), max(cy - half, 0), min(cx + half + 1, w), min(
        cy + half + 1, h)
    if x1 - x0 < 3 or y1 - y0 < 3:
        return 0.0
    box = frame[y0:y1, x0:x1]
    v = cv2.max(cv2.max(box[..., 0], box[..., 1]), box[..., 2])
    return float(np.median(np.concatenate((v[0], v[-1], v[1:-1, 0], v[1:-1, -1]))))


def _shortfall(run: _Run, p: LedParams) -> float:
    """How much a lit run fell short of the nominal length of the pulses it holds (s, >= 0):
    where the camera lost the LED at a pulse's end, that time was added to the dark beside
    it. (Frame quantisation moves an edge between a pulse and the dark beside it, so the
    dark less the shortfall keeps only the far edge's error.)"""
    period = p.pulse + p.gap
    n = max(1, int(round((run.duration + p.gap) / period - 0.25)))
    return max(0.0, n * p.pulse + (n - 1) * p.gap - run.duration)


def _split_dark(dark: float, unc: float, p: LedParams) -> bool:
    """Whether a dark between two bursts (s, its edges' uncertainty ``unc``) is nearer the
    darks that one symbol leaves when the camera loses ``n`` of its pulses (``gap + n *
    (pulse + gap)``: 300, 500 ms) than the darks between two symbols (an IPI, or an IPI and
    ``m`` pulses lost beside it: ``ipi + m * (pulse + gap)``: 400, 600 ms), the measurement
    given half its uncertainty's benefit of the doubt towards the IPI. Then the two bursts
    may be one symbol split in two, and the parser must not read a message from the pieces
    (widened DEV scenes, the moving arm at 3-5 m: a 4 read as 1, 2 and a 3 as 1, 1, and the
    parser read messages never sent from them). Darks beyond an IPI and two pulse periods
    (the sender paused) are not judged."""
    period = p.pulse + p.gap
    if dark > p.ipi + 2.0 * period or p.gap + period >= p.ipi:
        return False
    ipis = [p.ipi + m * period for m in range(2)]
    ipi = min(ipis, key=lambda d: abs(dark - d))
    toward = dark + (0.5 * unc if ipi > dark else -0.5 * unc)
    # two pulses lost only where that dark stands clear of both IPI kinds by the frames'
    # resolution (a 45 ms pulse at 30 FPS: 225 ms against 200 and 290 cannot be told apart)
    losts = [p.gap + period] + [p.gap + 2 * period] * all(
        abs(p.gap + 2 * period - d) >= 2.0 * unc for d in ipis)
    lost = min(abs(toward - d) for d in losts)
    return lost < min(abs(toward - d) for d in ipis)


def _lost_dark(dark: float, p: LedParams) -> bool:
    """Whether a dark between two bursts of a session (s) is nearer the dark a whole lost
    symbol of one pulse leaves (``2 ipi + pulse``: 900 ms) than the longest dark a symbol's
    neighbours explain (an IPI and a pulse lost on each side of it: ``ipi + 2 (pulse +
    gap)``, 800 ms). The two lie a pulse period apart and a measured dark errs by at most a
    frame period, so the midpoint tells them apart at 30 FPS; an error towards the Gap
    refuses a message, never invents one. A sender does not pause inside a session, so a
    symbol may be missing there, and the parser must not read a message without it (the
    symbols either side of a lost 1 made a clean session one symbol short)."""
    period = p.pulse + p.gap
    whole = 2.0 * p.ipi + p.pulse
    pieces = p.ipi + 2.0 * period
    return whole > pieces and dark > 0.5 * (whole + pieces)


def _fit(error: float, allowance: float, margin: float) -> float:
    """1 within the allowance, falling linearly to 0 at ``margin`` beyond it."""
    return float(min(1.0, max(0.0, 1.0 - max(0.0, abs(error) - allowance) / margin)))


def _is_tc(durations: list[float], p: LedParams, gaps: list[float] | None = None) -> bool:
    """Whether lit runs of these durations (and the ``gaps`` between them) make a TC:
    ``tc_pulses`` (or more) long pulses and nothing else, their gaps at least half the
    protocol's gap (two dark frames at 30 FPS for its 100 ms: a screen's brightness beating
    at 13 Hz dipped for one frame between two long stretches of one blue block and opened
    a session with no sender, widened DEV no-sender run), or one lit run as long as the
    whole TC (its inner gap lost) within a gap's length (half a TC pulse took another
    device's LED blinking 1 s on, 1 s off for a TC, and opened sessions with no sender in
    view)."""
    longs = sum(d >= p.on_threshold for d in durations)
    if longs >= p.tc_pulses and longs == len(durations):
        return all(g >= 0.5 * p.gap for g in gaps or ())
    tc_len = p.tc_pulses * p.tc_pulse + (p.tc_pulses - 1) * p.gap
    return len(durations) == 1 and abs(durations[0] - tc_len) <= p.gap


def _interpret_burst(burst: _Burst, p: LedParams) -> tuple[str, int, float, float]:
    """``(kind, lvu, raw, confidence)`` with kind ``"tc"`` or ``"symbol"``."""
    durations = [r.duration for r in burst.pulses]
    if _is_tc(durations, p, [r.duration for r in burst.gaps]):
        longs = sum(d >= p.on_threshold for d in durations)
        if longs == len(durations):
            return "tc", 0, float(longs), 1.0
        return "tc", 0, 1.0, 0.5  # a TC whose inner gap was lost
    period = p.pulse + p.gap
    scores: list[float] = []
    lvu = 0
    for run in burst.pulses:
        n = max(1, int(round((run.duration + p.gap) / period - 0.25)))
        nominal = n * p.pulse + (n - 1) * p.gap
        scores.append(_fit(run.duration - nominal, run.unc, p.on_threshold - p.pulse))
        if n > 1:  # pulses that ran together: the count is a guess
            scores.append(0.3)
        lvu += n
    for run in burst.gaps:
        scores.append(_fit(run.duration - p.gap, run.unc, p.off_threshold - p.gap))
    span = burst.pulses[-1].end - burst.pulses[0].start
    raw = (span + p.gap) / period
    span_unc = (burst.pulses[0].unc + burst.pulses[-1].unc) / (2.0 * period)
    scores.append(_fit(raw - lvu, span_unc, 0.5))
    by_span = max(1, int(round(raw)))
    if by_span != lvu and abs(raw - lvu) > 0.5 + span_unc:
        # the count and the duration disagree: a pulse lost to dropped frames inside the
        # burst still leaves the burst its length, so the duration is the better witness
        lvu = by_span
        scores.append(0.3)
    if burst.tail < p.off_threshold:  # the stream ended before the IPI completed
        scores.append(max(0.0, burst.tail / p.off_threshold))
    elif burst.tail < p.ipi:  # an IPI, but a short one: was it a long gap?
        scores.append(_fit(burst.tail - p.ipi, burst.tail_unc, p.ipi - p.off_threshold))
        if burst.tail_unc > 0:  # within the frames' uncertainty of the threshold: a toss-up
            scores.append(min(1.0, (burst.tail - p.off_threshold) / burst.tail_unc))
    elif burst.tail_unc > 0:  # a measured IPI longer than nominal: a last pulse lost in it?
        scores.append(_fit(burst.tail - p.ipi, burst.tail_unc, period))
    lost = 0.0  # pulse periods of darkness next to the burst that an IPI does not explain
    if burst.tail_unc > 0 and burst.tail > p.ipi:
        lost += max(0.0, burst.tail - p.ipi - burst.tail_unc) / period
    if burst.head is not None and burst.head[0] > p.ipi:  # ...or a first pulse lost?
        scores.append(_fit(burst.head[0] - p.ipi, burst.head[1], period))
        lost += max(0.0, burst.head[0] - p.ipi - burst.head[1]) / period
    # A pulse lost to the camera leaves its time as darkness beside the burst, not as a
    # shorter burst: ``raw`` counts up to one such pulse, so the soft information points at
    # the count above (a 2 whose first pulse was lost reads 1 at raw ~1.7, not a "1 measured
    # below 1" that the parser would trust; measured on a hybrid clip at 2 m, issue 29).
    raw += min(1.0, lost)
    return "symbol", lvu, raw, min(scores)


@dataclass
class _Track:
    x: float
    y: float
    r: float
    channel: _Channel
    last_on: float
    info: dict = field(default_factory=dict)
    area: float = 0.0  # smoothed core area (px)
    #: how many lights have set its area since it was (re)learnt: the first few set it
    #: freely (a first, half-exposed frame is small), only then is a bigger one "merged"
    area_n: int = 0
    step: float = 0.0  # how far the last followed detection moved it (px, locked mode)
    #: its own on / off brightness, measured since it was first seen (its TC calibrates it)
    levels: LedLevels | None = None
    #: locked mode: its image velocity (px/s, from the detections it followed) and when it
    #: was last followed, to look for it where it has gone in the dark, not only where it was
    vx: float = 0.0
    vy: float = 0.0
    t_seen: float | None = None
    #: locked mode: its speed (px/s) between consecutive lit frames, smoothed
    speed: float = 0.0
    #: locked mode: the integrated brightness of its fully lit frames (see lit_energy), its
    #: spread over them, and how many were seen
    full: float = 0.0
    full_var: float = 0.0
    full_n: int = 0
    _pending: tuple[int, float] | None = None
    _box: int | None = None
    #: frames it was seen lit in (search mode): a speck of noise is lit in one or two
    lit_frames: int = 0
    #: the core size (px) of its own light in the last frame, if one was matched to it
    seen_area: float | None = None
    #: the row of the last frame's lights that was its own light, whether or not it was
    #: taken as lit (merged, partly exposed); None: no light of its own
    candidate: int | None = None
    #: its colour signature: the smoothed ring saturation of its whole-core lights, and how
    #: many set it (see :data:`_PALE_FRACTION`)
    ring_s: float = 0.0
    ring_n: int = 0

    def energy_box(self) -> int:
        """The half-size (px) of the box its lit energy is measured in: fixed by its first
        fully lit frame, so that the energies compared are of one box. (Its core size follows
        the core threshold, which drops from the scene's to the LED's own at the lock: a box
        from each frame's core size measured the TC in a box of 20 px, the symbols in one of
        15, and every fraction 10-15 % off.)"""
        if self._box is not None:
            return self._box
        half = max(5, int(3.0 * self.r) + 3)
        if self.full_n > 0 or self._pending is not None:
            self._box = half
        return half

    def lit_fraction(self, energy: float, lit: bool, was_lit: bool,
                     index: int) -> float | None:
        """``energy`` (frame ``index``) over the fully lit frames' typical energy, or None
        while that is no measure of the light (fewer than 4 fully lit frames seen, or their
        energies spread by more than :data:`_LIT_STEADY` of their mean).

        A frame is fully lit when it and the frames either side of it are lit (``lit``,
        ``was_lit``: this frame and the last one): the frames at a run's ends may straddle
        its edges. The typical energy is an average over them, so it follows an LED that dims
        or brightens. The spread test matters: an LED whose core clips on a bright background
        (the simulator's nominal room at 2 m) has its energy set by how many pixels
        saturate, and a steady LED then measured 0.3-1.0 of its typical energy from frame to
        frame, where a dip meant nothing.
        """
        pending, self._pending = self._pending, ((index, energy) if lit and was_lit else None)
        if lit and pending is not None and pending[0] == index - 1:
            e = pending[1]
            if self.full <= 0:
                self.full = e
            else:
                dev = e - self.full
                self.full += 0.15 * dev
                self.full_var += 0.15 * (dev * dev - self.full_var)
            self.full_n += 1
        if self.full_n < 4 or self.full <= 0 or (
                math.sqrt(self.full_var) > _LIT_STEADY * self.full):
            return None
        return min(1.0, energy / self.full)


class LbcDecoder:
    """Decodes an LED's TC / burst pattern from BGR frames (``vbc_core.interfaces.Decoder``).

    Options are :class:`LedParams` fields (pulse, gap, ipi, tc_pulse, color, hues...) and the
    keys of :data:`DECODER_DEFAULTS`: HSV thresholds (``v_min``/``s_min`` for coloured pixels,
    ``core_v`` for the saturated core; a blob needs ``min_color_px`` coloured and
    ``min_core_px`` core pixels), blob size limits, the tracking radius (px), the locked
    window's half-size (px) and ``lost_after`` (s of darkness inside a session that mean the
    sender is gone; 0 means 2.5 IPI, at least 1 s).
    """

    channel = "lbc"

    def __init__(self, params: LedParams | None = None, **options: Any) -> None:
        led_opts = {k: v for k, v in options.items() if k not in DECODER_FIELDS}
        opts = check_table(DECODER_FIELDS, {k: v for k, v in options.items()
                                            if k in DECODER_FIELDS},
                           LbcDecodeError, "lbc decoder parameter")
        if params is None:
            params = LedParams.from_options(**led_opts)
        elif led_opts:
            raise LbcDecodeError(f"unknown LBC decoder option(s): {', '.join(sorted(led_opts))}",
                                 sorted(led_opts)[0])
        self.params = params
        self.v_min = int(opts["v_min"])
        self.s_min = int(opts["s_min"])
        self.locked_s_min = int(opts["locked_s_min"])
        self.core_v = int(opts["core_v"])
        self.core_margin = float(opts["core_margin"])
        self.min_area = int(opts["min_area"])
        self.min_color_px = int(opts["min_color_px"])
        self.min_core_px = int(opts["min_core_px"])
        self.track_radius = float(opts["track_radius"])
        self.window = int(opts["window"])
        self.max_tracks = int(opts["max_tracks"])
        self.bloom_px = int(opts["bloom_px"])
        lost = opts["lost_after"]
        self.lost_after = float(lost) if lost else max(2.5 * params.ipi, 1.0)
        if self.lost_after <= params.ipi + params.pulse + params.gap:
            raise LbcDecodeError(
                f"lbc decoder parameter lost_after ({self.lost_after} s) must exceed an IPI "
                "plus a pulse period", "lost_after")
        self.max_on = (
            params.tc_pulses * params.tc_pulse + (params.tc_pulses - 1) * params.gap
            + params.tc_pulse
        )
        #: The core threshold while searching: the scene's bright level plus core_margin,
        #: at most core_v and at least v_min (core_v, if lower: then it is the threshold;
        #: see vbc_lbc.levels); once locked, the LED's own on/off midpoint.
        self._floor = float(min(self.v_min, self.core_v))
        self._scene = SceneLevel(floor=self._floor, ceiling=float(self.core_v),
                                 margin=self.core_margin)
        self._ranges = self._hsv_ranges(self.s_min)
        # Once locked, the window holds the LED that signalled TC, and its colour only has to
        # tell it from white highlights: a moving LED's bloom is smeared over the arm by the
        # exposure and the codec's chroma, and its saturation sank below s_min (measured: S
        # 50-59 around a saturated core at 2 m in an mp4, so two pulses of a 4 were lost).
        self._locked_ranges = self._hsv_ranges(min(self.locked_s_min, self.s_min))
        #: How far a light's last velocity may carry its predicted place (px): a moving LED
        #: at 1 m travels 83 px/s (0.15 m/s), 33 px in an IPI
        self._reach_cap = max(self.track_radius, 60.0)
        self._tracks: list[_Track] = []
        self._locked: _Track | None = None
        #: the lights (rows ``x, y, core_px, t, sure``) of the locked window's frames in which
        #: the LED was dark, over the last :data:`_OTHER_MEMORY_S`: a light there then is not
        #: the LED (None: no dark frame yet in this session; see _remember_dark)
        self._dark: np.ndarray | None = None
        #: the time of the locked LED's last dark frame
        self._dark_t = -math.inf
        #: until when (s) the locked LED is surely dark after its opening TC (see
        #: _process_locked)
        self._quiet_until = -math.inf
        #: the time of the frame before this one (None: none)
        self._last_t: float | None = None
        #: the locked window's core threshold in the last frame (None: not locked)
        self._thr_used: float | None = None
        self._symbols: list[Symbol] = []
        self._prev_t: float | None = None
        self._index = -1
        self._kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3))
        self._ring_kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (7, 7))
        self._bloom_kernel = bloom_kernel(self.bloom_px)
        #: The lights seen in the last frame, rows ``(x, y, core_px)`` in full-frame pixels
        #: (the whole frame in search mode, the window once locked): the hybrid decoder masks
        #: them out of the motion channel's frames without detecting them a second time.
        self.lights: np.ndarray = np.empty((0, 3))

    # -- detection -------------------------------------------------------------------------

    def _hsv_ranges(self, s_min: int) -> list[tuple[np.ndarray, np.ndarray]]:
        return [
            (np.array([lo, s_min, self.v_min], np.uint8), np.array([hi, 255, 255], np.uint8))
            for lo, hi in self.params.hue_ranges
        ]

    @staticmethod
    def _colour(img: np.ndarray, ranges: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
        """Pixels of the LED's colour (uint8 0/255): its hue ranges, saturated, bright."""
        hsv = cv2.cvtColor(img, cv2.COLOR_BGR2HSV)
        color = cv2.inRange(hsv, ranges[0][0], ranges[0][1])
        for lo, hi in ranges[1:]:
            color |= cv2.inRange(hsv, lo, hi)
        return color

    def _added_colour(self, box: np.ndarray,
                      ranges: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
        """Pixels whose light *added* to the box's background (the median of its border) has
        the LED's colour (uint8 0/255): the bloom's own colour, whatever it lies on.

        On a bright, pale background a bloom is pale: a blue LED at 5 m in front of a sunlit
        wall (V 206-236) had S 15-50 around its core, under both saturation floors, and its
        pulses were seen only while the track sat still on it (widened DEV: a 3 split into
        1, 1 on the moving arm). What it adds there, (45, 0, 0) in BGR, is pure blue. A white
        highlight on a wall of the LED's colour adds white less that colour: not the LED's.
        The added light's colour must itself be :data:`_ADDED_V` levels, not only its
        brightness: a grey or white part brighter than a slightly tinted background adds
        white less that tint, the tint's complement at a high relative saturation but a few
        levels of colour (a white gripper bar over a bluish grey wall adds "yellow"), and was
        taken for a yellow LED lit steadily in its darks (docs/hybrid.md, session 31).
        """
        h, w = box.shape[:2]
        if h < 3 or w < 3:
            return np.zeros((h, w), np.uint8)
        border = np.concatenate((box[0], box[-1], box[1:-1, 0], box[1:-1, -1]))
        bg = np.median(border, axis=0)
        added = cv2.subtract(box, np.full_like(box, np.clip(bg, 0, 255).astype(np.uint8)))
        hsv = cv2.cvtColor(added, cv2.COLOR_BGR2HSV)
        out = np.zeros((h, w), np.uint8)
        for lo, hi in ranges:
            lo = lo.copy()
            lo[2] = _ADDED_V  # the excess is measured from the background up
            out |= cv2.inRange(hsv, lo, hi)
        chroma = cv2.subtract(cv2.max(cv2.max(added[..., 0], added[..., 1]), added[..., 2]),
                              cv2.min(cv2.min(added[..., 0], added[..., 1]), added[..., 2]))
        out &= cv2.compare(chroma, _ADDED_V, cv2.CMP_GE)
        return out

    def _ring_s(self, box: np.ndarray, blob: np.ndarray) -> float:
        """The median HSV saturation of the ring 2-3 px outside the core blob ``blob`` (uint8
        0/255 over ``box``): the LED's bloom, its colour signature (see
        :data:`_PALE_FRACTION`)."""
        ring = cv2.dilate(blob, self._ring_kernel)
        ring &= ~cv2.dilate(blob, self._kernel)
        sat = cv2.cvtColor(box, cv2.COLOR_BGR2HSV)[..., 1][ring > 0]
        return float(np.median(sat)) if sat.size else 0.0

    def _detect(self, img: np.ndarray, ox: int, oy: int,
                thr: float) -> tuple[np.ndarray, np.ndarray]:
        """The frame's (or the locked window's) lights: :meth:`_lights_in` with the search's
        colour test, or the locked window's once locked."""
        tr = self._locked
        one_px = tr is not None and 0 < tr.area <= _FAR_CORE_PX
        return self._lights_in(img, ox, oy, thr, tr is not None, one_px)

    def _lights_in(self, img: np.ndarray, ox: int, oy: int, thr: float,
                   relaxed: bool, one_px: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Lights as rows ``(x, y, core_px, colour_px, peak_v, ring_s)`` in full-frame pixels
        (``ring_s``: see :meth:`_ring_s`), and the core mask.

        The position is the centroid of the saturated core, not of the whole blob: noise and
        bloom make the coloured fringe ragged, the core is stable. The core mask (brightest
        channel, HSV's V, >= ``thr``: the scene's or the LED's own threshold, see
        :mod:`vbc_lbc.levels`) is made for the whole image; the colour test only
        in a box around each core blob big enough to hold its bloom (4 px plus 3 core
        sizes), so a 640x480 search frame costs one range test and a contour search, not a
        full HSV conversion and two labellings. ``relaxed``: the colour test takes the
        locked window's saturation floor (``locked_s_min``). ``one_px``: a core of one pixel
        needs only ``thr``, not :data:`_SATURATED_V` (see :data:`_FAR_CORE_PX`).
        """
        # V >= thr: some channel reaches thr, i.e. not all of them stay below it
        level = max(1, min(255, int(math.ceil(thr))))
        core = cv2.inRange(img, (0, 0, 0), (level - 1,) * 3)
        cv2.bitwise_not(core, dst=core)
        if not cv2.countNonZero(core):
            return np.empty((0, 6)), core
        # the core blobs by their outer contours (an order of magnitude cheaper than labelling
        # the whole image), in raster order of their first pixel like a labelling's
        contours, _ = cv2.findContours(core, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        n_blobs = len(contours)
        # (blobs too small to be a core dropped before sorting: most of a noisy frame's)
        single = level if one_px else _SATURATED_V
        boxed = [(r, c) for r, c in ((cv2.boundingRect(c), c) for c in contours)
                 if r[2] * r[3] >= self.min_core_px or int(img[r[1], r[0]].max()) >= single]
        boxed.sort(key=lambda rc: (int(rc[1][0, 0, 1]), int(rc[1][0, 0, 0])))
        ranges = self._locked_ranges if relaxed else self._ranges
        h, w = core.shape
        # Many blobs (a bright, speckled scene): one colour mask for the whole image, and an
        # integral image of it to drop the boxes without min_color_px coloured pixels at once.
        full = self._colour(img, ranges) if n_blobs > _MANY_CORES else None
        ii = cv2.integral(full) if full is not None else None
        rows = []
        for (x, y, bw, bh), c in boxed:
            m = 4 + 3 * max(bw, bh)  # the bloom reaches a few core sizes out
            if self._locked is None:
                # (searching, what is tested is the colour within bloom_px of the core and
                # its count in the box: a box reaching farther than that accepts exactly the
                # same lights, and a window's or lamp's box of three times its size was most
                # of a search frame's cost)
                m = min(m, _SEARCH_BOX_PX + self.bloom_px)
            x0, y0, x1, y1 = max(x - m, 0), max(y - m, 0), min(x + bw + m, w), min(y + bh + m, h)
            if ii is not None and (int(ii[y1, x1]) - int(ii[y0, x1]) - int(ii[y1, x0])
                                   + int(ii[y0, x0])) < 255 * self.min_color_px:
                continue
            # the blob itself: its pixel count and centroid (another blob may share its box)
            _, clab, cst, ccen = cv2.connectedComponentsWithStats(
                core[y:y + bh, x:x + bw], connectivity=8)
            k = clab[int(c[0, 0, 1]) - y, int(c[0, 0, 0]) - x]
            area = int(cst[k, cv2.CC_STAT_AREA])
            if area < self.min_core_px and not (
                    area == 1 and int(img[y, x].max()) >= single):
                continue
            if full is not None:
                color = full[y0:y1, x0:x1]
            else:
                color = self._colour(img[y0:y1, x0:x1], ranges)
                if self._locked is not None:
                    # (locked only: in the search, a flickering screen's pale blocks read as
                    # the LED's colour this way and opened a session with no sender)
                    # against the background just beyond its bloom (a far border of a big
                    # box may lie on another surface: see _added_colour)
                    n = _SEARCH_BOX_PX + self.bloom_px + max(bw, bh)
                    nx0, ny0 = max(x - n, x0), max(y - n, y0)
                    nx1, ny1 = min(x + bw + n, x1), min(y + bh + n, y1)
                    color[ny0 - y0:ny1 - y0, nx0 - x0:nx1 - x0] |= self._added_colour(
                        img[ny0:ny1, nx0:nx1], ranges)
            if cv2.countNonZero(color) < self.min_color_px:
                continue
            blob = np.zeros_like(color)
            blob[y - y0:y - y0 + bh, x - x0:x - x0 + bw][clab == k] = 255
            if not bloom_touches(color, blob, self._bloom_kernel, self.min_color_px):
                continue
            mask = cv2.dilate(color | core[y0:y1, x0:x1], self._kernel)
            _, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
            # the core blob's own component of the dilated union: its bloom, and only its
            # (two lights whose blooms touch stay two lights, each with the shared bloom)
            parent = labels[int(c[0, 0, 1]) - y0, int(c[0, 0, 0]) - x0]
            color_px = int(np.count_nonzero(labels[color > 0] == parent))
            if color_px >= self.min_color_px and stats[parent, cv2.CC_STAT_AREA] >= self.min_area:
                peak = float(img[y:y + bh, x:x + bw][clab == k].max())
                rows.append((ccen[k, 0] + x + ox, ccen[k, 1] + y + oy, float(area),
                             float(color_px), peak, self._ring_s(img[y0:y1, x0:x1], blob)))
        if not rows:
            return np.empty((0, 6)), core
        return np.array(rows, np.float64), core

    def _match(
        self, tracks: list[_Track], dets: np.ndarray, core: np.ndarray, ox: int, oy: int,
        t: float | None = None,
    ) -> tuple[list[bool], set[int], list[float | None]]:
        """Which tracks are lit this frame, which detections belong to a track, and each
        track's own light's peak brightness (None: not lit by a light of its own).

        A track is lit if the core mask is set within 2 px of it (robust when its bloom merges
        with a neighbour's), or if a light's core lies within ``track_radius`` and nearer to it
        than to any other track (it moved). Its position follows that light unless the light is
        much bigger than the track's own core (two lights merged into one blob).
        """
        lit = [False] * len(tracks)
        peaks: list[float | None] = [None] * len(tracks)
        claimed: set[int] = set()
        if not tracks:
            return lit, claimed, peaks
        h, w = core.shape[:2]
        pos = np.array([(tr.x, tr.y) for tr in tracks])
        for tr in tracks:
            tr.seen_area = None
            tr.candidate = None
        for ti, tr in enumerate(tracks):
            x, y = int(round(tr.x)) - ox, int(round(tr.y)) - oy
            # (not for a locked LED that moves: it rides on an arm, whose white parts then
            # pass under the track's last position in the dark gaps; measured: a false "on"
            # in an IPI at 1 m merged a symbol into the closing TC)
            still = self._locked is None or tr.step <= _STILL_PX
            if still and 0 <= x < w and 0 <= y < h:
                lit[ti] = bool(core[max(y - 2, 0) : y + 3, max(x - 2, 0) : x + 3].any())
        if len(dets):
            dist = np.hypot(dets[:, None, 0] - pos[None, :, 0], dets[:, None, 1] - pos[None, :, 1])
            from_last = dist
            if t is not None:
                # ...or from where its last velocity has taken it since (on an arm at 1 m in
                # dim light the LED moved 37 px in an IPI, beyond the reach of its small,
                # unsaturated core, and the session was lost; the arm's circle turns the
                # path, so both the last and the predicted position are tried)
                ahead = np.array([_predicted(tr, t, self._reach_cap) for tr in tracks])
                dist = np.minimum(dist, np.hypot(dets[:, None, 0] - ahead[None, :, 0],
                                                 dets[:, None, 1] - ahead[None, :, 1]))
            owner = np.argmin(dist, axis=1)
            reach = np.full(len(tracks), self.track_radius)
            if self._locked is not None:
                # How far a locked LED can have moved scales with its image size (with
                # distance): track_radius fits 1 m (an LED core of r ~6 px moving 42 px
                # between pulses); at 5 m (r ~2 px) a light 34 px away in an IPI was a
                # bright speck, not the LED, and read as a pulse (measured).
                reach = np.array([min(self.track_radius, max(_MIN_REACH_PX,
                                                             _REACH_PER_R * tr.r))
                                  if tr.r > 0 else self.track_radius for tr in tracks])
            if t is not None:
                # a moving light's path turns (the arm's circle: 1.3 rad in an IPI and an
                # edge at 1 m, 26 px off the straight prediction, measured) and its speed
                # changes while it is dark: the reach grows by how far its last speed can
                # have taken it since it was last seen
                reach = reach + np.array([_travel(tr, t, self._locked is not None)
                                          for tr in tracks])
            if self._locked is not None and t is not None:
                # a locked LED is looked for within its reach of where it was last seen,
                # the whole disk its speed can have covered (a predicted place is a guess
                # on a turning path, and a reach around it can take a second LED lit beside
                # the path for the LED); and a light that was lit in its last dark frame is another
                # light, however near (that second LED, lit while the locked one was dark)
                near = from_last[np.arange(len(dets)), owner] <= reach[owner]
                near &= ~np.array([self._was_lit(float(d[0]), float(d[1]), float(d[2]))
                                   for d in dets], bool)
                # ...and a light without the LED's colour signature is another light: a
                # white speck or a highlight on the arm, lit in the LED's darks, was taken
                # for the LED (shrunk) and followed until the track drifted onto a steady
                # light (hybrid, 1 m: the session lost, or a 1 read 9)
                sig = np.array([tr.ring_s if tr.ring_n >= _RING_LEARN else 0.0
                                for tr in tracks])
                near &= dets[:, 5] >= _PALE_FRACTION * sig[owner]
            else:
                near = dist[np.arange(len(dets)), owner] <= reach[owner]
            claimed = {int(di) for di in np.flatnonzero(near)}
            for ti, tr in enumerate(tracks):
                mine = np.flatnonzero(near & (owner == ti))
                if not mine.size:
                    continue
                # the nearest light of the track's own size: on a moving arm at 1 m the LED's
                # bloom lights white bolt heads beside it into small "lights" (cores of 4-50
                # px next to the LED's 126, measured), and following the nearest one made the
                # track hop between them and lose the LED
                cost = dist[mine, ti] / max(self.track_radius, 1.0)
                if tr.area > 0:
                    cost = cost + np.abs(np.log(np.maximum(dets[mine, 2], 1.0) / tr.area))
                di = int(mine[np.argmin(cost)])
                area = float(dets[di, 2])
                small = self._locked is not None and tr.area > 0 and area < tr.area / 2.5
                if small and from_last[di, ti] <= _BESIDE_PER_R * tr.r:
                    if (dets[mine, 2] >= tr.area / 2.5).any():
                        # a lit bolt head beside the LED, or a half-exposed LED: the LED is
                        # lit, but neither its centre nor its size is this blob's
                        lit[ti] = True
                        continue
                    # no light of the LED's size near it: a bolt head is lit by the LED's
                    # bloom, so this is the LED itself, shrunk (turned away, dimmer): it is
                    # followed and its size learnt down, boundedly (a narrow beam turning
                    # away shrinks its core several times; a track that kept its size stayed
                    # where it was and lost it)
                    tr.area = 0.7 * tr.area + 0.3 * max(area, tr.area / 2.5)
                    tr.r = math.sqrt(tr.area / math.pi)
                merged = tr.area > 0 and tr.area_n >= _AREA_LEARN and area > 2.5 * tr.area
                if merged and self._locked is not None and self._dark is not None:
                    # a locked LED's light merges only with a light that is there while the
                    # LED is dark: with none seen there in its darks, a bigger core is the
                    # LED's own (a diffused LED's core grows several times when its
                    # threshold drops with the camera's exposure; refused as merged, a whole
                    # pulse is lost)
                    merged = self._was_lit(float(dets[di, 0]), float(dets[di, 1]), area)
                tr.candidate = di
                if not small:  # (a small light farther out is the LED, moved and smeared)
                    # the size estimate may only grow boundedly (a first, half-exposed frame
                    # shows a small core; a merged blob is transient)
                    grown = area if tr.area <= 0 or tr.area_n < _AREA_LEARN else min(
                        area, 2.5 * tr.area)
                    tr.area_n += 1
                    tr.area = grown if tr.area <= 0 else 0.7 * tr.area + 0.3 * grown
                    tr.r = math.sqrt(tr.area / math.pi)
                if merged:
                    continue  # neither its centre nor its size is this light's
                lit[ti] = True
                peaks[ti] = float(dets[di, 4])
                tr.seen_area = area
                if tr.area_n >= _AREA_LEARN and area >= _WHOLE_CORE * tr.area:
                    ring = float(dets[di, 5])
                    tr.ring_s = ring if tr.ring_n == 0 else 0.8 * tr.ring_s + 0.2 * ring
                    tr.ring_n += 1
                nx, ny = float(dets[di, 0]), float(dets[di, 1])
                moved = math.hypot(nx - tr.x, ny - tr.y)
                if self._locked is not None or t is not None:
                    # an LED that may ride on a moving arm: the track follows it (halving the
                    # step lagged 45 px behind it at 1 m and lost it), with a constant-velocity
                    # model for where it goes in the dark (a search track too: the moving
                    # LED's TC was lost before the decoder could lock, hybrid at 2 m)
                    tr.step = moved
                    if t is not None:
                        if tr.t_seen is not None and t > tr.t_seen:
                            dt = t - tr.t_seen
                            tr.vx = 0.6 * tr.vx + 0.4 * (nx - tr.x) / dt
                            tr.vy = 0.6 * tr.vy + 0.4 * (ny - tr.y) / dt
                            if self._last_t is not None and tr.t_seen >= self._last_t:
                                # lit in the frame before too: its speed along its path
                                # (less the centroid's jitter: a still LED's is no speed)
                                a = 1.0 - math.exp(-dt / _SPEED_TAU)
                                step = max(0.0, moved - _JITTER_PX)
                                tr.speed += a * (step / dt - tr.speed)
                        tr.t_seen = t
                    tr.x, tr.y = nx, ny
                else:
                    tr.x = 0.5 * (tr.x + float(dets[di, 0]))
                    tr.y = 0.5 * (tr.y + float(dets[di, 1]))
        return lit, claimed, peaks

    def _remember_dark(self, lights: np.ndarray, t: float, tr: _Track) -> None:
        """Add the lights (rows ``x, y, core_px``) of a frame at ``t`` in which the locked
        LED ``tr`` was dark, and forget those older than :data:`_OTHER_MEMORY_S` (at most
        :data:`_OTHER_MEMORY_ROWS` rows are kept).

        Each is marked *sure* if the protocol says the LED was dark then: no later than a
        gap after its last lit frame (no pulse can begin sooner) once the pulse it was lit
        for has surely ended (see :meth:`_pulse_over`), or once the dark has surely
        outlasted the gap threshold and is not yet an IPI long (the dark after a burst).
        Only sure ones are kept beyond the next dark frame: in a frame between those the LED
        may have been lit and missed, and its own light (out of reach after the room's light
        changed, merged with the wall) was remembered as another light and barred the LED
        from its next pulse."""
        p = self.params
        dark = t - tr.last_on
        period = t - self._last_t if self._last_t is not None else 0.0
        sure = ((dark <= p.gap and self._pulse_over(tr, t, period))
                or p.off_threshold + period < dark <= p.ipi)
        rows = np.column_stack((lights, np.full(len(lights), t),
                                np.full(len(lights), float(sure))))
        old = self._dark if self._dark is not None else np.empty((0, 5))
        old = old[old[:, 3] >= t - _OTHER_MEMORY_S]
        self._dark = np.concatenate((old, rows))[-_OTHER_MEMORY_ROWS:]
        self._dark_t = t

    def _pulse_over(self, tr: _Track, t: float, period: float) -> bool:
        """Whether the pulse the locked LED ``tr`` was last lit for has surely ended by the
        frame at ``t`` (``period`` after the last one): ``t`` lies a pulse past its rising
        edge, or, for a run already longer than a pulse and a frame (a TC pulse), a TC pulse
        past it. A frame inside the pulse in which the LED was missed (its light merged
        with the room's, brightened at that moment) is no dark frame: its lights, kept as
        another light's, barred the LED from the rest of that pulse and the next ones, and
        the session was lost (the case: docs/protocol-lbc.md, "a pulse missed is no dark
        frame")."""
        ch = tr.channel
        start = ch.run_start if ch.state else (ch.pulses[-1].start if ch.pulses else None)
        if start is None:
            return True
        p = self.params
        length = p.pulse if tr.last_on - start <= p.pulse + period else p.tc_pulse
        return t >= start + length

    def _was_lit(self, x: float, y: float, area: float) -> bool:
        """Whether a light at ``(x, y)`` of ``area`` core pixels overlaps one of the lights
        of the locked LED's dark frames of the last :data:`_OTHER_MEMORY_S` (their cores'
        radii apart, plus 2 px). Lights, not the core mask: the arm's white parts beside the
        LED stand above its threshold in the dark too (hybrid, 2 m: the mask there blocked the
        LED itself)."""
        if self._dark is None or not len(self._dark):
            return False
        d = self._dark
        if self._prev_t is not None:
            # the last dark frame's lights, and older ones seen when the protocol says the
            # LED was dark (see _remember_dark)
            d = d[(d[:, 3] >= self._dark_t)
                  | ((d[:, 3] >= self._prev_t - _OTHER_MEMORY_S) & (d[:, 4] > 0))]
        gap = np.hypot(d[:, 0] - x, d[:, 1] - y)
        reach = np.sqrt(np.maximum(d[:, 2], 1.0) / math.pi) + math.sqrt(
            max(area, 1.0) / math.pi) + 2.0
        return bool((gap <= reach).any())

    def _calibrate(self, tr: _Track, on: bool, peak: float | None, img: np.ndarray,
                   ox: int, oy: int) -> None:
        """Feed a track's on/off levels: its light's core peak when lit by it, the brightest
        pixel where it sits when dark (what a threshold there must stay above)."""
        if tr.levels is None:
            tr.levels = LedLevels(floor=self._floor, ceiling=float(self.core_v),
                                  min_contrast=2.0 * self.core_margin)
        if on:
            if peak is not None:
                tr.levels.seen(True, peak)
            return
        half = int(tr.r) + 3
        x, y = int(round(tr.x)) - ox, int(round(tr.y)) - oy
        box = img[max(y - half, 0):max(y + half + 1, 0), max(x - half, 0):max(x + half + 1, 0)]
        if box.size:
            tr.levels.seen(False, float(box.max()))

    @property
    def locked(self) -> bool:
        """Whether a session is open (the decoder watches a window around its LED only)."""
        return self._locked is not None

    @property
    def core_level(self) -> float:
        """The core threshold in use: the locked LED's own (its on/off levels, raised above
        its surroundings, in the last frame), else the scene's (see :mod:`vbc_lbc.levels`);
        the hybrid masks follow it."""
        tr = self._locked
        if tr is not None and self._thr_used is not None:
            return self._thr_used
        if tr is not None and tr.levels is not None:
            return tr.levels.threshold(self._scene.threshold)
        return self._scene.threshold

    # -- the Decoder protocol -------------------------------------------------------------

    def process(self, frame: Any, t: float, index: int,
                invalid: Any | None = None) -> list[LVUEvent]:
        """Consume one frame (BGR uint8) taken at ``t`` seconds; return completed events.

        ``invalid`` (pixels a caller painted over) is not used: an LED is found by its
        brightness and colour in this frame, not by comparing frames.
        """
        if not isinstance(frame, np.ndarray) or frame.ndim != 3 or frame.shape[2] != 3:
            raise LbcDecodeError("the LBC decoder needs BGR frames (H x W x 3 arrays)")
        if frame.dtype != np.uint8:
            raise LbcDecodeError(f"the LBC decoder needs uint8 frames, got {frame.dtype}")
        t = float(t)
        if not math.isfinite(t) or (self._prev_t is not None and t <= self._prev_t):
            raise LbcDecodeError(f"frame times must increase: {t} after {self._prev_t}")
        events: list[LVUEvent] = []
        prev_t = self._prev_t
        self._prev_t, self._index = t, index
        self._last_t = prev_t
        if prev_t is not None and t - prev_t > self.lost_after:
            # timing across a hole in the video means nothing: start over
            if self._locked is not None:
                events.append(self._lose(f"no frames for {t - prev_t:.2f} s", t, index))
            self._tracks = []
        if self._locked is not None:
            events.extend(self._process_locked(frame, t, index))
        else:
            events.extend(self._process_search(frame, t, index, prev_t))
        return events

    def finish(self) -> list[LVUEvent]:
        """Flush at the end of the stream (a pending burst; an unterminated session)."""
        events: list[LVUEvent] = []
        if self._locked is not None and self._prev_t is not None:
            burst = self._locked.channel.flush(self._prev_t, self._index)
            if burst is not None:
                events.extend(self._locked_burst(burst))
            if self._locked is not None:
                events.append(
                    self._lose("stream ended inside a session", self._prev_t, self._index)
                )
        self._tracks = []
        return events

    # -- inspection (``vbc decode --plot`` / ``--annotate``) --------------------------------

    def trace(self) -> list[dict[str, Any]]:
        """One row per symbol decoded: ``measured`` (raw LVU), ``lvu``, ``confidence``, ``t``."""
        return [
            {"measured": s.raw, "lvu": s.lvu, "confidence": s.confidence, "t": s.t_start}
            for s in self._symbols
        ]

    def annotate(self, frame: np.ndarray) -> np.ndarray:
        """A copy of ``frame`` showing the tracked lights, or the locked window and LED state."""
        out = frame.copy()
        if self._locked is not None:
            tr = self._locked
            half = int(tr.info.get("window", self.window))
            on = bool(tr.channel.state)
            colour = (0, 255, 0) if on else (0, 160, 255)
            x, y = int(tr.x), int(tr.y)
            cv2.rectangle(out, (x - half, y - half), (x + half, y + half), colour, 1)
            label = f"LBC {'ON' if on else 'off'} {len(tr.channel.pulses)}"
            cv2.putText(out, label, (max(x - half, 0), max(y - half - 4, 10)),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.4, colour, 1, cv2.LINE_AA)
        else:
            for tr in self._tracks:
                cv2.circle(out, (int(tr.x), int(tr.y)), int(tr.r) + 4, (255, 200, 0), 1)
        return out

    # -- search mode: whole frame, every bright coloured blob ------------------------------

    def _hold_lit(self, tracks: list[_Track], lit: list[bool], frame: np.ndarray,
                  thr: float, t: float) -> None:
        """Hysteresis of the search: a track lit in the last frame stays lit if a light lies
        within a short reach of where it was or where its velocity took it, found with the
        threshold ``core_margin`` lower (still above the room's bright level and its noise,
        which the margin is added to) and the locked window's saturation floor
        (``locked_s_min``); the track follows it. Only a light already being followed is
        continued this way: a new light must pass the search's own tests.

        Why: a dim LED at 3 m on the moving arm peaks 0-12 levels over the search's
        threshold (the white arm sets the room's level), and one frame under it cut a TC
        pulse in two; at 1 m the moving LED's bloom over the white arm is pale (S 30-60:
        0-4 pixels of S >= 60 beside its core, 7-31 of S >= 50, none round the white bolt
        heads), and frames without a light cut its TC pulses too. No session opened in
        either (hybrid DEV; docs/hybrid.md, session 32)."""
        hold = thr - self.core_margin
        h, w = frame.shape[:2]
        for ti, tr in enumerate(tracks):
            if lit[ti] or not tr.channel.state:
                continue
            px, py = _predicted(tr, t, self._reach_cap)
            # (a new track has no velocity yet, and the LED at 1 m moves 3 px a frame; the
            # reach _match gives a track on the arm, 48 px, held a blue LED's track lit
            # through its TC's gap on a bluish part of the scene 19 px away, 3 m nominal)
            reach = max(_MIN_REACH_PX, 2.0 * tr.r + 2.0) + _travel(tr, t, False)
            half = int(reach + 0.5 * math.hypot(px - tr.x, py - tr.y) + 2 * tr.r) + 6
            cx, cy = int(round(0.5 * (tr.x + px))), int(round(0.5 * (tr.y + py)))
            x0, y0 = max(cx - half, 0), max(cy - half, 0)
            x1, y1 = min(cx + half + 1, w), min(cy + half + 1, h)
            if x1 - x0 < 3 or y1 - y0 < 3:
                continue
            dets, _ = self._lights_in(frame[y0:y1, x0:x1], x0, y0, hold, True)
            if not len(dets):
                continue
            d = np.minimum(np.hypot(dets[:, 0] - tr.x, dets[:, 1] - tr.y),
                           np.hypot(dets[:, 0] - px, dets[:, 1] - py))
            k = int(np.argmin(d))
            if d[k] <= reach:
                lit[ti] = True
                tr.x, tr.y = float(dets[k, 0]), float(dets[k, 1])
                tr.t_seen = t

    def _process_search(
        self, frame: np.ndarray, t: float, index: int, prev_t: float | None
    ) -> list[LVUEvent]:
        # the scene's bright level: the 99.9th percentile of the brightest channel on a
        # 1-in-16 grid (a 1 m LED's core is ~0.04 % of the frame, so not the LED's own level)
        # (every 4th frame: the room's level changes slowly, and this is most of the cost
        # of a search frame that holds no light)
        thr = (self._scene.update(_bright_level(frame, self._scene.ceiling - self.core_margin))
               if self._scene.level is None or index % 4 == 0 else self._scene.threshold)
        dets, core = self._detect(frame, 0, 0, thr)
        self.lights = dets[:, :3]
        tracks = self._tracks
        lit, claimed, peaks = self._match(tracks, dets, core, 0, 0, t)
        self._hold_lit(tracks, lit, frame, thr, t)
        events: list[LVUEvent] = []
        lock: tuple[_Track, _Burst] | None = None
        for tr, on, peak in zip(tracks, lit, peaks, strict=True):
            self._calibrate(tr, on, peak, frame, 0, 0)
            if on and tr.channel.state:
                # its fully lit frames' energy, learnt from its first long pulses (a TC), so
                # the lit fraction is a measure by the first symbol after the lock
                tr.lit_fraction(lit_energy(frame, tr.x, tr.y, tr.energy_box(),
                                           dets[:, :2] if len(dets) > 1 else None),
                                True, True, index)
            if on:
                tr.last_on = t
                tr.lit_frames += 1
            burst = tr.channel.sample(on, t, index)
            if burst is not None and lock is None:
                kind, *_ = _interpret_burst(burst, self.params)
                if kind == "tc":
                    lock = (tr, burst)
        for di in range(len(dets)):
            if di in claimed:
                continue
            if len(tracks) >= self.max_tracks:
                # full: forget a speck first (lit in fewer frames than a pulse holds), then
                # the light dark the longest. (Dim room, auto-exposure: noise made up to 24
                # new lights a frame, and the LED, dark for two frames in its TC's gap, was
                # the one forgotten: the TC was never seen, widened DEV at 2 m)
                tracks.remove(min(tracks, key=lambda tr: (tr.lit_frames >= _SPECK_FRAMES,
                                                          tr.last_on)))
            ch = _Channel(self.params, self.max_on)
            # the whole frame was searched last time, so a new blob lit up since then; one
            # lit in the very first frame has an unknown start
            ch.begin(True, t, index, None if prev_t is None else 0.5 * (prev_t + t))
            x, y, area = float(dets[di, 0]), float(dets[di, 1]), float(dets[di, 2])
            new = _Track(x, y, math.sqrt(area / math.pi), ch, t, area=area, lit_frames=1)
            self._calibrate(new, True, float(dets[di, 4]), frame, 0, 0)
            tracks.append(new)
        self._tracks = [tr for tr in tracks if t - tr.last_on <= self.lost_after]
        if lock is not None:
            tr, burst = lock
            self._locked = tr
            self._tracks = []
            self._dark, self._dark_t = None, -math.inf
            # the IPI after the TC: no pulse can begin before it has passed (less half a
            # gap: the TC's end is known to half a frame, and a frame's exposure ends at its
            # timestamp)
            self._quiet_until = burst.pulses[-1].end + self.params.ipi - 0.5 * self.params.gap
            self._thr_used = None
            half = int(max(self.window, 4 * tr.r + self.track_radius))
            tr.info = {"center": (round(tr.x, 1), round(tr.y, 1)), "radius": round(tr.r, 2),
                       "window": half}
            if tr.levels is not None and abs(
                    tr.levels.threshold(self._scene.threshold) - thr) > 1.0:
                # its core is measured against its own threshold from now on: its size is
                # learnt again (a higher threshold shrinks the core many times, and every
                # later light would be "much smaller" than the track: a bolt head, not the
                # LED; a lower one grows it, and every later light would be "merged")
                tr.area, tr.area_n = 0.0, 0
                tr.ring_s, tr.ring_n = 0.0, 0
            log.debug("LBC: locked on the LED at (%.1f, %.1f)", tr.x, tr.y)
            events.append(Toggle(t=burst.pulses[-1].end, frame=index, channel=self.channel,
                                 info=dict(tr.info)))
        return events

    # -- locked mode: a window around the LED only -----------------------------------------

    def _process_locked(self, frame: np.ndarray, t: float, index: int) -> list[LVUEvent]:
        tr = self._locked
        assert tr is not None
        h, w = frame.shape[:2]
        # the window is centred where the LED was last seen and holds everywhere its speed
        # can have taken it since (a moving LED in the dark between pulses, or behind the
        # arm for a moment): the reach of _match and the LED's size
        half = max(int(tr.info.get("window", self.window)),
                   int(min(_travel(tr, t), 2.0 * self._reach_cap) + self.track_radius
                       + 3 * tr.r + 4))
        cx, cy = tr.x, tr.y
        x0, y0 = max(int(cx) - half, 0), max(int(cy) - half, 0)
        x1, y1 = min(int(cx) + half + 1, w), min(int(cy) + half + 1, h)
        on = False
        frac: float | None = None
        self.lights = np.empty((0, 3))
        if x1 > x0 and y1 > y0:
            # the LED's own threshold, halfway between its on and off levels (its TC and the
            # IPI after it calibrated them; they follow it over the session)
            thr = (tr.levels.threshold(self._scene.threshold) if tr.levels is not None
                   else self._scene.threshold)
            # ...and above what lies around it now: the median of the brightest channel on
            # the border of a box beyond its core, plus twice core_margin (a screen or a
            # window behind it, the room's light switched on: its off level, learnt where it
            # sat in the dark, lags, and the LED would read lit steadily)
            thr = max(thr, min(_LOCAL_CAP, _ring_median(frame, tr.x, tr.y, tr.r)
                               + 2.0 * self.core_margin))
            self._thr_used = thr
            img = frame[y0:y1, x0:x1]
            dets, core = self._detect(img, x0, y0, thr)
            self.lights = dets[:, :3]
            if t <= self._quiet_until:
                # the LED is surely dark (the IPI after its opening TC): every light in the
                # window is another one, remembered as such. The window's own rules (the
                # added colour, the lower saturation floor) show lights the search did not,
                # and the track, whose size is learnt again at the lock, took one 37 px off
                # for the LED in its first dark frame and followed it (a yellow LED at 1 m
                # on the arm: the session read 9 and was lost)
                lit, peaks = [False], [None]
                tr.seen_area, tr.candidate = None, None
            else:
                lit, _, peaks = self._match([tr], dets, core, x0, y0, t)
            on = lit[0]
            if not on:
                # what is lit while the LED is dark is another light (see _match), except
                # the LED's own light refused in this frame (merged, partly exposed): kept,
                # it barred the LED from the rest of its pulse
                keep = np.ones(len(dets), bool)
                if tr.candidate is not None:
                    keep[tr.candidate] = False
                self._remember_dark(dets[keep, :3], t, tr)
            # the lit fraction: where the LED is (or has gone, in the dark), how bright over
            # its fully lit frames; a dim frame is dark (a short gap at distance) and the
            # frames straddling an edge place it within the frame period
            px, py = (tr.x, tr.y) if on else _predicted(tr, t, self._reach_cap)
            others = dets[:, :2] - (x0, y0) if len(dets) else None
            frac = tr.lit_fraction(lit_energy(img, px - x0, py - y0,
                                              tr.energy_box(), others),
                                   on, bool(tr.channel.state), index)
            # (a frame whose light has its full core size is lit whatever its energy says:
            # beside a lamp whose bloom joins the LED's, the energy of the LED's box is
            # shared with the lamp's clipped blob in the window, and a fully lit LED can
            # measure under half its TC's energy)
            whole = tr.seen_area is not None and tr.seen_area >= _WHOLE_CORE * tr.area
            partial = on and frac is not None and frac < _LIT_HALF and not whole
            if partial:
                on = False
            else:
                self._calibrate(tr, on, peaks[0], img, x0, y0)
        if on:
            tr.last_on = t
        events: list[LVUEvent] = []
        burst = tr.channel.sample(on, t, index, frac)
        if burst is not None:
            events.extend(self._locked_burst(burst))
        if self._locked is not None:
            if tr.channel.steady:
                events.append(self._lose("LED lit steadily (not the LBC rhythm)", t, index))
            elif t - tr.last_on > self.lost_after:
                events.append(self._lose(f"LED dark for {t - tr.last_on:.2f} s", t, index))
        return events

    def _locked_burst(self, burst: _Burst) -> list[LVUEvent]:
        kind, lvu, raw, conf = _interpret_burst(burst, self.params)
        first, last = burst.pulses[0], burst.pulses[-1]
        if kind == "tc":
            info: dict = {}
            if self._locked is not None:  # where the LED is now (it may have moved)
                info = {**self._locked.info,
                        "center": (round(self._locked.x, 1), round(self._locked.y, 1))}
            self._locked = None
            log.debug("LBC: session closed at %.3f s", last.end)
            return [Toggle(t=last.end, frame=burst.frame, channel=self.channel, info=info)]
        split = burst.split or burst.split_before
        symbol = Symbol(
            lvu=lvu,
            raw=round(raw, 4),
            confidence=round(min(conf, 0.2) if split else conf, 4),
            t_start=first.start,
            t_end=last.end,
            frame_start=first.frame_start,
            frame_end=last.frame_end,
            channel=self.channel,
        )
        self._symbols.append(symbol)
        # one symbol or two? Not to be guessed: the parser refuses the message here rather
        # than read another one from the pieces
        events: list[LVUEvent] = [symbol]
        if burst.lost_before and not burst.split_before and burst.head is not None:
            events.insert(0, Gap(reason=f"LBC: a dark of {burst.head[0]:.3f} s before a "
                                 "burst, longer than an IPI, a pulse and an IPI: a symbol "
                                 "may be lost",
                                 t_start=first.start - burst.head[0], t_end=first.start,
                                 frame_start=first.frame_start, frame_end=first.frame_start,
                                 channel=self.channel))
        if burst.split_before and burst.head is not None:
            events.insert(0, Gap(reason=f"LBC: a dark of {burst.head[0]:.3f} s before a "
                                 "burst, its pulses either side short: a symbol may be split",
                                 t_start=first.start - burst.head[0], t_end=first.start,
                                 frame_start=first.frame_start, frame_end=first.frame_start,
                                 channel=self.channel))
        if burst.split:
            events.append(Gap(reason=f"LBC: a dark of {burst.tail:.3f} s after a burst, "
                              "between a lost pulse and an IPI: a symbol may be split",
                              t_start=last.end, t_end=last.end + burst.tail,
                              frame_start=last.frame_end, frame_end=burst.frame,
                              channel=self.channel))
        return events

    def _lose(self, reason: str, t: float, index: int) -> SignalLost:
        log.info("LBC: signal lost: %s", reason)
        self._locked = None
        self._tracks = []
        return SignalLost(reason=reason, t=t, frame=index, channel=self.channel)


def make_decoder(
    fps: float | None = None,
    width: int | None = None,
    height: int | None = None,
    **options: Any,
) -> LbcDecoder:
    """Factory for ``ModalitySpec.decoder``: LedParams fields and DECODER_DEFAULTS keys.

    ``fps``, ``width`` and ``height`` (what the CLI knows of the source) are accepted and not
    needed: timing comes from each frame's timestamp and the search covers any frame size.
    """
    del fps, width, height
    return LbcDecoder(**options)
