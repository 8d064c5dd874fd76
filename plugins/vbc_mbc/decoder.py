"""The MBC decoder: video frames -> ToggleCommunications / Symbol / SignalLost events.

Two modes. *Search*: DIS flow on a downscaled full frame, blobs tracked as OFCs, each
track's motion cut into strokes; a track whose last seven strokes form a geometrically valid
cross becomes the sender. *Locked*: only a window around the communication circle is
processed, at full resolution; the cross is first re-measured from buffered frames with the
very same window and measure as the arcs (so one LVU and the arcs agree), then each stroke is
classified by where it runs relative to the circle: the lead-in (centre -> circle), arcs
(symbols: the angle swept about the centre, in LVU, rounded), the lead-out (circle -> cross
top) and the closing cross, which ends the session. A sender that stops moving or makes
strokes that fit nothing releases the lock with a :class:`~vbc_core.lvu.SignalLost` instead
of garbage.
"""

from __future__ import annotations

import logging
import math
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import cv2
import numpy as np

from vbc_core.lvu import Gap, LVUEvent, SignalLost, Symbol, Toggle

from .config import MBCDecoderConfig
from .flow import FlowEngine
from .gate import ChangeGate, estimate_noise
from .inplace import InPlace, InPlaceParams, blob_radius, in_place
from .leader import leader_of, stroke_numbers
from .ofc import Blob, BlobExtractor, BlobParams, OFCTracker, Track, flow_planes
from .shifts import (
    ShiftDetector,
    ShiftParams,
    Stroke,
    concat_strokes,
    join_collinear,
    path_length,
    split_corner,
    split_stroke,
)
from .toggle import (
    CROSS_DIRECTIONS,
    CROSS_POINTS,
    CrossFit,
    CrossParams,
    cross_plane,
    cross_under_way,
    lvu_magnitude,
    match_cross,
    match_partial_cross,
    roi_radius,
)
from .tooltrack import ToolTracker

log = logging.getLogger(__name__)

CHANNEL = "mbc"


class DecoderInputError(ValueError):
    """A frame the decoder cannot use (not an image, wrong size, time going backwards)."""


def check_frame(frame: Any, t: float, last_t: float,
                shape: tuple[int, ...] | None) -> tuple[int, ...]:
    """Refuse a frame an MBC decoder cannot use (one :class:`DecoderInputError` line): not an
    8-bit image of 1, 3 or 4 channels, a time before ``last_t``, or a size other than the
    stream's ``shape`` (None before the first frame). Returns the stream's frame size."""
    if not isinstance(frame, np.ndarray) or frame.ndim not in (2, 3) or frame.size == 0:
        raise DecoderInputError("mbc decoder: frame is not an image array")
    if frame.dtype != np.uint8:
        raise DecoderInputError(f"mbc decoder: expected 8-bit frames, got {frame.dtype}")
    if frame.ndim == 3 and frame.shape[2] not in (1, 3, 4):
        raise DecoderInputError(f"mbc decoder: {frame.shape[2]} channels unsupported")
    if not math.isfinite(t) or t < last_t:
        raise DecoderInputError(f"mbc decoder: timestamp {t!r} goes backwards")
    if shape is not None and frame.shape[:2] != shape:
        raise DecoderInputError(f"mbc decoder: frame size {frame.shape[:2]} changed "
                                f"from {shape}")
    return frame.shape[:2]


def lead_in_corner(points: np.ndarray, min_arc: float, step: int) -> int | None:
    """Index of ``points`` where a lead-in reaches the circle, if an arc follows it.

    The protocol fixes the lead-in's geometry: straight and radial from the circle centre
    (the origin of ``points``) out to the circle. When the arm's stop at the circle is
    too short to show, the detector hands over the lead-in and the first arc as one
    stroke. The corner is where the lead-in's ray meets the circle the stroke ends on
    (the arc keeps that radius); the stroke is split there if more than ``min_arc`` px of
    path (measured like rho, every ``step`` points) follows it. None: a lead-in alone.
    """
    n = len(points)
    if n < 4:
        return None
    r = np.hypot(points[:, 0], points[:, 1])
    r_end = float(r[-1])
    if r_end <= 0:
        return None
    near = np.flatnonzero(r >= 0.8 * r_end)
    first = int(near[0])
    radial = points[:first + 1][r[:first + 1] >= 0.3 * r_end]
    if len(radial) == 0:
        return None
    u = np.sum(radial / np.hypot(radial[:, 0], radial[:, 1])[:, None], axis=0)
    norm = float(np.hypot(*u))
    if norm == 0:
        return None
    corner = u * (r_end / norm)
    k = first + int(np.argmin(np.hypot(*(points[first:] - corner).T)))
    if not 1 <= k <= n - 2 or path_length(points[k:], step) < min_arc:
        return None
    return k


def ray_corner(points: np.ndarray, ray_end: int, tol: float, min_arc: float, step: int
               ) -> int | None:
    """Index of ``points`` where a lead-in leaves its ray, if an arc follows it.

    For a lead-in pieced together (``points[:ray_end + 1]``, its first piece, stopped
    short of the circle): the reason it stopped may be a passer-by's flow that under-read
    it, and then the positions after it are short of the circle too, so the circle's
    radius (``lead_in_corner``) says nothing about where the lead-in ended. Its geometry
    still does: it is straight, so the corner is the last point before the path leaves
    the first piece's ray by more than ``tol`` px, farthest along the ray (the arm
    dwells there). None: the path never leaves the ray, or less than ``min_arc`` px of
    path (measured like rho) follows the corner.
    """
    n = len(points)
    if not 1 <= ray_end < n - 2:
        return None
    u = points[ray_end] - points[0]
    norm = float(np.hypot(*u))
    if norm <= 0:
        return None
    u = u / norm
    rel = points - points[0]
    off = np.abs(rel[:, 0] * u[1] - rel[:, 1] * u[0])
    left = np.flatnonzero(off[ray_end:] > tol)
    if len(left) == 0:
        return None
    leave = ray_end + int(left[0])
    along = rel[:leave] @ u
    k = int(np.argmax(along))
    if not 1 <= k <= n - 2 or path_length(points[k:], step) < min_arc:
        return None
    return k


def lead_out_corner(points: np.ndarray, min_arc: float, step: int) -> int | None:
    """Index of ``points`` where a lead-out leaves the circle, if an arc precedes it.

    The lead-in's mirror image: the lead-out runs straight from the circle to the cross's
    top tip, and when the arm's stop at the end of the last arc is too short to
    show, the detector hands over that arc and the lead-out as one stroke. The corner is
    where the ray from the stroke's end back along its straight part meets the circle the
    stroke started on; the stroke is split there if more than ``min_arc`` px of path
    (measured like rho) precede it. None: a lead-out alone.
    """
    n = len(points)
    if n < 4:
        return None
    r = np.hypot(points[:, 0], points[:, 1])
    r0 = float(r[0])
    if r0 <= 0:
        return None
    near = np.flatnonzero(r >= 0.8 * r0)
    last = int(near[-1])
    end = points[-1]
    straight = points[last:] - end
    dist = np.hypot(straight[:, 0], straight[:, 1])
    keep = dist > 0.1 * r0
    if not np.any(keep):
        return None
    u = np.sum(straight[keep] / dist[keep, None], axis=0)
    norm = float(np.hypot(*u))
    if norm == 0:
        return None
    u /= norm
    # end + t u on the circle |p| = r0, the root beyond the end (t > 0)
    b = float(end @ u)
    disc = b * b - (float(end @ end) - r0 * r0)
    if disc < 0:
        return None
    corner = end + (-b + math.sqrt(disc)) * u
    k = int(np.argmin(np.hypot(*(points[:last + 1] - corner).T)))
    if not 1 <= k <= n - 2 or path_length(points[:k + 1], step) < min_arc:
        return None
    return k


#: A window is not resampled by less than this: a 0.92 downscale saves nothing, and its
#: interpolation blurs the sub-pixel motion of a sender at 5 m (measured: the cross's down
#: and up strokes vanished in dim light).
_MIN_RESAMPLE = 0.8

#: OpenCV's DIS refuses an image under 12 px both ways (``dis_flow.cpp``: "either width or
#: height >= 12"): a working window is never smaller.
_DIS_MIN_SIDE = 12


def _ridge_line(x: np.ndarray, y: np.ndarray, w: np.ndarray, prior: tuple[float, float],
                strength: tuple[float, float]) -> tuple[float, float]:
    """Slope and intercept of y = slope * x + intercept by least squares weighted by
    ``w``, pulled toward ``prior`` (slope, intercept) as if each were observed with weight
    ``strength``: a session's few arcs must not extrapolate their noise."""
    wx = w * x
    lhs = np.array([[float(wx @ x) + strength[0], float(wx.sum())],
                    [float(wx.sum()), float(w.sum()) + strength[1]]])
    rhs = np.array([float(wx @ y) + strength[0] * prior[0],
                    float(w @ y) + strength[1] * prior[1]])
    slope, intercept = np.linalg.solve(lhs, rhs)
    return float(slope), float(intercept)


def _sense(s: Stroke) -> int:
    """Which way ``s`` runs round the window's centre: +1, -1 (image axes), 0 radially.

    The sign of the area its path sweeps about the centre, not of its end points' cross
    product: an arc of more than half the circle (an 8 LVU symbol) ends on the far side
    of where it began, and the end points alone read it backwards.
    """
    p = s.points
    z = float(np.sum(p[:-1, 0] * p[1:, 1] - p[:-1, 1] * p[1:, 0]))
    return (z > 0) - (z < 0)


def _outward(s: Stroke) -> bool:
    """Whether ``s`` runs right, the lead-in's way from the cross's centre to (R, 0)
    (docs/protocol-mbc-encoder.md): most of its chord along +x."""
    return s.chord > 0 and s.dx >= 0.5 * s.chord


#: An inward stroke that is not the lead-out may still be an arc whose position drifted, up
#: to this straightness (the lead-out, straight, is about 1; a 3-LVU arc about 0.92).
_INWARD_ARC_STRAIGHTNESS = 0.97


def fit_circle(points: np.ndarray, radius: float, max_rms: float = 0.1) -> np.ndarray | None:
    """Centre of the circle of ``radius`` that ``points`` lie on, near the origin.

    Gauss-Newton on the centre alone (the radius is the protocol's), from the origin.
    None if it does not converge or the points' RMS distance from that circle exceeds
    ``max_rms`` x radius (they are not on such a circle).
    """
    c = np.zeros(2)
    for _ in range(12):
        d = points - c
        dist = np.hypot(d[:, 0], d[:, 1])
        if np.any(dist < 1e-9):
            return None
        res = dist - radius
        jac = -d / dist[:, None]
        jtj = jac.T @ jac
        if abs(float(np.linalg.det(jtj))) < 1e-12:
            return None
        step = np.linalg.solve(jtj, -jac.T @ res)
        c = c + step
        if float(np.hypot(*step)) < 1e-3 * radius:
            break
    dist = np.hypot(*(points - c).T)
    if float(np.sqrt(np.mean((dist - radius) ** 2))) > max_rms * radius:
        return None
    return c


def swept_angle(points: np.ndarray, plane: np.ndarray, min_radius: float) -> float | None:
    """The angle (rad, >= 0) that ``points`` (relative to the circle's centre) sweep about
    the centre in the sender's drawing plane (``plane``: image to plane, see
    ``toggle.cross_plane``); None if a point comes within ``min_radius`` (a fraction of
    the points' median distance from the centre) of it, where the angle says nothing.

    The angle a sender sweeps is what a symbol is, whatever its speed and wherever the
    flow's noise adds path length: jitter across the arc lengthens the path but turns no
    angle, and the angle needs no unit from the cross, whose seven short strokes a few
    pixels long are the session's noisiest measure of length.
    """
    q = np.asarray(points, float) @ np.asarray(plane, float).T
    r = np.hypot(q[:, 0], q[:, 1])
    if len(q) < 2 or not np.all(r > min_radius * float(np.median(r))):
        return None
    a = np.unwrap(np.arctan2(q[:, 1], q[:, 0]))
    return abs(float(a[-1] - a[0]))


@dataclass
class _Probe:
    """A tentative window where part of a cross was seen (see ``MBCDecoder._maybe_probe``)."""

    lock: _Lock
    track_id: int
    size: float
    min_n_full: float
    t_expire: float
    strokes: list[Stroke] = field(default_factory=list)
    #: The cross it saw, waiting for a larger one, and the frame it was seen.
    ready: CrossFit | None = None
    ready_index: int = 0
    #: Whether it saw the cross in the buffered frames (opened after the cross ended): the
    #: session then catches up on the frames after ``ready_index``.
    in_buffer: bool = False
    #: The Toggle's ``d_source``: "probe", "leader" for a cross read off the leader map,
    #: "in_place" for one found where a track moved in place.
    source: str = "probe"
    #: Opened where a track moved in place (``MBCDecoder._in_place_probe``): its centre
    #: and d a guess, its cross placed by where the tool was seen.
    in_place: bool = False


@dataclass(frozen=True)
class _Released:
    """A session released before its lead-out: where its sender draws (window centre and
    circle radius, full-resolution px), its cross's size, and until when (s) a cross there
    is taken as its closing one (``MBCDecoder._closes_released``)."""

    centre: np.ndarray
    radius: float
    d: float
    until: float
    frame: int | None


@dataclass
class _Lock:
    """The state of an open session with one sender."""

    track_id: int
    #: Window in full-resolution pixels: x0, y0, x1, y1, and the circle centre in it.
    box: tuple[int, int, int, int]
    #: The window is measured at a working resolution: (width, height) and the scale from
    #: full-resolution pixels to working pixels along x and y (1.0: full resolution).
    work_size: tuple[int, int]
    sx: float
    sy: float
    blobs: BlobExtractor
    centre: np.ndarray
    d: float
    radius: float
    unit: float
    detector: ShiftDetector
    #: Integrated sender position relative to the circle centre (px, image axes).
    pos: np.ndarray
    gate: ChangeGate
    #: Smallest blob (measured pixels) that can be the sender: smaller ones are noise.
    min_n: int = 0
    #: Fastest plausible sender flow (px/frame), from the protocol's speed cap and the cross.
    max_v: float | None = None
    prev: np.ndarray | None = None
    #: The frame ``prev`` came from (its invalid pixels spoil the flow from it as well).
    prev_index: int | None = None
    phase: str = "lead_in"
    last_motion_t: float = 0.0
    junk: int = 0
    #: Arcs read from their duration alone (see ``MBCDecoder._rescue``).
    rescued: int = 0
    closing: list[Stroke] = field(default_factory=list)
    #: After a junk stroke among the symbols, the strokes since, in case the junk was a
    #: misread lead-out and they are the closing cross; their events held meanwhile (see
    #: ``MBCDecoder._on_stroke``).
    watch: list[Stroke] | None = None
    watch_events: list[LVUEvent] = field(default_factory=list)
    watch_mark: int = 0
    #: The stroke read as an arc that started the watch, when it ran inwards like the
    #: lead-out: if the closing cross follows, it was the lead-out and its symbol goes too.
    watch_lead_out: Stroke | None = None
    #: The lead-in's pieces so far, when a false stop cut it short of the circle.
    lead_in_part: Stroke | None = None
    #: A short arc held back: a false stop may have cut a symbol (see ``_on_arc``); a
    #: rescued one's reading (``_rescue``) and its largest confidence, None: read it.
    piece: Stroke | None = None
    piece_raw: float | None = None
    piece_confidence: float = 1.0
    #: (decoded LVU, measured LVU) of recent confidently read arcs, and the line
    #: measured = gain * decoded + offset fitted to them (see ``_emit_arc``).
    readings: deque = field(default_factory=lambda: deque(maxlen=12))
    #: (LVU, seconds) of the session's strokes of known length (the cross's, the
    #: lead-in, then the confidently read arcs), and the line seconds = rate * LVU +
    #: slow_ends fitted to them (see ``_emit_arc``) toward ``clock_prior``: the protocol's
    #: line scaled by the session's time scale (``_calibrate_clock``).
    timings: deque = field(default_factory=lambda: deque(maxlen=12))
    rate: float = 0.0
    slow_ends: float = 0.0
    clock_prior: tuple[float, float] = (0.0, 0.0)
    #: (LVU, seconds) of the calibration strokes so far (the cross's and the lead-in).
    calibration: list = field(default_factory=list)
    #: Relative uncertainty of the calibrated rate (from how well the calibration strokes
    #: agree on one time scale; the default until they are measured).
    clock_sigma: float = 0.1
    #: Time between frames (s), from the buffered frames at the lock.
    frame_dt: float = 1.0 / 30.0
    #: The last frame on which a passer-by's flow was left out of the window.
    intruded_index: int = -1
    gain: float = 1.0
    offset: float = 0.0
    lead_in_pieces: int = 0
    #: Strokes before the lead-in that stayed at the centre (ignored, at most two).
    lead_in_jitter: int = 0
    #: Which way round the last arc read ran (``_sense``; 0: none yet, or junk since).
    sense: int = 0
    marks: deque = field(default_factory=lambda: deque(maxlen=8))
    #: A session opened on a partial cross: its events are held (``held``) until the
    #: symbols after it confirm it (see ``MBCDecoder._settle``); ``trace_mark`` is where
    #: its trace records begin, dropped with it.
    tentative: bool = False
    held: list = field(default_factory=list)
    trace_mark: int = 0
    #: Corners on the sender's tool (``tool_track``), or None.
    tool: ToolTracker | None = None
    #: The window's last two frames at full resolution (the tool's corners' images).
    full_prev: np.ndarray | None = None
    full_cur: np.ndarray | None = None
    #: Where the sender was seen in the frame, less where its integrated position puts it:
    #: (frame, dx, dy, from the tool's corners) per measured frame, kept only by windows
    #: whose centre is a guess (``MBCDecoder._anchor``); None: not kept.
    anchors: deque | None = None
    #: The sender's blob's centre (full-resolution frame px) on the last measured frame.
    blob_xy: tuple[float, float] | None = None
    #: The first frame of the run of frames identical to the one before (the stream froze,
    #: see ``MBCDecoder._roi_motion``); None: the last frame was not.
    frozen_from: int | None = None
    #: Image to the sender's drawing plane (``toggle.cross_plane``), measured on the
    #: session's cross: arcs are read by the angle they sweep in it.
    plane: np.ndarray = field(default_factory=lambda: np.eye(2))


class MBCDecoder:
    """Implements :class:`vbc_core.interfaces.Decoder` for the motion modality."""

    channel = CHANNEL

    def __init__(self, config: MBCDecoderConfig | None = None, **options: Any) -> None:
        if config is not None and options:
            raise TypeError("pass either a config object or keyword options, not both")
        self.cfg = config or MBCDecoderConfig.from_mapping(options)
        c = self.cfg
        s = c.search_scale
        self._search_flow = FlowEngine(c.flow, c.search_preset, c.search_finest_scale,
                                       c.search_patch_stride)
        self._roi_flow = FlowEngine(c.flow, c.roi_preset, c.roi_finest_scale,
                                    c.roi_patch_stride)
        # The same search flow for crops of changing size (its buffers follow the crop).
        self._search_crop_flow = FlowEngine(c.flow, c.search_preset, c.search_finest_scale,
                                            c.search_patch_stride)
        # Stroke-long flows over whole frames, to find a found cross's leader.
        self._leader_flow = FlowEngine(c.flow, c.search_preset, c.search_finest_scale,
                                       c.search_patch_stride)
        self._search_out = np.zeros((1, 1, 2), np.float32)
        self._no_flow = np.zeros((0, 0, 2), np.float32)
        self._search_even = np.zeros((0, 0, 2), np.float32)
        # How far outside the changed pixels' box the blob extraction can reach (the
        # magnitude blur's kernel, the opening's and closing's): a search crop padded by
        # at least this much yields the same blobs as the whole frame.
        self._blob_reach = (int(math.ceil(4 * c.blur_sigma)) + c.open_size // 2
                            + c.close_size // 2 + 1)
        blob = dict(blur_sigma=c.blur_sigma, open_size=c.open_size, close_size=c.close_size)
        self._search_blobs = BlobExtractor(BlobParams(
            threshold=c.threshold * s, min_area=max(2, int(round(c.min_area * s * s))),
            floor=0.25 * c.threshold * s, measure=c.measure, peak_fraction=c.peak_fraction,
            **blob))
        self._blob_opts = blob
        self._shift_params = ShiftParams(v_stop=c.v_stop, stop_frames=c.stop_frames,
                                         t_theta=c.t_theta, angle_window=c.angle_window)
        self._cross_params = CrossParams(
            angle_tolerance_deg=c.cross_angle_tolerance_deg,
            length_tolerance=c.cross_length_tolerance,
            min_straightness=c.cross_min_straightness, max_residual=c.cross_max_residual,
            min_d=c.cross_min_d, max_d=c.cross_max_d,
            allow_missing_first=c.cross_max_missing_first > 0,
            max_missing_first=max(1, c.cross_max_missing_first),
            max_gap=c.cross_max_pause, max_duration=c.cross_max_seconds)
        # The search already validated a cross it locks on: the replay in the window only
        # wants its full-resolution lengths, so the shape tolerances are relaxed (not the
        # directions).
        self._replay_params = replace(self._cross_params, length_tolerance=0.7,
                                      max_residual=0.5, min_straightness=0.6)
        # After the lead-out nothing but the closing cross may come, so its last three
        # strokes (up, right, left: they end it, and occur nowhere else in it) are enough:
        # a passer-by often spoils the first ones, and at 5 m a short stroke may not show
        # (the stroke length must still agree with the opening cross).
        # An arc's duration at the protocol's speed: seconds per LVU, and what its slow
        # ends add as the detector sees them (half of speed / accel: it loses the
        # slowest frames at both ends). The prior of every session's fit (``_emit_arc``).
        lvu_length = c.lvu_per_d * c.alpha * c.r_c  # one LVU is lvu_per_d strokes d
        self._duration_prior = (lvu_length / c.speed, 0.5 * c.speed / c.accel)
        self._closing_params = replace(self._cross_params, length_tolerance=0.6,
                                       max_residual=0.5, min_straightness=0.6,
                                       max_missing_first=4)
        m = c.intruder_margin
        self._intruder_kernel = (cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * m + 1,) * 2)
                                 if m > 0 else None)
        self._speck_kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (3, 3))
        self._search_tick = 0
        self._probes: list[_Probe] = []
        self._in_place_params = InPlaceParams(
            seconds=c.in_place_seconds, max_extent=c.in_place_max_extent,
            max_travel=c.in_place_max_travel,
            min_path=c.in_place_min_path, max_path=c.in_place_max_path)
        #: Places probed for a track moving in place: (centre, radius, until when).
        self._in_place_tried: list[tuple[np.ndarray, float, float]] = []
        #: In-place probes opened so far (a diagnostic, like ``probes_opened``).
        self.in_place_probes = 0
        #: Probes opened so far (a diagnostic: each costs one replay of the buffer).
        self.probes_opened = 0
        #: Tentative sessions (partial crosses) confirmed and dropped so far.
        self.tentative_confirmed = 0
        self.tentative_dropped = 0
        self._tracker = OFCTracker(t_t=c.t_t * s, max_gap=c.track_gap)
        # Blobs kept per search track for the in-place test (at up to 60 search frames/s).
        self._in_place_len = int(math.ceil(60 * c.in_place_seconds))
        self._search_gate = ChangeGate(lag=c.gate_lag, k=c.gate_k)
        self._shape: tuple[int, int] | None = None
        self._prev_small: np.ndarray | None = None
        self._prev_search_index: int | None = None
        self._last_t = -math.inf
        self._buffer: deque[tuple[int, float, np.ndarray]] = deque()
        #: Frame index -> (x0, y0, mask patch): pixels the caller painted over (a masked
        #: LED), kept while the frame may still be measured (buffered or the last one).
        self._invalid: dict[int, tuple[int, int, np.ndarray]] = {}
        self._invalid_kernel = (cv2.getStructuringElement(
            cv2.MORPH_ELLIPSE, (2 * c.invalid_margin + 1,) * 2) if c.invalid_margin > 0 else None)
        self._lock: _Lock | None = None
        self._released: _Released | None = None
        self._exclude: tuple[tuple[int, int, int, int], ...] = ()
        self._trace: list[dict] = []
        self._flow_vis: np.ndarray | None = None
        self._flow_vis_origin = (0, 0)
        #: Set by the first ``annotate`` call: the window's flow is then computed for the
        #: overlay on frames the tool's corners read alone, by an engine of its own (DIS
        #: starts from its last flow, so sharing one would change what is decoded).
        self._annotating = False
        self._vis_flow = FlowEngine(c.flow, c.roi_preset, c.roi_finest_scale,
                                    c.roi_patch_stride)
        self.frames_search = 0
        self.frames_roi = 0
        #: Session frames measured from the buffer inside one call of ``process`` (a
        #: session opened on a cross in the buffer, or read back), and the wall and CPU
        #: seconds they took: window work, though the call began in the search.
        self.catch_up_frames = 0
        self.catch_up_seconds = 0.0
        self.catch_up_cpu = 0.0

    # -- public API ---------------------------------------------------------------------

    @property
    def locked(self) -> bool:
        """Whether a session with a sender is open."""
        return self._lock is not None

    def process(self, frame: Any, t: float, index: int,
                invalid: np.ndarray | None = None,
                exclude: Sequence[tuple[int, int, int, int]] = ()) -> list[LVUEvent]:
        """Consume one frame; returns the events it completed.

        In a session only the window is converted to grey and measured: the rest of the
        frame is never touched. ``invalid`` (optional, 8-bit, the frame's size, non-zero
        where the caller painted the frame over, as the hybrid decoder does a blinking
        LED) marks pixels whose content is not the scene's: where the painting begins or
        ends, the flow there and ``invalid_margin`` px around is no sender's motion.

        ``exclude`` (optional): boxes ``(x0, y0, x1, y1)`` in frame pixels where the search
        must not look on this frame -- other senders' windows, read by other decoders
        (``vbc_mbc.senders``). Their pixels count as unchanged in the search's change gate,
        so no track starts from motion inside them, and no probe is stepped and no session
        opened whose window is centred in one (a track from outside, e.g. on the arm of a
        sender whose window it is, may point there). A session's window ignores them.
        """
        self._check(frame, t)
        self._note_invalid(invalid, index)
        self._exclude = tuple(exclude)
        events: list[LVUEvent] = []
        if self._lock is None:
            self._search(self._to_grey(frame, copy=True), t, index, events)
        else:
            x0, y0, x1, y1 = self._lock.box
            self._session_step(self._to_grey(frame[y0:y1, x0:x1], copy=False), t, index,
                               events)
        return events

    def finish(self) -> list[LVUEvent]:
        """End of stream: an open session is reported lost (it never closed)."""
        events: list[LVUEvent] = []
        lock = self._lock
        if lock is not None:
            out: list[LVUEvent] = [] if lock.tentative else events
            stroke = lock.detector.flush()
            if stroke is not None:
                self._on_stroke(stroke, out)
            if lock.tentative:
                self._flush_watch(out)
                self._flush_piece(out)
                self._settle(lock, out, events, final=True)
        if self._lock is not None:
            self._flush_watch(events)
            self._flush_piece(events)
            events.append(SignalLost("stream ended during a session", t=self._last_t,
                                     channel=CHANNEL))
            self._release()
        return events

    def trace(self) -> list[dict]:
        """One record per stroke seen in a session (for plots like the paper's figure 3).

        kind (cross / lead_in / arc / rescued: an arc read from its duration alone, see
        ``_rescue`` / lead_out / junk), frames, times, measured rho (px),
        raw LVU, the LVU it was rounded to, the unit and the rho that LVU stands for, and
        ``measured_lvu``: rho in the cross's unit before the arc calibration (to replay
        calibration rules offline).
        """
        return list(self._trace)

    # -- input --------------------------------------------------------------------------

    def _excluded(self, centre: np.ndarray) -> bool:
        """Whether a window centred on ``centre`` (frame px) lies in an ``exclude`` box."""
        x, y = float(centre[0]), float(centre[1])
        return any(x0 <= x < x1 and y0 <= y < y1 for x0, y0, x1, y1 in self._exclude)

    def _check(self, frame: Any, t: float) -> None:
        self._shape = check_frame(frame, t, self._last_t, self._shape)
        self._last_t = t

    @staticmethod
    def _to_grey(frame: np.ndarray, copy: bool) -> np.ndarray:
        """Grey version of a (checked) frame or window; a copy if ``copy`` (kept frames)."""
        if frame.ndim == 3:
            if frame.shape[2] == 1:
                frame = frame[..., 0]
            else:
                code = cv2.COLOR_BGR2GRAY if frame.shape[2] == 3 else cv2.COLOR_BGRA2GRAY
                return cv2.cvtColor(frame, code)
        return frame.copy() if copy else frame

    def _note_invalid(self, invalid: np.ndarray | None, index: int) -> None:
        """Keep this frame's invalid pixels (their bounding box) while it may be measured."""
        if self._invalid:
            oldest = self._buffer[0][0] if self._buffer else index
            for k in [k for k in self._invalid if k < oldest - 1]:
                del self._invalid[k]
        if invalid is None:
            return
        if (not isinstance(invalid, np.ndarray) or invalid.shape[:2] != self._shape
                or invalid.ndim != 2):
            raise DecoderInputError("mbc decoder: the invalid mask must be a 2-D array of "
                                    "the frame's size")
        inv = invalid if invalid.dtype == np.uint8 else (invalid != 0).astype(np.uint8)
        x, y, w, h = cv2.boundingRect(inv)
        if w and h:
            self._invalid[index] = (x, y, cv2.compare(inv[y:y + h, x:x + w], 0, cv2.CMP_GT))

    def _invalid_between(self, box: tuple[int, int, int, int], size: tuple[int, int],
                         index: int, prev: int | None) -> np.ndarray | None:
        """Where the flow from frame ``prev`` to ``index`` is no one's motion (see
        :meth:`_invalid_in`), or None.

        Only where the painting began or ended between the two: the hybrid decoder holds
        a masked LED's pixels at what they showed before, so a patch held in both frames
        does not move, while the step when it appears or is let go (the held view catching
        up with the arm) reads as a jump. Measured on 65 hybrid scenes (motion channel):
        every painted frame left out 56, only these 58, nothing 55; the search's blob at
        half resolution lost most of a 3 m tool to the mask when it was always left out.
        """
        if (index in self._invalid) == (prev in self._invalid):
            return None
        return self._invalid_in(box, size, (index, prev))

    def _invalid_in(self, box: tuple[int, int, int, int], size: tuple[int, int],
                    indices: tuple[int | None, ...]) -> np.ndarray | None:
        """The invalid pixels of frames ``indices`` in ``box`` (full-resolution x0, y0, x1,
        y1), at ``size`` (w, h) working pixels and grown by ``invalid_margin``: a 0/1 mask,
        or None if there are none."""
        x0, y0, x1, y1 = box
        out = None
        for k in indices:
            got = self._invalid.get(k) if k is not None else None
            if got is None:
                continue
            px, py, patch = got
            ax0, ay0 = max(x0, px), max(y0, py)
            ax1, ay1 = min(x1, px + patch.shape[1]), min(y1, py + patch.shape[0])
            if ax1 <= ax0 or ay1 <= ay0:
                continue
            if out is None:
                out = np.zeros((y1 - y0, x1 - x0), np.uint8)
            out[ay0 - y0:ay1 - y0, ax0 - x0:ax1 - x0] |= patch[ay0 - py:ay1 - py,
                                                              ax0 - px:ax1 - px]
        if out is None:
            return None
        if (x1 - x0, y1 - y0) != size:  # a working pixel any invalid pixel overlaps is
            out = cv2.resize(out, size, interpolation=cv2.INTER_AREA)
        out = np.minimum(out, 1)
        if self._invalid_kernel is not None:
            out = cv2.dilate(out, self._invalid_kernel)
        return out

    # -- search mode --------------------------------------------------------------------

    def _search(self, grey: np.ndarray, t: float, index: int, events: list[LVUEvent]) -> None:
        c = self.cfg
        s = c.search_scale
        self._buffer.append((index, t, grey))
        keep = max(c.buffer_seconds, c.lookback_seconds)
        while self._buffer and t - self._buffer[0][1] > keep:
            self._buffer.popleft()
        if self._probes:
            self._step_probes(grey, t, index, events)
            if self._lock is not None:
                return
        # The search measures every search_frame_step-th frame (the flow over that many
        # frames, reported per frame); every frame is buffered for the ROI's replay.
        step = c.search_frame_step
        self._search_tick += 1
        if step > 1 and self._search_tick % step:
            return
        small = self._prepared(grey, s)
        prev, self._prev_small = self._prev_small, small
        prev_index, self._prev_search_index = self._prev_search_index, index
        gate = self._search_gate.update(small)
        if prev is None:
            return
        self.frames_search += 1
        if gate is None:
            return
        if self._invalid:
            h, w = grey.shape[:2]
            invalid = self._invalid_between((0, 0, w, h), (small.shape[1], small.shape[0]),
                                            index, prev_index)
            if invalid is not None:
                gate = cv2.bitwise_and(gate, cv2.bitwise_xor(invalid, 1))
        if self._exclude:  # other senders' windows: nothing there changed, for the search
            gate = gate.copy()
            for x0, y0, x1, y1 in self._exclude:
                gate[max(0, int(y0 * s)):max(0, int(math.ceil(y1 * s))),
                     max(0, int(x0 * s)):max(0, int(math.ceil(x1 * s)))] = 0
        flow, origin = self._changed_flow(prev, small, gate)
        if step > 1:
            np.multiply(flow, 1.0 / step, out=flow)
        self._flow_vis, self._flow_vis_origin = flow, origin
        if flow.shape[:2] != gate.shape[:2]:
            ox, oy = origin
            gate = gate[oy:oy + flow.shape[0], ox:ox + flow.shape[1]]
        blobs = self._search_blobs.extract(flow, gate, origin=origin)
        updated = {tr.id: b for tr, b in self._tracker.update(blobs, t, index,
                                                              self._search_blobs.split)}
        inv = 1.0 / s
        for tr in list(self._tracker.tracks.values()):
            st = tr.state
            b = updated.get(tr.id)
            if not st:
                st["det"] = ShiftDetector(self._shift_params)
                st["pos"] = np.array([b.cx * inv, b.cy * inv]) if b else np.zeros(2)
                st["off"] = np.zeros(2)
                st["strokes"] = deque(maxlen=7)
                st["blobs"] = deque(maxlen=self._in_place_len)
            if b is not None:
                # The sender's size while it moves (the last blob of a stroke is a remnant).
                st["n_max"] = max(b.n, 0.97 * st.get("n_max", 0.0))
                vx, vy = b.vx * inv, b.vy * inv
                if self._in_place_len:
                    st["blobs"].append((t, b.cx * inv, b.cy * inv, blob_radius(b.n, s),
                                        math.hypot(vx, vy) * step))
                st["pos"] += (vx * step, vy * step)
                st["off"] = 0.9 * st["off"] + 0.1 * (np.array([b.cx, b.cy]) * inv - st["pos"])
            else:
                vx = vy = 0.0
            stroke = st["det"].update(vx, vy, st["pos"][0], st["pos"][1], t, index)
            if stroke is None:
                continue
            prev_stroke = st["strokes"][-1] if st["strokes"] else None
            joined = join_collinear(prev_stroke, stroke) if prev_stroke is not None else None
            if joined is not None:
                st["strokes"][-1] = joined
            else:
                st["strokes"].append(stroke)
            fit = match_cross(st["strokes"], self._cross_params)
            if fit is not None:
                tr, fit = self._largest_cross(tr, fit)
                probe = (self._largest_ready_probe(fit.d, whole_only=True)
                         or self._tool_probe(fit))
                if probe is not None:
                    self._commit_probe(probe, t, index, events)
                else:
                    self._open(tr, fit, t, index, events)
                return
            if c.probe_strokes:
                self._maybe_probe(tr, t, events)
                if self._lock is not None:
                    return
        if self._in_place_len and self.frames_search % c.in_place_every == 0:
            self._in_place_probes(t)

    def _changed_flow(self, prev: np.ndarray, small: np.ndarray, gate: np.ndarray
                      ) -> tuple[np.ndarray, tuple[int, int]]:
        """Search flow, computed only over the bounding box of the pixels that changed;
        the flow and where its top-left pixel is in the frame.

        Blobs keep only gated pixels anyway, and while the view is still but for the
        sender, that box is a small part of the frame. The box is padded so DIS's patches
        and pyramid see context; outside it the flow is zero, so the blobs are extracted
        from the box alone (the pad exceeds what the blur and the closing reach: the same
        blobs as from the whole frame). A box covering most of the frame is not worth
        cropping.
        """
        h, w = small.shape[:2]
        pad = self.cfg.search_crop_pad
        if pad < 0:
            return self._search_flow.compute(prev, small), (0, 0)
        x, y, bw, bh = cv2.boundingRect(gate)
        x0, y0 = max(0, x - pad), max(0, y - pad)
        x1, y1 = min(w, x + bw + pad), min(h, y + bh + pad)
        if (x1 - x0) * (y1 - y0) > 0.6 * w * h:
            return self._search_flow.compute(prev, small), (0, 0)
        if bw == 0 or bh == 0:  # nothing changed: no flow anywhere
            return self._no_flow, (0, 0)
        crop = self._search_crop_flow.compute(np.ascontiguousarray(prev[y0:y1, x0:x1]),
                                              np.ascontiguousarray(small[y0:y1, x0:x1]))
        if pad >= self._blob_reach:
            if not (x0 | y0) & 1:
                return crop, (x0, y0)
            # The labelling scans 2x2 blocks from the image's corner: an even origin keeps
            # its blocks, hence the blobs' order, those of the whole frame.
            # One frame-sized buffer, viewed at the crop's size: no allocation per frame.
            ex, ey = x0 & 1, y0 & 1
            if self._search_even.shape[:2] != (h + 1, w + 1):
                self._search_even = np.zeros((h + 1, w + 1, 2), np.float32)
            out = self._search_even[:y1 - y0 + ey, :x1 - x0 + ex]
            out[:ey].fill(0.0)
            out[:, :ex].fill(0.0)
            out[ey:, ex:] = crop
            return out, (x0 - ex, y0 - ey)
        if self._search_out.shape[:2] != (h, w):
            self._search_out = np.zeros((h, w, 2), np.float32)
        else:
            self._search_out.fill(0.0)
        self._search_out[y0:y1, x0:x1] = crop
        return self._search_out, (0, 0)

    def _largest_cross(self, tr: Track, fit: CrossFit) -> tuple[Track, CrossFit]:
        """Of the crosses traced at the same time by several tracks, the largest.

        At 1 m the arm's elbow is a blob and a track of its own, far from the tool, and it
        traces the cross too, scaled by how much the elbow follows the tool (about 1/3); it
        stops slightly earlier than the tool (it is slower), so its cross can complete
        first. The sender is the part that moves the most: every other track's cross,
        counting its stroke still in progress, that overlaps ``fit`` in time and is
        larger wins.
        """
        larger = self._larger_cross(fit, tr)
        if larger is None:
            return tr, fit
        log.info("cross of track %d (d %.1f px) is a follower of track %d's (d %.1f px): "
                 "locking on the larger", tr.id, fit.d, larger[0].id, larger[1].d)
        return larger

    def _larger_cross(self, fit: CrossFit, exclude: Track | None
                      ) -> tuple[Track, CrossFit] | None:
        """The largest search cross (its stroke in progress counted) overlapping ``fit``
        in time and larger than it, of any track but ``exclude``; None if none."""
        best_tr: Track | None = None
        best = fit
        for other in self._tracker.tracks.values():
            st = other.state
            if other is exclude or not st or len(st["strokes"]) < 5:
                continue
            strokes = list(st["strokes"])
            cur = st["det"].peek()
            if cur is not None:
                joined = join_collinear(strokes[-1], cur)
                if joined is not None:
                    strokes[-1] = joined
                else:
                    strokes.append(cur)
            cand = match_cross(strokes, self._cross_params)
            if (cand is not None and cand.t_start < fit.t_end and fit.t_start < cand.t_end
                    and cand.d > best.d):
                best_tr, best = other, cand
        return (best_tr, best) if best_tr is not None else None

    # -- locking ------------------------------------------------------------------------

    def _open(self, tr: Track, fit: CrossFit, t: float, index: int,
              events: list[LVUEvent]) -> None:
        """Open a session on the cross ``fit`` the search found on track ``tr``."""
        c = self.cfg
        centre_img = np.array(fit.centre) + tr.state["off"]
        size = self._sender_size(tr)
        frames = [f for f in self._buffer if f[0] >= fit.frame_start - 2 - c.gate_lag]
        min_n_full = self._min_n_full(tr)
        # Re-measure the cross at full resolution in the window, like the arcs will be (and
        # with the same noise floor on blob size: without it, a noise speck during a dwell
        # hides the stop between two strokes and the replay merges them).
        lock = self._make_lock(tr.id, centre_img, fit.d, size, min_n_full)
        lock.pos = np.array([0.0, -fit.d])
        fit2 = self._replay(lock, frames)
        if fit2 is not None:
            self._commit(lock, fit2, size, min_n_full, tr.id, "roi", t, index, events)
        else:
            log.info("cross not re-measured in the ROI; using the search measurement")
            lock = self._make_lock(tr.id, centre_img, fit.d, size, min_n_full)
            self._commit(lock, fit, size, min_n_full, tr.id, "search", t, index, events,
                         recentre=False)

    def _sender_size(self, tr: Track, largest: bool = False) -> float:
        """The sender's size (full-resolution px, the equivalent radius of its track's last
        blob's fastest part, or of its largest while it moved), which pads the window
        (``roi_pad``).

        The last blob, however a session opens (``probe_size`` "last"). Probes used the
        track's largest blob while it moved, which takes in the forearm while the TCP
        translates through the cross: their windows had 2.6 times the area of
        search-opened ones for the same sender (at 3 m, 100 against 62 px), the DIS and
        blob cost with them. Measured on
        the bench's 260 clips, decoded both ways in one run: the same 128/130 clean
        messages and 45 against 44 with passers-by, the ROI 1.30x (clean) and 1.45x (two
        lanes) faster, the search 1.04-1.20x (its live probes). The hybrid decoder keeps the
        largest blob for probes under its masked LED (docs/hybrid.md).
        """
        n = tr.state.get("n_max", tr.blob.n) if largest else tr.blob.n
        return blob_radius(n, self.cfg.search_scale)

    def _min_n_full(self, tr: Track) -> float:
        """Smallest sender blob in full-resolution pixels, from the track's largest blob
        while it moved (its last one is a remnant)."""
        return (self.cfg.min_blob_fraction * tr.state.get("n_max", tr.blob.n)
                / self.cfg.search_scale ** 2)

    def _commit(self, lock: _Lock, fit: CrossFit, size: float, min_n_full: float,
                track_id: int, source: str, t: float, index: int, events: list[LVUEvent],
                recentre: bool = True,
                prime: list[tuple[int, float, np.ndarray]] | None = None,
                look_back: bool = True, seen: np.ndarray | None = None) -> None:
        """Open the session: the window re-centred on ``fit`` (measured in ``lock``'s
        window; widened to cover ``seen`` too, the offset from there to where that window
        saw the sender: ``probe_widen``), its gate primed with the last frames (of
        ``prime`` if given: the frames up to the cross's end when it was found in the
        buffer), the cross recorded.

        Unless ``look_back`` is off, the frames before the cross are first read in that
        window (:meth:`_look_back`): if this cross closes a session the search missed,
        that session is decoded from them and no new one opens."""
        c = self.cfg
        scale = self._time_scale(self._known_lengths(fit.strokes))
        if scale is not None and not c.clock_min_scale <= scale <= c.clock_max_scale:
            self._refuse_timing(fit, scale, events)
            return
        if recentre:
            shift = np.array(fit.centre)
            here = lock.pos - shift
            centre, slack = lock.centre + shift, 0.0
            if seen is not None:  # a window over both where it was put and where it was seen
                centre = centre + 0.5 * seen
                slack = 0.5 * float(np.max(np.abs(seen)))
            lock = self._make_lock(track_id, centre, fit.d, size, min_n_full, slack)
            lock.pos = here
        if self._excluded(lock.centre):
            log.info("cross at (%.0f, %.0f) px is in an excluded window: no session",
                     lock.centre[0], lock.centre[1])
            return
        if (look_back and c.lookback_seconds > 0
                and self._look_back(lock, fit, size, min_n_full, track_id, events)):
            return
        if look_back and self._closes_released(lock, fit, t):
            return
        x0, y0, x1, y1 = lock.box
        frames = list(self._buffer) if prime is None else prime
        for fi, _, g in frames[-(c.gate_lag + 1):]:
            self._roi_motion(lock, g[y0:y1, x0:x1], measure=False)
            if prime is not None:
                lock.prev_index = fi
        lock.last_motion_t = t
        self._lock = lock
        self._buffer.clear()
        self._tracker.reset()
        self._probes.clear()
        lock.tentative = fit.partial
        lock.trace_mark = len(self._trace)
        lock.plane = cross_plane(fit)
        self._calibrate_clock(lock, list(fit.strokes))
        for s in fit.strokes:
            self._record("cross", s)
        info = {
            "roi_centre_px": (float(lock.centre[0]), float(lock.centre[1])),
            "roi_radius_px": float(lock.radius), "lvu_px": float(lock.unit),
            "d_px": float(lock.d), "d_source": source, "ofc": track_id,
            "cross_residual": float(fit.residual), "opens": True,
            "window_px": tuple(int(v) for v in lock.box), "sender_size_px": float(size)}
        if fit.partial:
            info["cross_strokes"] = list(fit.numbers)
            info["cross_extras"] = fit.extras
        toggle = Toggle(t=t, frame=index, channel=CHANNEL, info=info)
        if lock.tentative:
            lock.held.append(toggle)
            log.info("tentative session on a partial cross (strokes %s, %d extra): "
                     "waiting for %d symbols", fit.numbers, fit.extras,
                     c.partial_confirm_symbols)
        else:
            events.append(toggle)

    def _remember(self, lock: _Lock, t: float, frame: int | None) -> None:
        """``lock`` is released before its lead-out: its sender goes on drawing the rest of
        the message, then its closing cross (``_closes_released``). A tentative session was
        never reported (its closing cross may still open a session the look-back reads)."""
        c = self.cfg
        if c.release_memory_seconds > 0 and not lock.tentative and lock.phase in (
                "lead_in", "symbols"):
            self._released = _Released(lock.centre.copy(), lock.radius, lock.d,
                                       t + c.release_memory_seconds, frame)

    def _closes_released(self, lock: _Lock, fit: CrossFit, t: float) -> bool:
        """Whether the cross ``fit`` (the session ``lock`` it would open) is the closing
        cross of the session released before its lead-out (``_remember``): in its window
        (centres within its circle's radius), of its size (d within 50 %), in time. Then it
        opens nothing and the search starts over: the receiver was told that session was
        lost, and a session opened on its closing cross would read the sender's next
        opening cross as 1-LVU symbols (wrong messages) and the next session's symbols in
        it. The first such cross is taken; a cross after it opens a session as usual (a
        sender that gave up on a session and began a new one loses that one, never reads
        wrong; its closing cross's look-back may still read it)."""
        rel = self._released
        if rel is None:
            return False
        if t > rel.until:
            self._released = None
            return False
        if (float(np.hypot(*(lock.centre - rel.centre))) > rel.radius
                or abs(fit.d / rel.d - 1.0) > 0.5):
            return False
        log.info("the cross at frames %d-%d is the closing cross of the session released at "
                 "frame %s: no session", fit.frame_start, fit.frame_end, rel.frame)
        self._released = None
        self._buffer.clear()
        self._tracker.reset()
        self._probes.clear()
        return True

    def _look_back(self, lock: _Lock, fit: CrossFit, size: float, min_n_full: float,
                   track_id: int, events: list[LVUEvent]) -> bool:
        """Whether the cross ``fit`` closed a session the search missed, now decoded.

        Opening and closing crosses look alike, and a passer-by that spoils the opening
        one leaves the search nothing to lock on until the closing one (bench, two lanes:
        20 of 130 clips opened only there and decoded nothing). The sender draws both on
        the same circle, so the frames before this cross (``lookback_seconds`` of them) are
        measured in its window like a probe's: the crosses found there (whole ones first,
        then partial ones, each the latest first; three at most) are tried as the opening
        of a session decoded from the frames after it.
        One that ends on this cross (its closing cross) is the session the search missed:
        its events are returned, stamped with their own frames, and this cross opens
        nothing. One that closes earlier is a whole message missed before this cross,
        returned too, and this cross then opens a session as usual. Anything else (lost,
        or still open after this cross) leaves no trace. Costs: one window measurement
        per buffered frame, once per session opened (the window holds no change, and
        costs next to nothing, while the sender and the view are still).
        """
        c = self.cfg
        start = fit.t_start - c.lookback_seconds
        before = [f for f in self._buffer if start <= f[1] and f[0] < fit.frame_start - 1]
        # a cross, a lead-in, a symbol and a lead-out take 3 s at least
        if not before or before[-1][1] - before[0][1] < 3.0:
            return False
        scan = self._make_lock(track_id, lock.centre, lock.d, size, min_n_full)
        x0, y0, x1, y1 = scan.box
        strokes: list[Stroke] = []
        every: list[Stroke] = []
        found: list[tuple[CrossFit, np.ndarray]] = []
        for fi, ft, g in before:
            stroke = self._window_step(scan, g[y0:y1, x0:x1], ft, fi)[1]
            if stroke is None:
                continue
            pieces = self._split_corner(stroke)
            strokes += pieces
            every += pieces
            cand = self._window_cross(strokes)
            if cand is not None and abs(cand.d / fit.d - 1.0) <= 0.5:
                found.append((cand, scan.pos.copy()))
                strokes = []
        log.debug("look-back over frames %d-%d before the cross at frame %d: %d strokes "
                  "left, crosses ending at frames %s", before[0][0], before[-1][0],
                  fit.frame_end, len(strokes), [cand.frame_end for cand, _ in found])
        saved = deque(self._buffer)
        # whole crosses before partial ones, the latest first (a partial "cross" may be
        # 1-LVU arcs back and forth, which run like its last strokes)
        order = sorted(range(len(found)), key=lambda i: (found[i][0].partial, -i))
        trials: list[tuple[str, CrossFit, np.ndarray, int]] = [
            ("lookback", cand, pos - np.array(cand.centre), cand.frame_end)
            for cand, pos in [found[i] for i in order[:3]]]
        if not found and c.lookback_lead_in:
            log.debug("look-back strokes: %s", ", ".join(
                f"{st.frame_start}-{st.frame_end} ({st.dx:.1f}, {st.dy:.1f})"
                for st in every))
            # No cross: the lead-in (straight from the centre to the circle's right) marks
            # where a session began as well, and this cross tells its size.
            opening_fit = replace(fit, centre=(0.0, 0.0), strokes=(), numbers=(), extras=0)
            # opened 3 frames early, in the dwell before the lead-in (0.12 s)
            trials += [("lookback_lead_in", opening_fit, np.zeros(2), st.frame_start - 3)
                       for st in self._lead_ins(every, fit.d)[:4]]
        released = self._released  # a session read back is never one released here
        for source, cand, pos, frame in trials:
            outcome = self._read_back(lock, cand, pos, frame, source, fit, size, min_n_full,
                                      track_id, saved, events)
            self._released = released
            if outcome is not None:
                return outcome
        return False

    def _lead_ins(self, strokes: list[Stroke], d: float) -> list[Stroke]:
        """Of window ``strokes``, those that could be the lead-in of a session whose cross
        measured ``d``: straight like a cross stroke, rightwards within the cross's angle
        tolerance, R long within 35 %; the earliest first."""
        c = self.cfg
        r = roi_radius(d, c.alpha)
        cos_tol = math.cos(math.radians(c.cross_angle_tolerance_deg))
        return [st for st in strokes
                if st.straightness >= c.cross_min_straightness and st.chord > 0
                and st.dx / st.chord >= cos_tol and 0.65 * r <= st.chord <= 1.35 * r]

    def _read_back(self, lock: _Lock, cand: CrossFit, pos: np.ndarray, frame: int,
                   source: str, fit: CrossFit, size: float, min_n_full: float,
                   track_id: int, saved: deque, events: list[LVUEvent]) -> bool | None:
        """Decode a session opened at ``frame`` of the buffered frames ``saved`` (the
        sender at ``pos`` from the circle's centre, its cross ``cand``): True if it
        closed on the cross ``fit`` just seen, False if it was a whole message before it
        (its events are added to ``events`` either way), None if neither (no trace left:
        the buffer, the trace and the frame count are restored)."""
        mark, frames_roi = len(self._trace), self.frames_roi
        got: list[LVUEvent] = []
        opening = self._make_lock(track_id, lock.centre, cand.d, size, min_n_full)
        opening.pos = pos.copy()
        prime = [f for f in saved if f[0] <= frame]
        t_open = prime[-1][1] if prime else cand.t_end
        self._commit(opening, cand, size, min_n_full, track_id, source, t_open, frame, got,
                     recentre=False, prime=prime, look_back=False)
        self._catch_up([f for f in saved if f[0] > frame], got)

        def sound() -> bool:
            """Symbols read, the sender never lost, and for an opening inferred from a
            lead-in every stroke made sense (an arc read from its duration alone, too,
            is a stroke that fitted nothing)."""
            return (not any(isinstance(e, SignalLost) for e in got)
                    and any(isinstance(e, Symbol) for e in got)
                    and (source != "lookback_lead_in"
                         or opening.junk == 0 == opening.rescued))

        if (self._lock is opening and opening.phase == "closing" and sound()
                and (len(opening.closing) >= self.cfg.lookback_live_strokes > 0)
                and cross_under_way(opening.closing, opening.d, self._closing_params)
                == len(opening.closing)):
            # The search saw this cross before its last stroke ended (it counts the
            # stroke under way), the window not yet: the session read back is drawing
            # its closing cross. It goes on live and closes when the cross is done.
            log.info("the cross at frame %d is closing a session the search missed (opened "
                     "at frame %d, found in the buffered frames: %s): it goes on live",
                     fit.frame_end, frame, source)
            events.extend(got)
            self._buffer.clear()
            return True
        if self._lock is opening and opening.phase == "closing":
            # The search saw this cross end (it stopped) a frame or two before the
            # window's detector would: its last stroke ends here.
            stroke = opening.detector.flush()
            if stroke is not None:
                self._on_stroke(stroke, got)
        closes = [e for e in got if isinstance(e, Toggle) and not e.info.get("opens")]
        whole = self._lock is None and len(closes) == 1 and sound()
        self._lock = None
        self._buffer = deque(saved)
        if whole and closes[0].frame is not None and closes[0].frame >= fit.frame_start - 2:
            log.info("the cross at frame %d closed a session the search missed (opened "
                     "at frame %d, found in the buffered frames: %s)", fit.frame_end,
                     frame, source)
            events.extend(got)
            self._buffer.clear()
            return True
        if whole:
            log.info("a whole session missed before the cross at frame %d recovered "
                     "from the buffered frames (frames %d-%d)", fit.frame_end,
                     frame, closes[0].frame)
            events.extend(got)
            return False
        log.debug("look-back session from frame %d (%s): %s", frame, source,
                  ", ".join(f"{type(e).__name__}@{getattr(e, 'frame', None)}"
                            for e in got) or "nothing")
        del self._trace[mark:]
        self.frames_roi = frames_roi
        return None

    def _settle(self, lock: _Lock, new: list[LVUEvent], events: list[LVUEvent],
                final: bool = False) -> None:
        """Confirm or drop the tentative session ``lock`` after a step that produced
        ``new`` events.

        Confirmed (its held events released, in order) once it has read
        ``partial_confirm_symbols`` symbols without a junk stroke, or its closing cross;
        dropped, with every held event, at its first junk stroke, when its lock is
        released, or at the end of the stream: a partial cross is weak evidence, and only
        a sender tracing the circle after it is a sender.
        """
        lock.held.extend(new)
        closed = any(isinstance(e, Toggle) and e.info.get("opens") is False
                     for e in lock.held)
        symbols = sum(isinstance(e, Symbol) for e in lock.held)
        if closed or (symbols >= self.cfg.partial_confirm_symbols and not lock.junk
                      and self._lock is lock):
            log.info("tentative session confirmed by %d symbols", symbols)
            self.tentative_confirmed += 1
            lock.tentative = False
            events.extend(lock.held)
            lock.held.clear()
            return
        if self._lock is lock and not lock.junk and not final:
            return
        log.info("tentative session dropped after %d symbols (%s)", symbols,
                 "junk stroke" if lock.junk else "lock released" if self._lock is not lock
                 else "end of stream")
        self.tentative_dropped += 1
        lock.held.clear()
        del self._trace[lock.trace_mark:]
        if self._lock is lock:
            self._release()

    # -- probes -------------------------------------------------------------------------

    def _maybe_probe(self, tr: Track, t: float, events: list[LVUEvent]) -> None:
        """Watch a window where a track's last strokes run like part of the cross.

        A passer-by behind the sender breaks its search track in the middle of the cross,
        so no one track sees all seven strokes. But two consecutive strokes of the cross
        (no two pairs point alike) tell where its centre is; a *probe* measures that window
        like a session would (full resolution, flow faster than a sender left out),
        first over the buffered frames, then live, until it sees a whole cross there
        (the search's tolerances) or the time the rest of the cross needs runs out.
        """
        c = self.cfg
        k = c.probe_strokes
        last = list(tr.state["strokes"])[-k:]
        if len(last) < k or sum(not p.in_place for p in self._probes) >= c.max_probes:
            return
        cos_tol = math.cos(math.radians(c.cross_angle_tolerance_deg))
        j = None
        for off in range(0, 8 - k):
            if all(st.chord > 0 and st.straightness >= c.cross_min_straightness
                   and (st.dx * ex + st.dy * ey) / st.chord >= cos_tol
                   for st, (ex, ey) in zip(last, CROSS_DIRECTIONS[off:off + k], strict=True)):
                j = off
                break
        if j is None:
            return
        lengths = [st.rho for st in last]
        d = float(np.median(lengths))
        if not c.cross_min_d <= d <= c.cross_max_d or max(lengths) > 3.0 * min(lengths):
            return
        if c.probe_speed_margin > 0 and c.max_sender_speed > 0:
            # Strokes d long, run faster than a sender can move a d = alpha * r_c stroke,
            # are a passer-by's jitter: most probes were theirs (see the config field).
            cap = (c.probe_speed_margin * c.max_sender_speed * d / (c.alpha * c.r_c)
                   * self._frame_interval())
            if any(st.rho > cap * max(1, st.frame_end - st.frame_start) for st in last):
                return
        centre = last[-1].stop - d * CROSS_POINTS[j + k] + tr.state["off"]
        if any(float(np.hypot(*(pr.lock.centre - centre))) < 2.0 * max(d, pr.lock.d)
               for pr in self._probes):
            return
        per_stroke = (last[-1].t_end - last[0].t_start) / k
        size = self._sender_size(tr, largest=c.probe_size == "largest")
        min_n_full = self._min_n_full(tr)
        lock = self._make_lock(tr.id, centre, d, size, min_n_full, c.probe_slack * d)
        lock.pos = np.array([0.0, -d])
        if c.probe_widen > 0:  # where the sender is seen, for the session (_commit_probe)
            lock.anchors = deque(maxlen=len(self._buffer) + 64)
        probe = _Probe(lock=lock, track_id=tr.id, size=size, min_n_full=min_n_full,
                       t_expire=t + 1.5 * (7 - j - k) * per_stroke + 1.0)
        self.probes_opened += 1
        log.debug("probe on track %d at (%.0f, %.0f), strokes %d-%d of a cross", tr.id,
                  centre[0], centre[1], j + 1, j + k)
        # A track often looks like the cross's last strokes only on the sender's first
        # arcs (1-LVU arcs back and forth run right, left), after the cross: so the cross
        # is looked for after every replayed stroke, and a session opened on it catches
        # up on the frames after it (see _commit_probe).
        self._replay_probe(probe, last[0].t_start - 1.5 * j * per_stroke - 0.5)
        self._probes.append(probe)

    def _in_place_probes(self, t: float) -> None:
        """Probe where a search track moves in place (see :mod:`vbc_mbc.inplace`), unless
        a probe or a recent in-place probe is there already."""
        self._in_place_tried = [e for e in self._in_place_tried if e[2] > t]
        dt = self._frame_interval() * self.cfg.search_frame_step
        for tr in list(self._tracker.tracks.values()):
            hist = tr.state.get("blobs")
            if not hist or hist[-1][0] < t - 1e-6:
                continue
            ip = in_place(hist, t, dt, self._in_place_params)
            if ip is None:
                continue
            xy = np.array(ip.centre)
            reach = max(ip.extent, 2.0 * ip.size)
            if any(float(np.hypot(*(p.lock.centre - xy))) < reach + p.lock.radius
                   for p in self._probes):
                continue
            if any(float(np.hypot(*(e[0] - xy))) < reach + e[1] for e in self._in_place_tried):
                continue
            self._in_place_tried.append((xy, reach, t + self.cfg.in_place_cooldown))
            self._in_place_probe(tr, ip, t)
            if any(p.ready is not None for p in self._probes):
                return

    def _in_place_probe(self, tr: Track, ip: InPlace, t: float) -> None:
        """Measure a window where ``tr`` moves in place over the buffered frames, for each
        guess of the cross's d in turn, until one sees a cross (placed, see
        :meth:`_place_in_place`); else keep the middle guess's window live."""
        c = self.cfg
        size = self._sender_size(tr, largest=c.probe_size == "largest")
        min_n_full = self._min_n_full(tr)
        centre = np.array(ip.centre)
        self.in_place_probes += 1
        log.debug("in-place probe on track %d at (%.0f, %.0f): extent %.1f px, size %.1f px",
                  tr.id, centre[0], centre[1], ip.extent, ip.size)
        keep: _Probe | None = None
        t_first = t - c.in_place_replay
        slack = min(ip.extent, 2.0 * ip.size)
        for i in range(c.in_place_rungs):
            d = max(c.cross_min_d, ip.size * c.in_place_d_per_size * c.in_place_rung_ratio ** i)
            lock = self._make_lock(tr.id, centre, d, size, min_n_full, slack)
            lock.pos = np.array([0.0, -d])
            lock.anchors = deque(maxlen=len(self._buffer) + 64)
            probe = _Probe(lock=lock, track_id=tr.id, size=size, min_n_full=min_n_full,
                           t_expire=t + c.in_place_live, source="in_place", in_place=True)
            if self._replay_probe(probe, t_first):
                placed = self._place_in_place(probe, t)
                log.debug("in-place probe on track %d, d guess %.1f px: a cross (d %.1f px)"
                          " from %.1f s ago%s", tr.id, d, probe.ready.d if probe.ready else 0,
                          t - (probe.ready.t_start if probe.ready else t),
                          ", placed" if placed is not None else ", not placed")
                if placed is not None:
                    self._probes.append(placed)
                    return
            elif i == c.in_place_rungs // 2:
                keep = probe
        if keep is not None:
            self._probes.append(keep)

    def _place_in_place(self, probe: _Probe, t: float) -> _Probe | None:
        """A probe of the usual size on the cross an in-place probe saw, placed by where
        the tool was seen while it drew it; it must see that cross again (None if not)."""
        fit = probe.ready
        assert fit is not None
        off = self._anchor(probe.lock, fit)
        if off is None:
            return None
        c = self.cfg
        centre = probe.lock.centre + np.asarray(fit.centre) + off
        lock = self._make_lock(probe.track_id, centre, fit.d, probe.size, probe.min_n_full,
                               c.probe_slack * fit.d)
        lock.pos = np.array([0.0, -fit.d])
        placed = _Probe(lock=lock, track_id=probe.track_id, size=probe.size,
                        min_n_full=probe.min_n_full, t_expire=t + 1.0, source="in_place")

        def same(f: CrossFit) -> bool:
            return abs(f.t_end - fit.t_end) <= 0.5

        if not self._replay_probe(placed, fit.t_start - 0.5, accept=same):
            log.debug("in-place probe on track %d: no cross where its tool was (%.0f, %.0f)",
                      probe.track_id, centre[0], centre[1])
            return None
        log.info("in-place probe on track %d: the cross at (%.0f, %.0f), d %.1f px",
                 probe.track_id, centre[0], centre[1], placed.ready.d if placed.ready else 0)
        return placed

    def _replay_probe(self, probe: _Probe, t_first: float,
                      accept: Callable[[CrossFit], bool] | None = None) -> bool:
        """Measure ``probe``'s window over the buffered frames from ``t_first`` on, until it
        sees a cross (one ``accept`` takes, if given); whether it did. It then stays at the
        frame it saw it (``in_buffer`` if later frames are buffered)."""
        lock = probe.lock
        x0, y0, x1, y1 = lock.box
        for fi, ft, g in self._buffer:
            if ft < t_first:
                continue
            stroke = self._window_step(lock, g[y0:y1, x0:x1], ft, fi)[1]
            if stroke is None:
                continue
            probe.strokes += self._split_corner(stroke)
            self._check_probe(probe, fi)
            if probe.ready is not None:
                if accept is None or accept(probe.ready):
                    probe.in_buffer = fi < self._buffer[-1][0]
                    return True
                probe.ready = None
        return False

    def _step_probes(self, grey: np.ndarray, t: float, index: int,
                     events: list[LVUEvent]) -> None:
        """Advance every probe by one frame; open the session once a probe's cross has
        waited ``probe_wait_frames`` for a larger one (see :meth:`_check_probe`)."""
        self._probes = [p for p in self._probes if not self._excluded(p.lock.centre)]
        for probe in list(self._probes):
            if probe.ready is None and t > probe.t_expire:
                self._probes.remove(probe)
                continue
            if probe.in_buffer:
                continue  # its window stays at the frame it saw the cross (catch-up)
            x0, y0, x1, y1 = probe.lock.box
            stroke = self._window_step(probe.lock, grey[y0:y1, x0:x1], t, index)[1]
            if stroke is not None and probe.ready is None:
                probe.strokes += self._split_corner(stroke)
                self._check_probe(probe, index)
                if probe.in_place and probe.ready is not None:
                    self._probes.remove(probe)
                    placed = self._place_in_place(probe, t)
                    if placed is not None:
                        self._probes.append(placed)
        first_ready = min((p.ready_index for p in self._probes if p.ready is not None),
                          default=None)
        if first_ready is None or first_ready + self.cfg.probe_wait_frames > index:
            return
        best = self._largest_ready_probe(0.0)
        assert best is not None and best.ready is not None
        best = self._tool_probe(best.ready) or best
        assert best.ready is not None
        larger = self._larger_cross(best.ready, None)
        if larger is not None:
            # At 1 m the elbow traces a smaller cross, and its probe may finish first.
            log.info("track %d's cross is larger (d %.1f px) than the probe's: locking on it",
                     larger[0].id, larger[1].d)
            self._open(larger[0], larger[1], t, index, events)
            return
        self._commit_probe(best, t, index, events)

    def _largest_ready_probe(self, min_d: float, whole_only: bool = False
                             ) -> _Probe | None:
        """Of the probes that saw a cross larger than ``min_d`` px, the largest one's; a
        whole cross before a partial one (``whole_only``: only whole ones)."""
        # An in-place probe's centre was a guess: its cross wins over another one (a
        # probe's or the search's) only if clearly larger (the tool's, where the other saw
        # the elbow's).
        def weight(p: _Probe) -> float:
            d = p.ready.d if p.ready is not None else 0.0
            return d / self.cfg.follower_ratio if p.source == "in_place" else d

        ready = [p for p in self._probes if p.ready is not None and weight(p) > min_d
                 and not (whole_only and p.ready.partial)]
        return max(ready, key=lambda p: (not p.ready.partial if p.ready else False,
                                         weight(p))) if ready else None

    def _tool_probe(self, whole: CrossFit) -> _Probe | None:
        """The ready probe whose partial cross is the tool's when ``whole`` is its
        elbow's (``follower_ratio``), else None.

        The elbow's cross is the tool's scaled down (about 1/3 at 1 m) and in step with
        it. A passer-by spoils the tool's cross (the largest target) and leaves the
        elbow's whole, and a whole cross would win over the partial one: the session
        then reads the elbow (bench, two lanes: 10 of the 21 sessions opened at 1 m had a
        cross 0.28-0.68 of the true size, and 2 of 26 messages were read). A partial
        cross far larger whose strokes start and end with the whole one's is the tool's.
        """
        c = self.cfg
        if whole.partial or c.follower_ratio <= 0:
            return None
        tools = [p for p in self._probes
                 if p.ready is not None and p.ready.partial
                 and p.ready.d >= c.follower_ratio * whole.d and self._in_step(p.ready, whole)]
        best = max(tools, key=lambda p: p.ready.d if p.ready else 0.0, default=None)
        if best is not None and best.ready is not None:
            log.info("probe on track %d's partial cross (d %.1f px) is the tool's: the whole"
                     " cross (d %.1f px) follows it", best.track_id, best.ready.d, whole.d)
        return best

    def _in_step(self, partial: CrossFit, whole: CrossFit) -> bool:
        """Whether most of ``partial``'s strokes start and end with the same strokes of
        ``whole`` (within ``follower_sync`` s)."""
        tol = self.cfg.follower_sync
        n = len(whole.strokes)
        hits = 0
        for num, s in zip(partial.numbers, partial.strokes, strict=False):
            i = n - (8 - num)
            if 0 <= i < n:
                w = whole.strokes[i]
                hits += abs(s.t_start - w.t_start) <= tol and abs(s.t_end - w.t_end) <= tol
        return hits >= max(3, len(partial.numbers) - 2)

    def _commit_probe(self, probe: _Probe, t: float, index: int,
                      events: list[LVUEvent]) -> None:
        """Open the session on ``probe``'s cross, measured in the probe's window.

        (Replaying the cross in a narrower session window was tried: under a passer-by it
        read the stroke length 28 % short where the probe's own reading was within 20 %.)
        A probe that saw the cross in the buffered frames opens the session at the cross's
        end and measures the buffered frames after it as the session's.
        """
        first = probe
        for probe in (first, self._leader_probe(first) or first):
            assert probe.ready is not None
            if self._excluded(probe.lock.centre + np.array(probe.ready.centre)):
                if first in self._probes:  # an excluded window's cross: never tried again
                    self._probes.remove(first)
                return
        fit = probe.ready
        assert fit is not None
        lock = probe.lock
        seen = self._anchor(lock, fit) if self.cfg.probe_widen > 0 else None
        if seen is not None:
            far = float(np.max(np.abs(seen))) / roi_radius(fit.d, self.cfg.alpha)
            log.info("probe on track %d: the sender seen (%.1f, %.1f) px, %.2f R, from where "
                     "its window put it%s", probe.track_id, seen[0], seen[1], far,
                     ": the session's window covers both" if far > self.cfg.probe_widen
                     else "")
            if far <= self.cfg.probe_widen:
                seen = None
        if not probe.in_buffer:
            self._commit(lock, fit, probe.size, probe.min_n_full, probe.track_id, probe.source,
                         t, index, events, seen=seen)
            return
        after = [f for f in self._buffer if f[0] > probe.ready_index]
        before = [f for f in self._buffer if f[0] <= probe.ready_index]
        self._commit(lock, fit, probe.size, probe.min_n_full, probe.track_id, probe.source,
                     fit.t_end, fit.frame_end, events, prime=before, seen=seen)
        log.info("session opened on a cross in the buffer: catching up on %d frames",
                 len(after))
        self._catch_up(after, events)

    def _leader_probe(self, probe: _Probe) -> _Probe | None:
        """A probe on the part of the view that traced ``probe``'s cross in step with it and
        ``leader_ratio`` times larger (see :mod:`vbc_mbc.leader`), whose own window saw
        that larger cross in the buffered frames; None if there is no such part.

        At 1-2 m a passer-by can break the tool's search track while the elbow's cross
        completes: the session must read the tool.
        """
        c = self.cfg
        fit = probe.ready
        if not c.leader_check or fit is None:
            return None
        s = c.search_scale
        by_index = {fi: g for fi, _, g in self._buffer}
        prepared: dict[int, np.ndarray] = {}

        def frame(i: int) -> np.ndarray | None:
            if i not in prepared:
                g = by_index.get(i)
                if g is None:
                    return None
                prepared[i] = self._prepared(g, s)
            return prepared[i]

        own_centre = probe.lock.centre + np.array(fit.centre)
        leader = leader_of(fit, (float(own_centre[0]), float(own_centre[1])), frame,
                           self._leader_flow.compute, s, c.leader_ratio)
        if leader is None:
            return None
        centre = np.array(leader.centre)
        size = probe.size  # (the map's fastest region is smeared over the strokes)
        lock = self._make_lock(probe.track_id, centre, leader.d, size, probe.min_n_full,
                               c.probe_slack * leader.d)
        lock.pos = np.array([0.0, -leader.d])
        new = _Probe(lock=lock, track_id=probe.track_id, size=size,
                     min_n_full=probe.min_n_full, t_expire=probe.t_expire)
        # Its window's cross, larger than the found one (the map reads both short).
        floor = max(1.25 * fit.d, 0.7 * leader.d)
        if self._replay_probe(new, fit.t_start - 0.5, lambda f: f.d >= floor):
            assert new.ready is not None
            log.info("probe on track %d's cross (d %.1f px) follows a larger one at "
                     "(%.0f, %.0f) (d %.1f px): opening there", probe.track_id, fit.d,
                     centre[0], centre[1], new.ready.d)
            return new
        if not c.leader_from_map or leader.steady < c.leader_map_steady:
            log.info("probe on track %d's cross (d %.1f px) may follow a larger one at "
                     "(%.0f, %.0f) (d %.1f px, steady %.2f), whose window saw no cross",
                     probe.track_id, fit.d, centre[0], centre[1], leader.d, leader.steady)
            return None
        # The passer-by that broke the tool's search track spoils its window's cross too;
        # the map read the tool's d in step with the found cross: open on that, tentatively
        # (as a partial cross: held until two symbols on its circle confirm it).
        log.info("probe on track %d's cross (d %.1f px) follows a larger one at (%.0f, %.0f) "
                 "(d %.1f px), whose window saw no cross: a tentative session on the map's "
                 "reading", probe.track_id, fit.d, centre[0], centre[1], leader.d)
        lock = self._make_lock(probe.track_id, centre, leader.d, size, probe.min_n_full)
        lock.pos = np.zeros(2)  # at the cross's centre when it ends
        on_map = _Probe(lock=lock, track_id=probe.track_id, size=size,
                        min_n_full=probe.min_n_full, t_expire=probe.t_expire, source="leader")
        on_map.ready = replace(fit, centre=(0.0, 0.0), d=leader.d,
                               numbers=stroke_numbers(fit))
        on_map.ready_index = fit.frame_end
        on_map.in_buffer = fit.frame_end < self._buffer[-1][0]
        return on_map

    def _catch_up(self, frames: list[tuple[int, float, np.ndarray]],
                  events: list[LVUEvent]) -> None:
        """Run the session just opened over buffered ``frames`` until it ends."""
        session = self._lock
        if session is None:
            return
        x0, y0, x1, y1 = session.box
        t0, c0 = time.perf_counter(), time.process_time()
        for fi, ft, g in frames:
            if self._lock is not session:
                break
            self._session_step(g[y0:y1, x0:x1], ft, fi, events)
            self.catch_up_frames += 1
        self.catch_up_seconds += time.perf_counter() - t0
        self.catch_up_cpu += time.process_time() - c0

    def _window_cross(self, strokes: list[Stroke], why: list[str] | None = None
                      ) -> CrossFit | None:
        """The cross (whole, else partial) that window ``strokes`` end in, with the
        search's tolerances: a probe's test, and the look-back's."""
        fit = match_cross(strokes, self._cross_params, why=why)
        c = self.cfg
        if fit is None and c.partial_cross_min_strokes:
            fit = match_partial_cross(strokes, self._cross_params,
                                      c.partial_cross_min_strokes, c.partial_cross_extras)
        return fit

    def _check_probe(self, probe: _Probe, index: int) -> None:
        """Mark ``probe`` ready if its strokes end in a whole cross.

        The session does not open at once: at 1 m the elbow traces a smaller cross that
        ends a frame or two before the tool's, so a ready probe waits ``probe_wait_frames``
        (shorter than the sender's dwell before the lead-in) for a larger cross.
        """
        why: list[str] = []
        fit = self._window_cross(probe.strokes, why)
        if fit is None:
            if len(probe.strokes) >= 5:
                log.debug("probe on track %d: no cross yet (%s)", probe.track_id, why[0])
            return
        log.info("probe on track %d saw %s cross (d %.1f px)", probe.track_id,
                 f"a partial ({fit.numbers})" if fit.partial else "the whole", fit.d)
        probe.ready, probe.ready_index = fit, index

    def _window_noise(self, scale: float) -> float:
        """Noise sigma of a frame difference at the window's working scale (buffered frames).

        Downscaling averages pixels, so the noise the window's change gate must clear
        shrinks with the working scale: it is measured on frames prepared the same way.
        """
        c = self.cfg
        if len(self._buffer) <= c.gate_lag:
            return 1.0
        a, b = self._buffer[-1][2], self._buffer[-1 - c.gate_lag][2]
        return estimate_noise(self._prepared(a, scale), self._prepared(b, scale))

    def _prepared(self, grey: np.ndarray, scale: float) -> np.ndarray:
        """``grey`` as the flow sees it: downscaled by ``scale`` (INTER_AREA, below 1) and
        blurred by ``pre_blur``."""
        out = grey if scale >= 1.0 else cv2.resize(grey, None, fx=scale, fy=scale,
                                                   interpolation=cv2.INTER_AREA)
        if self.cfg.pre_blur > 0:
            out = cv2.GaussianBlur(out, (0, 0), self.cfg.pre_blur)
        return out

    def _make_lock(self, track_id: int, centre: np.ndarray, d: float, size: float,
                   min_n_full: float = 0.0, slack: float = 0.0) -> _Lock:
        """A window on the circle around ``centre``; ``slack`` px more on every side where
        the centre is uncertain (a probe's, from two search strokes). Blobs of fewer than
        ``min_n_full`` full-resolution pixels are noise there."""
        c = self.cfg
        h, w = self._shape or (0, 0)
        radius = roi_radius(d, c.alpha)
        half = radius * (1.0 + c.roi_margin) + max(4.0, c.roi_pad * size) + slack
        x0 = int(max(0, math.floor(centre[0] - half)))
        y0 = int(max(0, math.floor(centre[1] - half)))
        x1 = int(min(w, math.ceil(centre[0] + half)))
        y1 = int(min(h, math.ceil(centre[1] + half)))
        # Working resolution: a circle of more than roi_work_radius px is measured on a
        # downscaled window (flow precision is relative to the circle, the cost is not).
        scale = 1.0
        if c.roi_work_radius > 0 and radius > c.roi_work_radius / _MIN_RESAMPLE:
            scale = c.roi_work_radius / radius
        bw, bh = max(1, x1 - x0), max(1, y1 - y0)
        ww, wh = max(8, int(round(bw * scale))), max(8, int(round(bh * scale)))
        if max(ww, wh) < _DIS_MIN_SIDE:  # a circle far larger than the frame (alpha ~ 0)
            ww, wh = max(ww, _DIS_MIN_SIDE), max(wh, _DIS_MIN_SIDE)
        sx, sy = ww / bw, wh / bh
        s = math.sqrt(sx * sy)
        blobs = BlobExtractor(BlobParams(
            threshold=c.threshold * s, min_area=max(2, int(round(c.min_area * s * s))),
            floor=0.25 * c.threshold * s, measure=c.measure, peak_fraction=c.peak_fraction,
            peak_cone_deg=c.peak_cone_deg, **self._blob_opts))
        max_v = None
        frame_dt = self._frame_interval()
        if c.max_sender_speed > 0:
            px_per_m = d / (c.alpha * c.r_c)
            max_v = c.max_sender_speed * px_per_m * frame_dt * s
        return _Lock(track_id=track_id, box=(x0, y0, x1, y1), centre=np.asarray(centre, float),
                     work_size=(ww, wh), sx=sx, sy=sy, blobs=blobs, max_v=max_v,
                     d=d, radius=radius, unit=lvu_magnitude(d, c.lvu_per_d),
                     detector=ShiftDetector(replace(self._shift_params,
                                                    angle_window=c.session_angle_window,
                                                    min_rho=max(self._shift_params.min_rho,
                                                                c.min_stroke * d))),
                     pos=np.zeros(2), min_n=int(min_n_full * sx * sy),
                     gate=ChangeGate(lag=c.gate_lag, k=c.roi_gate_k,
                                     noise=self._window_noise(s)),
                     tool=ToolTracker() if c.tool_track != "off" else None,
                     rate=self._duration_prior[0], slow_ends=self._duration_prior[1],
                     clock_prior=self._duration_prior, frame_dt=frame_dt)

    def _frame_interval(self) -> float:
        """Median time between buffered frames (s); 1/30 if unknown."""
        ts = [f[1] for f in self._buffer]
        if len(ts) < 3:
            return 1.0 / 30.0
        dt = float(np.median(np.diff(ts)))
        return dt if dt > 0 else 1.0 / 30.0

    def _replay(self, lock: _Lock, frames: list[tuple[int, float, np.ndarray]]
                ) -> CrossFit | None:
        """Run the ROI measurement over buffered frames; the cross it finds, if any."""
        strokes: list[Stroke] = []
        x0, y0, x1, y1 = lock.box
        for index, t, g in frames:
            s = self._window_step(lock, g[y0:y1, x0:x1], t, index)[1]
            if s is not None:
                strokes += self._split_corner(s)
        s = lock.detector.flush()
        if s is not None:
            strokes += self._split_corner(s)
        relaxed = self._replay_params
        # Down to as few strokes as the search accepts (its first ones missed).
        fewest = 7 - (relaxed.max_missing_first if relaxed.allow_missing_first else 0)
        for k in range(len(strokes), fewest - 1, -1):
            fit = match_cross(strokes[:k], relaxed)
            if fit is not None:
                return fit
        log.debug("replay found no cross in %d strokes: %s", len(strokes),
                  ", ".join(f"{s.frame_start}-{s.frame_end} ({s.dx:.1f}, {s.dy:.1f})"
                            for s in strokes))
        return None

    def _window_step(self, lock: _Lock, crop: np.ndarray, t: float, index: int
                     ) -> tuple[np.ndarray, Stroke | None]:
        """Measure one window frame into ``lock``: the sender's flow, and the stroke it
        ended, if any (the same for a replay, a probe and a session)."""
        invalid = self._invalid_between(lock.box, lock.work_size, index, lock.prev_index)
        lock.prev_index = index
        v = self._roi_motion(lock, crop, invalid=invalid)
        lim = self.cfg.roi_position_limit * lock.radius
        if lim > 0:
            nx, ny = lock.pos[0] + v[0], lock.pos[1] + v[1]
            if nx * nx + ny * ny > lim * lim and (v[0] * lock.pos[0] + v[1] * lock.pos[1]) > 0:
                # The sender never leaves its circle: flow that would carry it out of the
                # window is a passer-by's (the window took its blob while the sender
                # dwelt: bench M08 at 2 m, 2 lanes, integrated 210 px away in 150 frames).
                v = np.zeros(2)
        lock.pos += v
        if lock.anchors is not None:
            self._note_anchor(lock, index)
        return v, lock.detector.update(v[0], v[1], lock.pos[0], lock.pos[1], t, index)

    @staticmethod
    def _note_anchor(lock: _Lock, index: int) -> None:
        """Record where the sender was seen on this frame against its integrated position
        (the tool's corners, else its blob's centre)."""
        tool = lock.tool
        if tool is not None and tool.points is not None and len(tool.points):
            xy = np.median(tool.points.reshape(-1, 2), axis=0) + lock.box[:2]
            from_tool = True
        elif lock.blob_xy is not None:
            xy, from_tool = np.asarray(lock.blob_xy), False
        else:
            return
        dx, dy = xy - lock.centre - lock.pos
        lock.anchors.append((index, float(dx), float(dy), from_tool))

    @staticmethod
    def _anchor(lock: _Lock, fit: CrossFit) -> np.ndarray | None:
        """The offset (px) from ``lock``'s assumed frame to the frame's own, from where the
        sender was seen while it drew the cross ``fit``: the median over the frames its
        tool's corners read (at least three), else over those its blob did; None if
        neither.

        A window opened on a guess of where a sender is integrates the sender's motion
        from an assumed start; the cross fitted in it is then where the guess put it,
        not where it is."""
        if not lock.anchors:
            return None
        rows = [a for a in lock.anchors if fit.frame_start <= a[0] <= fit.frame_end]
        tool = [a for a in rows if a[3]]
        use = tool if len(tool) >= 3 else [a for a in rows if not a[3]]
        if len(use) < 3:
            return None
        return np.array([float(np.median([a[1] for a in use])),
                         float(np.median([a[2] for a in use]))])

    def _drop_intruders(self, mag: np.ndarray, gate: np.ndarray, max_v: float
                        ) -> tuple[np.ndarray, bool]:
        """``gate`` without the pixels near flow faster than a sender (a passer-by and the
        rim DIS smears around it, which reads slower than the passer-by), and whether a
        passer-by is there (at least ``intruder_min_px`` such pixels); ``mag`` is the flow's
        magnitude."""
        fast = cv2.bitwise_and((mag >= max_v).view(np.uint8), gate)
        if not cv2.countNonZero(fast):
            return gate, False
        # A passer-by is a region; isolated fast specks are noise (dim light, at 5 m).
        fast = cv2.morphologyEx(fast, cv2.MORPH_OPEN, self._speck_kernel)
        n_fast = cv2.countNonZero(fast)
        if not n_fast:
            return gate, False
        near = cv2.dilate(fast, self._intruder_kernel)
        return (cv2.bitwise_and(gate, cv2.bitwise_xor(near, 1)),
                n_fast >= self.cfg.intruder_min_px)

    def _roi_motion(self, lock: _Lock, crop: np.ndarray, measure: bool = True,
                    invalid: np.ndarray | None = None) -> np.ndarray:
        """Mean flow (full-resolution px/frame) of the sender's blob in the window, or zero.

        ``crop`` is the window of a grey frame (``lock.box``), at full resolution;
        ``invalid`` (working resolution, 0/1) the pixels whose flow is no one's motion.
        """
        x0, y0 = lock.box[0], lock.box[1]
        lock.blob_xy = None
        if lock.tool is not None:  # the tool's corners are tracked at full resolution
            if lock.full_cur is None:
                lock.full_cur = np.empty_like(crop)
            else:  # two buffers, swapped: no allocation per frame
                if lock.full_prev is None:
                    lock.full_prev = np.empty_like(crop)
                lock.full_prev, lock.full_cur = lock.full_cur, lock.full_prev
            np.copyto(lock.full_cur, crop)
        if lock.sx != 1.0 or lock.sy != 1.0:
            crop = cv2.resize(crop, lock.work_size, interpolation=cv2.INTER_AREA)
        if self.cfg.pre_blur > 0:
            crop = cv2.GaussianBlur(crop, (0, 0), self.cfg.pre_blur)
        elif crop.base is not None:
            crop = crop.copy()  # a view of the caller's frame must not be kept
        gate = lock.gate.update(crop)
        prev, lock.prev = lock.prev, crop
        if prev is not None and np.array_equal(prev, crop):
            # A window identical to the last one to the last pixel is no live camera's (its
            # sensor noise changes every frame): the stream froze, repeating its last frame.
            # Nothing was seen to move (the flow of two identical images is ~1e-5 px, not
            # zero), so the session's lost timeout runs.
            if lock.frozen_from is None:
                lock.frozen_from = lock.prev_index
            return np.zeros(2)
        lock.frozen_from = None
        if not measure or prev is None or gate is None:
            if lock.tool is not None:
                lock.tool.points = None  # not followed over this frame
            return np.zeros(2)
        may_seed = True
        if (self.cfg.tool_track == "always" and lock.tool is not None
                and lock.tool.points is not None and lock.full_prev is not None):
            # The corners' reading replaces the blob's whenever they agree: the dense flow
            # (most of the window's time) is computed only when they do not.
            assert lock.full_cur is not None
            tv, may_seed = self._tool_reading(lock, lock.full_prev, lock.full_cur, invalid)
            if tv is not None:
                self._flow_vis = None
                if self._annotating:  # drawn only: its own flow engine, the reading's untouched
                    flow = self._vis_flow.compute(prev, crop)
                    self._flow_vis = flow
                    lock.blobs.extract(flow, gate, lock.max_v, flow_planes(flow))
                return tv
        flow = self._roi_flow.compute(prev, crop)
        self._flow_vis = flow
        planes = flow_planes(flow)
        intruded = False
        if invalid is not None:
            gate = cv2.bitwise_and(gate, cv2.bitwise_xor(invalid, 1))
        if lock.max_v is not None and self._intruder_kernel is not None:
            gate, intruded = self._drop_intruders(planes[2], gate, lock.max_v)
            if intruded and lock.prev_index is not None:
                lock.intruded_index = lock.prev_index
        blobs = [b for b in lock.blobs.extract(flow, gate, lock.max_v, planes)
                 if b.n >= lock.min_n]
        best = None
        if blobs:
            ex = (lock.centre[0] - x0 + lock.pos[0]) * lock.sx
            ey = (lock.centre[1] - y0 + lock.pos[1]) * lock.sy
            best = min(blobs, key=lambda b: (b.cx - ex) ** 2 + (b.cy - ey) ** 2)
            lock.blob_xy = (x0 + best.cx / lock.sx, y0 + best.cy / lock.sy)
        if best is None:
            v = np.zeros(2)
        elif intruded and self.cfg.intruder_measure == "median":
            # A passer-by's flow that survived the cap and the margin sits in the blob's
            # fastest pixels, which "peak" would measure: the median of its pixels resists it.
            med = np.median(flow[lock.blobs.last_labels == best.label], axis=0)
            v = np.array([float(med[0]) / lock.sx, float(med[1]) / lock.sy])
        else:
            v = np.array([best.vx / lock.sx, best.vy / lock.sy])
        if lock.tool is not None and lock.full_prev is not None:
            assert lock.full_cur is not None
            tv = self._tool_motion(lock, lock.full_prev, lock.full_cur, best, planes[2],
                                   intruded, invalid, v) if may_seed else None
            if tv is not None:
                return tv
        return v

    def _tool_reading(self, lock: _Lock, prev: np.ndarray, cur: np.ndarray,
                      invalid: np.ndarray | None) -> tuple[np.ndarray | None, bool]:
        """The tool's corners' motion (full-resolution px/frame) from ``prev`` to ``cur``,
        or None with the corners dropped; and whether they may be seeded again on this
        frame (not when they sat on painted pixels or read faster than a sender: what
        spoilt them is still there)."""
        tool = lock.tool
        assert tool is not None
        if self._tool_painted(lock, invalid):
            return None, False
        v = tool.track(prev, cur)
        if v is None:
            return None, True
        if self._tool_too_fast(lock, v):
            return None, False
        return v, True

    @staticmethod
    def _tool_painted(lock: _Lock, invalid: np.ndarray | None) -> bool:
        """Whether the corners sit on pixels the caller painted (the hybrid decoder's LED):
        the tool's texture is no longer its own there, so they are dropped."""
        tool = lock.tool
        assert tool is not None
        if invalid is None or tool.points is None or not tool.on_mask(invalid, lock.sx, lock.sy):
            return False
        tool.points = None
        return True

    @staticmethod
    def _tool_too_fast(lock: _Lock, v: np.ndarray) -> bool:
        """Whether the corners' reading ``v`` is faster than a sender (they followed a
        passer-by): then they are dropped."""
        if lock.max_v is None or math.hypot(v[0] * lock.sx, v[1] * lock.sy) <= lock.max_v:
            return False
        assert lock.tool is not None
        lock.tool.points = None
        return True

    def _tool_motion(self, lock: _Lock, prev: np.ndarray, cur: np.ndarray,
                     best: Blob | None, mag: np.ndarray, intruded: bool,
                     invalid: np.ndarray | None, v_blob: np.ndarray) -> np.ndarray | None:
        """The sender's motion (full-resolution px/frame) from the corners on its tool, or
        None (the blob's reading ``v_blob`` stands).

        ``prev`` and ``cur`` are the window at full resolution, where the tool is largest.
        Corners are seeded on the fastest pixels of the sender's blob (the tool and
        wrist, which move rigidly with the TCP) while it moves and no passer-by is in the
        window, and only those that move as the blob does on that frame are kept. They
        are tracked (Lucas-Kanade) on every frame with ``tool_track`` "always"; with
        "passers_by" only while a passer-by is in the window: on a clear frame they are
        then moved by the blob's reading, and seeded afresh every ``tool_reseed_frames``
        frames the blob moves.
        """
        tool = lock.tool
        assert tool is not None
        c = self.cfg
        if self._tool_painted(lock, invalid):
            return None
        track = intruded or c.tool_track == "always"
        v = tool.track(prev, cur) if track else None
        if not track and tool.points is not None:
            tool.shift(v_blob)
        due = tool.points is None or (not track and tool.age >= c.tool_reseed_frames)
        if best is not None and not intruded and due:
            bv = (float(v_blob[0]), float(v_blob[1]))
            labels = lock.blobs.last_labels
            if labels is not None and math.hypot(*bv) >= c.tool_seed_speed * lock.radius:
                own = labels == best.label
                top = float(np.percentile(mag[own], 90))
                seed = (own & (mag >= c.peak_fraction * top)).view(np.uint8)
                if seed.shape != prev.shape:  # the blob is at the working resolution
                    seed = cv2.resize(seed, prev.shape[::-1], interpolation=cv2.INTER_NEAREST)
                old = tool.points
                if tool.seed(prev, seed):
                    got = tool.track(prev, cur, expect=bv)
                    if track:
                        v = got
                    elif got is None:
                        tool.points = old  # keep the moved ones
        if not track or v is None or self._tool_too_fast(lock, v):
            return None
        return v

    # -- locked mode --------------------------------------------------------------------

    def _session_step(self, crop: np.ndarray, t: float, index: int,
                      events: list[LVUEvent]) -> None:
        """One frame of the open session; a tentative one's events go through ``_settle``."""
        lock = self._lock
        assert lock is not None
        if not lock.tentative:
            self._locked_step(crop, t, index, events)
            return
        out: list[LVUEvent] = []
        self._locked_step(crop, t, index, out)
        self._settle(lock, out, events)

    def _locked_step(self, crop: np.ndarray, t: float, index: int,
                     events: list[LVUEvent]) -> None:
        lock = self._lock
        assert lock is not None
        self.frames_roi += 1
        v, stroke = self._window_step(lock, crop, t, index)
        if v[0] or v[1]:
            lock.last_motion_t = t
        if stroke is not None and lock.frozen_from is not None \
                and lock.frozen_from <= stroke.frame_end + 2 and lock.phase == "symbols":
            # The stream froze while the tool moved: the stroke's end is where the video
            # stopped, not the sender; what it carried is unknown.
            self._flush_watch(events)
            self._flush_piece(events)
            events.append(Gap(f"the video froze at frame {lock.frozen_from} during a stroke: "
                              "symbols may be missing", t_start=stroke.t_start, t_end=t,
                              frame_start=stroke.frame_start, frame_end=index, channel=CHANNEL))
        elif stroke is not None:
            lock.last_motion_t = t
            self._on_stroke(stroke, events)
        if self._lock is not None and t - self._lock.last_motion_t > self.cfg.lost_timeout:
            self._flush_watch(events)
            self._flush_piece(events)
            events.append(SignalLost("sender stopped moving or left the view", t=t,
                                     frame=index, channel=CHANNEL))
            self._remember(self._lock, t, index)
            self._release()

    def _on_stroke(self, s: Stroke, events: list[LVUEvent]) -> None:
        """Read one window stroke; among the symbols, watch for a closing cross after junk.

        A lead-out misread (at 5 m the integrated position drifts by a good part of R) is
        junk, the phase stays "symbols", and the closing cross's seven short straight
        strokes are read as 1-LVU arcs: the message gets seven symbols too many and the
        session never ends (bench, two lanes: 3 of 130 messages). So after a junk stroke
        the following strokes are also matched against the closing cross, their events
        held while they still run like its first strokes; a whole (or partial) cross of the
        session's size closes the session and drops the symbols they were read as. A
        lead-out a passer-by's flow bent may be read as an arc instead: an arc that ran
        inwards like the lead-out (``_like_lead_out``) starts the watch too, its own symbol
        held and dropped with the others.
        """
        lock = self._lock
        assert lock is not None
        if not self.cfg.closing_watch or lock.phase != "symbols":
            self._read_stroke(s, events)
            return
        if lock.watch is None:
            junk = lock.junk
            r = np.hypot(s.points[:, 0], s.points[:, 1]) / lock.radius
            had_marks = bool(lock.marks)
            read: list[LVUEvent] = []
            self._read_stroke(s, read)
            if self._lock is not lock or lock.phase != "symbols":
                events.extend(read)
            elif lock.junk > junk:
                # The junk's gap, if any, waits for the verdict too: a lead-out hides no
                # symbol.
                events.extend(e for e in read if not isinstance(e, Gap))
                lock.watch = []
                lock.watch_events = [e for e in read if isinstance(e, Gap)]
                lock.watch_mark = len(self._trace)
            elif not (had_marks and (lock.piece is s or self._trace
                                     and self._trace[-1]["kind"] == "arc")):
                # Not read as an arc (or held back as a piece of one, ``_on_arc``).
                events.extend(read)
            elif self._like_lead_out(r) and any(isinstance(e, Symbol) for e in read):
                # Read as an arc, but it ran inwards like the lead-out (one whose path
                # drifted, curved by a passer-by's flow): its symbol waits for the verdict.
                self._hold(lock, s, read, events, [])
                lock.watch_lead_out = s
            elif (self.cfg.closing_watch_always
                  and self._cross_prefix(lock, first := self._split_corner(s))):
                # Straight, d long, along one of the cross's directions: the closing cross
                # may have begun unseen (its lead-out read as an arc that ended on the
                # circle): this stroke's symbol waits for the verdict.
                self._hold(lock, s, read, events, first)
            else:
                events.extend(read)
            return
        pieces = lock.watch + self._split_corner(s)
        fit = self._closing_fit(lock, pieces)
        if fit is not None:
            dropped = sum(isinstance(e, Symbol) for e in lock.watch_events)
            log.info("the junk stroke before frame %d was the lead-out: %d strokes read as "
                     "%d symbols since are the closing cross", pieces[0].frame_start,
                     len(pieces), dropped)
            kept = [e for e in lock.watch_events if not isinstance(e, (Symbol, Gap))]
            lead_out, lock.watch_lead_out = lock.watch_lead_out, None
            lock.watch, lock.watch_events = None, []
            events.extend(kept)
            del self._trace[lock.watch_mark:]  # what the strokes were first read as
            if lead_out is not None:
                self._record("lead_out", lead_out)
            for piece in pieces:
                self._record("cross", piece)
            self._close(lock, fit, s, events)
            return
        if not self._cross_prefix(lock, pieces):
            self._flush_watch(events)
            if lock.junk > self.cfg.max_junk:  # junk read while watching (see _junk)
                events.append(SignalLost("lock released: stroke is neither an arc nor the "
                                         "lead-out", t=s.t_end, frame=s.frame_end,
                                         channel=CHANNEL))
                self._remember(lock, s.t_end, s.frame_end)
                self._release()
                return
            self._read_stroke(s, events)
            return
        lock.watch = pieces
        self._read_stroke(s, lock.watch_events)
        if self._lock is not lock or lock.phase != "symbols":
            # The session ended (too much junk) or left the symbols (a lead-out after all).
            events.extend(lock.watch_events)
            lock.watch, lock.watch_events, lock.watch_lead_out = None, [], None

    def _hold(self, lock: _Lock, s: Stroke, read: list[LVUEvent], events: list[LVUEvent],
              pieces: list[Stroke]) -> None:
        """Start the closing watch on ``s``, just read as an arc: its own symbol is held
        (dropped if the closing cross follows), the rest of ``read`` goes out."""
        own = [e for e in read if isinstance(e, Symbol) and e.t_start >= s.t_start - 1e-6]
        events.extend(e for e in read if e not in own)
        lock.watch, lock.watch_events = pieces, own
        lock.watch_mark = len(self._trace) - 1

    def _like_lead_out(self, r: np.ndarray) -> bool:
        """Whether an arc whose radii were ``r`` (in R) ran from the circle inwards like the
        lead-out: the closing cross may follow."""
        c = self.cfg
        return bool(c.lead_out_watch_radius > 0 and r[-1] < c.lead_out_watch_radius
                    and r[0] - r[-1] >= 0.15)

    def _split_corner(self, s: Stroke) -> list[Stroke]:
        """``s`` cut at its corner if it is two of the cross's strokes (see
        :func:`~vbc_mbc.shifts.split_corner`)."""
        return split_corner(s, self._shift_params.rho_step,
                            min_piece_straightness=self.cfg.corner_piece_straightness)

    def _cross_prefix(self, lock: _Lock, pieces: list[Stroke]) -> bool:
        """Whether ``pieces`` run like the closing cross's first strokes (its first
        ``max_missing_first`` may be missing): straight, each along its stroke's
        direction, about the session's d long."""
        p = self._closing_params
        if len(pieces) > 7:
            return False
        cos_tol = math.cos(math.radians(p.angle_tolerance_deg))
        lo, hi = (1.0 - p.length_tolerance) * lock.d, (1.0 + p.length_tolerance) * lock.d
        for off in range(0, min(p.max_missing_first, 7 - len(pieces)) + 1):
            if all(st.chord > 0 and st.straightness >= p.min_straightness
                   and lo <= st.chord <= hi
                   and (st.dx * ex + st.dy * ey) / st.chord >= cos_tol
                   for st, (ex, ey) in zip(pieces, CROSS_DIRECTIONS[off:], strict=False)):
                return True
        return False

    def _cross_drawn(self, lock: _Lock) -> bool:
        """Whether the last strokes of the closing phase run like a cross's first strokes
        (``_cross_prefix``): a cross is being drawn.

        The closing phase gives up after ``7 + max_junk`` strokes that end in no cross, but
        never in the middle of one: a lead-out misread among the symbols (the stroke right
        after a hole in the video, its start unseen, ran inwards) puts the rest of the
        message there, and giving up on the closing cross's first stroke left its other six
        to the search, which took them for an opening cross and read the next session's
        opening cross inside that wrong session (seed-12 key of the hole fault test)."""
        return any(self._cross_prefix(lock, lock.closing[-k:]) for k in range(1, 7))

    def _closing_fit(self, lock: _Lock, strokes: list[Stroke]) -> CrossFit | None:
        """The closing cross ``strokes`` end in (whole, else partial), of the session's size."""
        c = self.cfg
        fit = match_cross(strokes, self._closing_params)
        if fit is None and c.partial_cross_min_strokes:
            # After the lead-out nothing but the closing cross may come: one whose up or
            # right stroke a passer-by hid (M12 at 4 m, 2 lanes: the up stroke) still ends
            # the session if enough of it is there.
            fit = match_partial_cross(strokes, self._closing_params,
                                      c.partial_cross_min_strokes, c.partial_cross_extras)
        if fit is not None and abs(fit.d / lock.d - 1.0) > 0.5:
            fit = None
        return fit

    def _close(self, lock: _Lock, fit: CrossFit, s: Stroke, events: list[LVUEvent]) -> None:
        """End the session on its closing cross ``fit`` (whose last stroke is ``s``)."""
        events.append(Toggle(t=s.t_end, frame=s.frame_end, channel=CHANNEL, info={
            "roi_centre_px": (float(lock.centre[0]), float(lock.centre[1])),
            "roi_radius_px": float(lock.radius), "lvu_px": float(lock.unit),
            "d_px": float(fit.d), "cross_residual": fit.residual, "opens": False}))
        self._release()

    def _read_stroke(self, s: Stroke, events: list[LVUEvent]) -> None:
        lock = self._lock
        assert lock is not None
        c = self.cfg
        tol = c.arc_tolerance
        pieced = 0  # the points of a lead-in's first piece, joined with this stroke
        if lock.phase == "lead_in" and lock.lead_in_part is not None:
            part, lock.lead_in_part = lock.lead_in_part, None
            runs_on = s.straightness > 0.8 and _outward(s)
            if not runs_on and self._lead_in_by_clock(lock, part):
                # It took as long as the whole lead-in and what follows does not go on
                # outwards: the flow under-read the lead-in (a passer-by right behind the
                # tool), and the sender is on the circle where it points.
                s = replace(s, points=s.points + self._to_circle(lock, part))
                self._record("lead_in", part)
                lock.phase = "symbols"
            else:
                pieced = len(part.points) - 1
                s = concat_strokes(part, s, self._shift_params.rho_step)
        r = np.hypot(s.points[:, 0], s.points[:, 1]) / lock.radius
        r0, r1 = float(r[0]), float(r[-1])
        if lock.phase == "lead_in":
            outward = _outward(s)
            if (r1 < 1.0 - tol and r1 > r0 + 0.1 and s.straightness > 0.8 and outward
                    and lock.lead_in_pieces < 2):
                # Straight out from the centre but short of the circle: a false stop cut
                # the lead-in (the sender hidden for a moment); the next stroke goes on.
                lock.lead_in_pieces += 1
                lock.lead_in_part = s
                log.info("lead-in stopped short of the circle (%.2f R): waiting for the rest",
                         r1)
                return
            if r1 < 0.5 and not outward and lock.lead_in_jitter < 2:
                # Still at the cross's centre and not on the way out: a passer-by's blob
                # taken for a frame or two before the lead-in (bench M11 at 2 m, 2 lanes:
                # 3 px left, then the lead-in was read as the first symbol).
                lock.lead_in_jitter += 1
                self._record("junk", s)
                log.info("stroke at frame %d before the lead-in stays at the centre: "
                         "ignored", s.frame_end)
                return
            lock.phase = "symbols"
            if abs(r1 - 1.0) > tol:
                self._junk(s, events, "lead-in does not reach the circle",
                           travel=lock.radius / lock.unit)
                return
            k = lead_in_corner(s.points, c.lead_in_min_arc * lock.unit,
                               self._shift_params.rho_step)
            if pieced and c.lead_in_ray_tolerance > 0:
                k = ray_corner(s.points, pieced, c.lead_in_ray_tolerance * lock.radius,
                               c.lead_in_min_arc * lock.unit, self._shift_params.rho_step)
            if k is None:
                if c.calibrate_with_lead_in and not lock.lead_in_pieces:
                    self._calibrate(lock, s)
                if not lock.lead_in_pieces:  # whole: a stroke of known length and time
                    scale = self._calibrate_clock(lock, [s], lead_in=True)
                    if scale is not None and not (c.clock_min_scale <= scale
                                                  <= c.clock_max_scale):
                        self._record("lead_in", s)
                        self._refuse_timing(s, scale, events, lock=lock)
                        return
                self._snap(lock)
                self._record("lead_in", s)
                return
            # No stop showed at the circle: the radial part is the lead-in, the rest the
            # first arc. A merged stroke is not r_c long, so it never calibrates.
            lead_in, arc = split_stroke(s, k, self._shift_params.rho_step)
            log.info("lead-in ran into the first arc (no stop at the circle): split at "
                     "frame %d, %.1f px radial + %.1f px arc", lead_in.frame_end,
                     lead_in.rho, arc.rho)
            if pieced and c.lead_in_ray_tolerance > 0:
                # The corner is on the circle whatever the flow read of the lead-in.
                arc = replace(arc, points=arc.points + self._to_circle(lock, lead_in))
            self._record("lead_in", lead_in)
            self._on_stroke(arc, events)
            return
        if lock.phase == "symbols":
            inward = r1 < c.lead_out_radius and r0 >= c.lead_out_radius
            # The lead-out is straight; an arc of 3 LVU or more is visibly curved (chord /
            # path <= 0.91), so a curved stroke that drifted inwards is still an arc. And no
            # session ends before its first symbol: then it is an arc however straight.
            first = not lock.marks
            curved = s.straightness < c.arc_max_straightness
            if (inward and (curved or first)
                    and (anchored := self._reanchor(lock, s, 0.75)) is not None):
                self._on_arc(anchored, events)
                return
            if inward and not first:
                if self._is_lead_out(lock, s):
                    # The last arc that ran into the lead-out first (it joins a held piece,
                    # or with it is a Gap: a piece flushed before it would be a sure 1),
                    # then a piece nothing joined.
                    s = self._last_arc_of(lock, s, events)
                    self._flush_piece(events, s.t_start)
                    lock.phase = "closing"
                    self._record("lead_out", s)
                    return
                if (s.straightness < _INWARD_ARC_STRAIGHTNESS
                        and (anchored := self._reanchor(lock, s)) is not None):
                    # Not the lead-out, yet on a circle of R: an arc the integrated position
                    # drifted off inwards (M02's last 3 LVU at 4 m dim under the masked LED
                    # ran from 1.0 to 0.53 R, straightness 0.94, and was dropped as junk).
                    self._on_arc(anchored, events)
                    return
            elif float(np.max(np.abs(r - 1.0))) <= tol:
                self._snap(lock)
                self._on_arc(s, events)
                return
            elif (anchored := self._reanchor(lock, s)) is not None:
                self._on_arc(anchored, events)
                return
            if (not inward and curved and c.arc_fit_rms > 0
                    and (anchored := self._reanchor(lock, s, 0.75, c.arc_fit_rms)) is not None):
                # M02's 8-LVU arc at 5 m in dim light (hybrid) read 11-23 % long, its path
                # off the circle by more than 0.1 R, and was dropped as junk: a curved
                # stroke is an arc misread, a symbol the parser may still correct.
                self._on_arc(anchored, events)
                return
            # The sender is still on the circle: one misread stroke must not throw every
            # following one off it.
            self._snap(lock)
            if self._rescue(lock, s, events):
                return
            self._junk(s, events, "stroke is neither an arc nor the lead-out")
            return
        for piece in self._split_corner(s):
            lock.closing.append(piece)
            self._record("cross", piece)
        fit = self._closing_fit(lock, lock.closing)
        if fit is not None:
            self._close(lock, fit, s, events)
        elif len(lock.closing) >= 7 + c.max_junk and not self._cross_drawn(lock):
            events.append(SignalLost("closing ToggleCommunications not recognised",
                                     t=s.t_end, frame=s.frame_end, channel=CHANNEL))
            self._release()

    def _lead_in_by_clock(self, lock: _Lock, part: Stroke) -> bool:
        """Whether ``part``, a lead-in that stopped short of the circle, lasted as long as
        the whole lead-in (``lead_in_clock`` of its R / LVU on the session's clock)."""
        tol = self.cfg.lead_in_clock
        if tol <= 0:
            return False
        want = lock.radius / lock.unit
        got = self._clock_reading(lock, part)
        if abs(got / want - 1.0) > tol:
            return False
        log.info("lead-in stopped at %.2f R after %.2f s, %.2f LVU on the clock: the whole "
                 "lead-in", float(np.hypot(*part.stop)) / lock.radius, part.t_end - part.t_start,
                 got)
        return True

    @staticmethod
    def _to_circle(lock: _Lock, part: Stroke) -> np.ndarray:
        """The shift that puts ``part``'s end on the circle where it points, applied to the
        integrated position (returned)."""
        end = np.asarray(part.stop, float)
        n = float(np.hypot(*end))
        u = end / n if n > 0 else np.array([1.0, 0.0])
        off = lock.radius * u - end
        lock.pos += off
        return off

    def _reanchor(self, lock: _Lock, s: Stroke, limit: float = 0.5,
                  max_rms: float = 0.1) -> Stroke | None:
        """``s`` about the centre of the circle of radius R it lies on (RMS within
        ``max_rms`` R), if that centre is within ``limit`` R of the assumed one (None
        otherwise); the positions are then re-anchored on it (the sender is on that
        circle), and the arc's angle is read about that centre.

        The integrated position drifts (the lead-in's direction misread in noise, flow
        lost for a few frames), and then an arc leaves the assumed circle. A visibly curved
        stroke is an arc even further off (0.75 R; measured: a 3-LVU arc at 1 m whose
        circle was 0.54 R off read as the lead-out).
        """
        centre = fit_circle(s.points, lock.radius, max_rms)
        if centre is None or float(np.hypot(*centre)) > limit * lock.radius:
            return None
        log.info("arc at frame %d re-anchored: the circle's centre was off by (%.1f, %.1f) px",
                 s.frame_start, centre[0], centre[1])
        lock.pos -= centre
        self._snap(lock)
        return replace(s, points=s.points - centre)

    def _is_lead_out(self, lock: _Lock, s: Stroke) -> bool:
        """Whether ``s`` (ending inside ``lead_out_radius``) is the lead-out, straight from
        the circle to the cross's top tip (0, -d): it ends near that tip and covers most of
        the way there (measured: 0.72 of it at 4 m in dim light with the LED masked). A bit
        of an arc that a passer-by bent inwards is not."""
        top = np.array([0.0, -lock.d])
        way = float(np.hypot(*(s.start - top)))
        return (s.rho >= 0.6 * way
                and float(np.hypot(*(s.stop - top))) <= 0.6 * lock.radius)

    def _last_arc_of(self, lock: _Lock, s: Stroke, events: list[LVUEvent]) -> Stroke:
        """The lead-out ``s`` without the last arc that ran into it (no stop showed
        between them), that arc read as a symbol; ``s`` itself if it is a lead-out alone.

        A lead-out runs about as far as the way from its start to the cross's top tip; one
        that ran further by ``lead_in_min_arc`` LVU starts with an arc (M02's last 3 LVU at
        5 m dim: the arc and the lead-out one 2.4 s stroke, and the message lost its last
        symbol).
        """
        c = self.cfg
        if not c.lead_out_split:
            return s
        tip = np.array([0.0, -lock.d])
        min_arc = c.lead_in_min_arc * lock.unit
        if s.rho < float(np.hypot(*(s.start - tip))) + min_arc:
            return s
        k = lead_out_corner(s.points, min_arc, self._shift_params.rho_step)
        if k is None:
            return s
        arc, rest = split_stroke(s, k, self._shift_params.rho_step)
        log.info("the last arc ran into the lead-out (no stop before it): split at frame %d, "
                 "%.1f px arc + %.1f px lead-out", arc.frame_end, arc.rho, rest.rho)
        self._on_arc(arc, events)
        self._flush_piece(events, rest.t_start)
        return rest

    def _on_arc(self, s: Stroke, events: list[LVUEvent]) -> None:
        """An arc is a Symbol: its LVU (``_emit_arc``) rounded, with a soft confidence.

        The sender reverses at every symbol, so two arcs running the same way round the
        circle, one after the other, are never two symbols: they are one symbol that a
        false stop cut (the LED's flicker masked, a passer-by hiding the tool), joined
        when the second follows the first closely in time and place (``_joined``), else
        a Gap (``_runs_on``). So an arc that may be such a piece is held back until the
        next stroke tells (``_arc_or_piece``).
        """
        lock = self._lock
        assert lock is not None
        joined = self._joined(lock, s)
        if joined is not None:
            log.info("arc at frame %d joined with the piece before it (%.2f LVU): "
                     "both run the same way round", s.frame_start,
                     (joined.rho - s.rho) / lock.unit)
            rescued = lock.piece_raw is not None  # its flow was spoilt: read by the clock
            raw = self._clock_reading(lock, joined) if rescued else None
            conf = lock.piece_confidence if rescued else 1.0
            lock.piece = None
            self._arc_or_piece(lock, joined, events, raw, conf)
            return
        if self._runs_on(lock, s, events):
            return
        self._flush_piece(events, s.t_start)  # a symbol of its own
        self._arc_or_piece(lock, s, events)

    def _arc_or_piece(self, lock: _Lock, s: Stroke, events: list[LVUEvent],
                      raw: float | None = None, max_confidence: float = 1.0) -> None:
        """Emit arc ``s`` (``raw``, ``max_confidence``: see ``_emit_arc``), or hold it back
        as a piece when it may be part of a longer arc: shorter than ``piece_lvu``, or a 1
        read below ``piece_doubt_lvu`` (which the parser would take as a sure 1)."""
        c = self.cfg
        reading = raw if raw is not None else self._mixed_reading(lock, s)
        if s.rho < c.piece_lvu * lock.unit or reading < c.piece_doubt_lvu:
            lock.piece, lock.piece_raw, lock.piece_confidence = s, raw, max_confidence
            return
        self._emit_arc(s, events, raw=raw, max_confidence=max_confidence)

    def _joined(self, lock: _Lock, s: Stroke) -> Stroke | None:
        """The held piece and ``s`` as one stroke if they are one symbol a false stop cut,
        else None (the piece stays held): they run the same way round, ``s`` starts within
        ``piece_gap`` s of the piece's end, and where the piece stopped, moved on by what
        the sender covers in that time, within ``piece_jump_lvu``."""
        piece = lock.piece
        c = self.cfg
        sense = _sense(s)
        pause = s.t_start - piece.t_end if piece is not None else 0.0
        if piece is None or not _sense(piece) == sense != 0 or pause > c.piece_gap:
            return None
        a, b = piece.stop, s.start
        turn = sense * math.atan2(float(a[0] * b[1] - a[1] * b[0]), float(a @ b))
        moved = turn * lock.radius / lock.unit  # LVU along the circle, the piece's way
        unseen = max(pause, 0.0) / lock.rate if lock.rate > 0 else 0.0
        if not -c.piece_jump_lvu <= moved <= unseen + c.piece_jump_lvu:
            log.info("arc at frame %d runs the piece's way but starts %.2f LVU on from it "
                     "(at most %.2f unseen): not joined", s.frame_start, moved, unseen)
            return None
        return concat_strokes(piece, s, self._shift_params.rho_step)

    def _runs_on(self, lock: _Lock, s: Stroke, events: list[LVUEvent]) -> bool:
        """Whether arc ``s`` runs the same way round as the arc before it (the held piece,
        else the last symbol) with no join (``_joined``): then both are one arc cut where
        a stretch nobody saw may hide anything (a reversal too), and never two symbols: a
        Gap over both (the held piece is dropped; a tentative session counts it as junk,
        the evidence that drops it)."""
        sense = _sense(s)
        before = _sense(lock.piece) if lock.piece is not None else lock.sense
        if sense == 0 or sense != before:
            return False
        if lock.tentative:
            self._junk(s, events, "arc runs the same way round as the one before it")
            return True
        first = lock.piece if lock.piece is not None else s
        lock.piece = None
        lock.sense = sense
        self._record("same_way", s)
        log.info("arc at frame %d runs the same way round as the arc before it (frame %d): "
                 "gap", s.frame_start, first.frame_start)
        events.append(Gap("two arcs ran the same way round the circle, and the sender "
                          "reverses at every symbol: one arc cut by an occluder, or a "
                          "reversal nobody saw; symbols may be missing",
                          t_start=first.t_start, t_end=s.t_end, frame_start=first.frame_start,
                          frame_end=s.frame_end, channel=CHANNEL))
        return True

    def _rescue(self, lock: _Lock, s: Stroke, events: list[LVUEvent]) -> bool:
        """Read ``s``, which fits neither the circle nor the lead-out, as an arc if it runs
        the other way round from the arc before it; whether it was.

        A passer-by behind the sender mixes its flow into the sender's, and the integrated
        path leaves the circle, but the sender still reverses at every symbol and the
        clock still runs (measured on the bench's two-lane clips: of 35 strokes dropped as
        junk, 27 were the sender's arcs). Such an arc is read from its duration alone
        (the flow is what the passer-by spoiled), at a confidence the parser does not
        trust, and fits neither the gain nor the duration line; at most
        ``max_rescued_arcs`` per session. A tentative session (see ``_settle``) rescues
        nothing: its junk is the evidence that drops it. A held piece running the same way
        is part of it; one that is not, or a stroke not rescued, leaves the piece to be
        read as a symbol of its own.
        """
        c = self.cfg
        if lock.rescued >= c.max_rescued_arcs or lock.tentative:
            return False
        joined = self._joined(lock, s)
        whole = joined if joined is not None else s
        sense = _sense(whole)
        before = _sense(lock.piece) if joined is None and lock.piece is not None else lock.sense
        if sense == 0 or sense == before or whole.rho < 0.5 * lock.unit:
            return False
        raw = self._clock_reading(lock, whole) if c.duration_weight > 0 else \
            self._flow_reading(lock, whole)
        if raw < 0.5:
            return False
        if joined is not None:
            lock.piece = None
        else:
            self._flush_piece(events, s.t_start)
        log.info("stroke at frame %d fits no arc but runs the way the next arc must: read "
                 "from its duration (%.2f LVU)", whole.frame_start, raw)
        lock.rescued += 1
        self._arc_or_piece(lock, whole, events, raw, c.rescue_confidence)
        return True

    def _arc_angle(self, lock: _Lock, s: Stroke) -> float | None:
        """Arc ``s``'s LVU from the angle it swept about the centre (``arc_reading``; see
        ``swept_angle``), before the session's gain fit; None for "path", or when the
        angle is undefined."""
        c = self.cfg
        if c.arc_reading == "path":
            return None
        plane = lock.plane if c.arc_reading == "plane" else np.eye(2)
        angle = swept_angle(s.points, plane, c.sweep_min_radius)
        return None if angle is None else angle / (c.alpha * c.lvu_per_d)

    def _arc_measure(self, lock: _Lock, s: Stroke) -> float:
        """Arc ``s``'s LVU as the flow measures it, before the session's gain fit: the
        angle it swept (``_arc_angle``), else its path length over one LVU."""
        angle = self._arc_angle(lock, s)
        return s.rho / lock.unit if angle is None else angle

    def _flow_reading(self, lock: _Lock, s: Stroke) -> float:
        """``s``'s LVU from the flow (``_arc_measure``), through the session's gain fit."""
        return (self._arc_measure(lock, s) - lock.offset) / lock.gain

    @staticmethod
    def _clock_reading(lock: _Lock, s: Stroke) -> float:
        """``s``'s LVU from its duration, through the session's duration fit."""
        return (s.t_end - s.t_start - lock.slow_ends) / lock.rate

    def _fit_gain(self, lock: _Lock) -> None:
        """Refit ``lock.gain`` and ``lock.offset`` to its confidently read arcs."""
        c = self.cfg
        lim = c.arc_gain_limit
        pairs = np.array(lock.readings, float)
        n = pairs[:, 0]
        gain, offset = _ridge_line(n, pairs[:, 1], 1.0 / n, (1.0, 0.0),
                                   (c.arc_gain_prior, c.arc_offset_prior))
        lock.gain = float(np.clip(gain, 1.0 - lim, 1.0 + lim))
        lock.offset = float(np.clip(offset, -3.0 * lim, 3.0 * lim))

    def _flush_watch(self, events: list[LVUEvent]) -> None:
        """Give out the events held while watching for a closing cross (``_on_stroke``)."""
        lock = self._lock
        if lock is not None and lock.watch is not None:
            events.extend(lock.watch_events)
            lock.watch, lock.watch_events, lock.watch_lead_out = None, [], None

    def _flush_piece(self, events: list[LVUEvent], until: float | None = None) -> None:
        """A held-back short arc that nothing joined is a symbol of its own; but a 1 read
        below ``piece_doubt_lvu`` with a passer-by's flow in the window since its start is
        a Gap when the rest of a longer arc may have been hidden: the time from its end to
        the next stroke's start (``until``; None: unknown) would let the sender, at its
        pace, take it to 1.5 LVU or more."""
        lock = self._lock
        if lock is None or lock.piece is None:
            return
        piece, raw, conf = lock.piece, lock.piece_raw, lock.piece_confidence
        lock.piece = None
        reading = raw if raw is not None else self._mixed_reading(lock, piece)
        hidden = math.inf if until is None or lock.rate <= 0 else \
            max(until - piece.t_end, 0.0) / lock.rate
        if (reading < self.cfg.piece_doubt_lvu and lock.intruded_index >= piece.frame_start
                and reading + hidden >= 1.5):
            lock.sense = _sense(piece)
            self._record("doubtful", piece, raw=reading)
            log.info("arc at frames %d-%d read %.2f LVU with a passer-by in the window: gap",
                     piece.frame_start, piece.frame_end, reading)
            events.append(Gap(f"a 1 read {reading:.2f} LVU while a passer-by was in the "
                              "window: part of a longer arc may have been hidden",
                              t_start=piece.t_start, t_end=piece.t_end,
                              frame_start=piece.frame_start, frame_end=piece.frame_end,
                              channel=CHANNEL))
            return
        self._emit_arc(piece, events, raw=raw, max_confidence=conf)

    def _emit_arc(self, s: Stroke, events: list[LVUEvent], raw: float | None = None,
                  max_confidence: float = 1.0) -> None:
        """Emit the Symbol of arc ``s``: its LVU read from its length in the flow and from
        its duration, each corrected by the session's arcs so far.

        Every symbol is a whole number of LVU, so the arcs already read tell how the unit
        from the cross is off (decision-directed calibration): the cross's short strokes
        spend most of their time accelerating, where flow reads differently than at the
        arcs' cruise speed, and every arc loses a little at its slow ends. Measured: at 3 m
        dim 4, 2, 2 read 4.31, 2.06, 2.15 and the 11 then read 11.57; at 5 m dim the 1s read
        0.77 and the 2s 1.80 while 3, 4, 5 read right. So measured LVU = gain * LVU +
        offset, fitted to the confidently read arcs by a weighted ridge regression toward
        gain 1 and offset 0 (``arc_gain_prior``, ``arc_offset_prior``), within
        ``arc_gain_limit`` (offset within 3x that, in LVU).

        The sender also moves at a known cruise speed, so an arc's duration tells its
        length too, and a passer-by behind the sender, or a unit spoiled at the cross,
        leaves it alone: the flow is mixed into the blob's, the clock is not. Measured on
        the bench's 260 clips (clean: 1,500 arcs, two lanes: 1,181 read), the stroke's
        duration was 10.0 frames per LVU at every distance, within 0.7-1.1 frames (SD)
        of a line whose offset went from 2.4 frames at 1 m to -0.4 at 5 m (the slow ends
        the detector loses); read from it, two-lane arcs were right 1,134 times against
        1,086 from the flow. So seconds = rate * LVU + slow_ends, fitted like the gain
        (``duration_rate_prior``, ``duration_offset_prior``) from speed and accel, and the
        two readings are mixed with ``duration_weight`` on the duration.

        ``raw`` given (a rescued arc, see ``_rescue``) is the reading, its confidence at
        most ``max_confidence``, and it fits nothing.
        """
        lock = self._lock
        assert lock is not None
        c = self.cfg
        measured = self._arc_measure(lock, s)
        seconds = s.t_end - s.t_start
        rescued = raw is not None
        flow, clock = self._flow_reading(lock, s), self._clock_reading(lock, s)
        if raw is None:
            raw = self._mixed_reading(lock, s)
        lvu = max(1, int(round(raw)))
        conf = float(np.clip(1.0 - 2.0 * abs(raw - lvu), 0.0, max_confidence))
        lock.sense = _sense(s)
        self._record("rescued" if rescued else "arc", s, raw=raw, lvu=lvu,
                     readings=(flow, clock))
        if abs(raw - lvu) <= 0.3 and not rescued:
            if c.arc_gain_limit > 0:
                lock.readings.append((lvu, measured))
                self._fit_gain(lock)
            if c.duration_weight > 0:
                lock.timings.append((lvu, seconds))
                self._fit_duration(lock)
        lock.marks.append((s.stop.copy(), s.rho))
        events.append(Symbol(lvu=lvu, raw=raw, confidence=conf, t_start=s.t_start,
                             t_end=s.t_end, frame_start=s.frame_start,
                             frame_end=s.frame_end, channel=CHANNEL))

    def _mixed_reading(self, lock: _Lock, s: Stroke) -> float:
        """Arc ``s``'s LVU from its flow and clock readings, mixed (see ``_emit_arc``)."""
        c = self.cfg
        w = c.duration_weight
        flow = self._flow_reading(lock, s)
        if w <= 0:
            return flow
        clock = self._clock_reading(lock, s)
        var_c = self._clock_error(lock, clock) ** 2
        sigma = c.flow_sigma if self._arc_angle(lock, s) is None else c.sweep_sigma
        var_f = (sigma * max(flow, 1.0)) ** 2
        clean = lock.intruded_index < s.frame_start  # no passer-by's flow left out
        if clean:  # no more weight on the clock than its uncertainty earns it
            w = min(w, var_f / (var_f + var_c))
        if self._readings_agree(flow, clock):
            w = c.duration_weight_agreed
        elif clean and abs(clock - flow) > c.clock_sigmas * math.sqrt(var_c + var_f):
            w = c.duration_weight_disagreed
        return (1.0 - w) * flow + w * clock

    def _readings_agree(self, flow: float, clock: float) -> bool:
        """Whether an arc's flow and clock readings give the same count, or differ only
        as a late stop makes them: the clock longer by at most ``late_stop_excess`` and the
        flow within ``late_stop_fit`` of a whole count.

        Measured on the bench's arcs: all 22 clean arcs whose two readings rounded apart
        had the flow right and the clock 0.3-0.75 LVU long (1s read 1.5-1.68 by the clock,
        1.0-1.1 by the flow): at 4-5 m in dim light the dwell's sensor noise kept the
        stroke going. With passers-by, 5 of the 9 such arcs misread were that too.
        """
        c = self.cfg
        kf = max(1, round(flow))
        if kf == max(1, round(clock)):
            return True
        return 0.0 < clock - flow <= c.late_stop_excess and abs(flow - kf) <= c.late_stop_fit

    @staticmethod
    def _clock_error(lock: _Lock, lvu: float) -> float:
        """The calibrated clock's uncertainty (LVU) on an arc it reads as ``lvu``: a frame
        of timing, and the rate's relative uncertainty over the arc."""
        return math.hypot(lock.frame_dt / lock.rate, lock.clock_sigma * max(lvu, 1.0))

    def _known_lengths(self, strokes: Sequence[Stroke], lead_in: bool = False
                       ) -> list[tuple[float, float]]:
        """(LVU, seconds) of cross strokes (d long) or of the lead-in (r_c long)."""
        c = self.cfg
        k = 1.0 / (c.alpha * c.lvu_per_d) if lead_in else 1.0 / c.lvu_per_d
        return [(k, st.t_end - st.t_start) for st in strokes]

    def _time_scale(self, pairs: Sequence[tuple[float, float]], fewest: int = 3
                    ) -> float | None:
        """How much longer than the protocol's the sender took over strokes of known
        length, ``pairs`` of (LVU, seconds): the least-squares scale of the durations the
        protocol's line predicts (None: fewer than ``fewest`` strokes)."""
        if not pairs or len(pairs) < fewest:
            return None
        rate0, ends0 = self._duration_prior
        pred = np.array([rate0 * k + ends0 for k, _ in pairs])
        secs = np.array([t for _, t in pairs])
        return float(pred @ secs / (pred @ pred))

    def _calibrate_clock(self, lock: _Lock, strokes: Sequence[Stroke], lead_in: bool = False
                         ) -> float | None:
        """Calibrate the session's clock on its strokes of known length; the session's
        time scale (None: not measured yet).

        The sender's controller sets its own speed (a speed slider, a reduced mode, its
        own move planning), so the protocol's line (``speed``, ``accel``) only gives the
        clock's shape: the cross's strokes (d each) and the lead-in (r_c) measure how much
        slower or faster this sender is (``_time_scale``) and are the first points the
        line is fitted to; confidently read arcs join them (``_emit_arc``).
        ``clock_sigma``, the rate's relative uncertainty, is the larger of: the error of
        the mean of the calibration strokes' scatter about one scale (at least a frame
        each), and how far the lead-in's own scale is from the cross's (a controller whose
        profile is not the protocol's times strokes of other lengths differently; a
        lead-in the detector measured long).
        """
        pairs = self._known_lengths(strokes, lead_in)
        lock.calibration += pairs
        lock.timings.extend(pairs)
        scale = self._time_scale(lock.calibration, fewest=1)
        if scale is None:
            return None
        rate0, ends0 = self._duration_prior
        lock.clock_prior = (scale * rate0, scale * ends0)
        pred = np.array([scale * (rate0 * k + ends0) for k, _ in lock.calibration])
        secs = np.array([t for _, t in lock.calibration])
        n = len(secs)
        sigma = max(float(np.sqrt(np.mean((secs / pred - 1.0) ** 2))),
                    lock.frame_dt * n / float(np.sum(secs))) / math.sqrt(n)
        cross = [pr for pr in lock.calibration if pr[0] < 1.0]
        lead = [pr for pr in lock.calibration if pr[0] >= 1.0]
        s_cross, s_lead = self._time_scale(cross), self._time_scale(lead, fewest=1)
        if s_cross is not None and s_lead is not None:
            sigma = max(sigma, abs(s_lead / s_cross - 1.0))
        elif s_cross is None:  # the lead-in alone
            sigma = max(sigma, self.cfg.flow_sigma)
        lock.clock_sigma = sigma
        self._fit_duration(lock)
        log.info("session clock: %.2fx the protocol's time per LVU (+-%.0f %%, %d strokes)",
                 scale, 100.0 * sigma, len(secs))
        return scale

    def _refuse_timing(self, what: CrossFit | Stroke, scale: float, events: list[LVUEvent],
                       lock: _Lock | None = None) -> None:
        """A sender whose cross (or, in session ``lock``, cross and lead-in) took ``scale``
        times the protocol's time, outside the readable range: its session is not decoded
        (its arcs would be read at a clock and with stops the decoder cannot hold). The
        receiver is told: a session seen (the Toggle of a cross, ``time_scale`` in its
        info), a Gap that says why, the session lost; the search starts over after it."""
        c = self.cfg
        why = "too slow" if scale > c.clock_max_scale else "too fast"
        log.info("strokes at frames %d-%d took %.2fx the protocol's time: sender %s",
                 what.frame_start, what.frame_end, scale, why)
        if lock is None:
            events.append(Toggle(t=what.t_end, frame=what.frame_end, channel=CHANNEL,
                                 info={"opens": True, "d_px": float(what.d),
                                       "time_scale": scale, "refused": why}))
        events.append(Gap(f"the sender took {scale:.2f}x the protocol's time: {why} to read "
                          f"(readable: {c.clock_min_scale:g}-{c.clock_max_scale:g}x); its "
                          "session is not decoded", t_start=what.t_start, t_end=what.t_end,
                          frame_start=what.frame_start, frame_end=what.frame_end,
                          channel=CHANNEL))
        events.append(SignalLost(f"lock released: sender {why} to read", t=what.t_end,
                                 frame=what.frame_end, channel=CHANNEL))
        if lock is not None:
            self._remember(lock, what.t_end, what.frame_end)
            self._release()
            return
        self._buffer.clear()
        self._tracker.reset()
        self._probes.clear()

    def _fit_duration(self, lock: _Lock) -> None:
        """Refit ``lock.rate`` and ``lock.slow_ends`` to its confidently read arcs."""
        c = self.cfg
        rate0, ends0 = lock.clock_prior
        pairs = np.array(lock.timings, float)
        k = pairs[:, 0]
        rate, ends = _ridge_line(k, pairs[:, 1], np.ones_like(k), (rate0, ends0),
                                 (c.duration_rate_prior, c.duration_offset_prior))
        lock.rate = float(np.clip(rate, 0.5 * rate0, 2.0 * rate0))
        lock.slow_ends = float(np.clip(ends, -2.0 * abs(ends0) - 0.1, 4.0 * abs(ends0) + 0.1))

    def _calibrate(self, lock: _Lock, lead_in: Stroke) -> None:
        """One LVU from the cross's seven strokes and the lead-in together.

        Seven short strokes of d plus one long one of d / alpha. The long stroke is driven at
        cruise speed like the arcs and measured like them, while the short strokes spend most
        of their time accelerating (where flow over-reads slightly), so the cross's path
        counts with weight ``cross_weight`` per unit length against the lead-in's.
        """
        c = self.cfg
        w = c.cross_weight
        d = (w * 7.0 * lock.d + lead_in.rho) / (w * 7.0 + 1.0 / c.alpha)
        if abs(d / lock.d - 1.0) > 0.35:
            log.info("lead-in disagrees with the cross (d %.2f vs %.2f px); kept the cross",
                     d, lock.d)
            return
        lock.d, lock.radius = d, roi_radius(d, c.alpha)
        lock.unit = lvu_magnitude(d, c.lvu_per_d)

    def _snap(self, lock: _Lock) -> None:
        """Put the integrated position back on the circle: no radial drift accumulates."""
        n = float(np.hypot(*lock.pos))
        if n > 0:
            lock.pos *= lock.radius / n

    def _junk(self, s: Stroke, events: list[LVUEvent], why: str, travel: float = 0.0
              ) -> None:
        """Drop ``s``; if it lasted long enough to have carried a symbol (beyond ``travel``
        LVU of motion it was expected to be), say so with a :class:`Gap`."""
        lock = self._lock
        assert lock is not None
        c = self.cfg
        self._flush_piece(events)
        lock.junk += 1
        lock.sense = 0
        self._record("junk", s)
        log.debug("junk stroke at frame %d: %s", s.frame_end, why)
        seconds = s.t_end - s.t_start
        if c.gap_lvu > 0 and seconds >= lock.slow_ends + lock.rate * (travel + c.gap_lvu):
            log.info("junk stroke of %.2f s at frames %d-%d may have carried a symbol: gap",
                     seconds, s.frame_start, s.frame_end)
            events.append(Gap(f"{seconds:.1f} s of the sender's motion unread ({why}): "
                              "symbols may be missing", t_start=s.t_start, t_end=s.t_end,
                              frame_start=s.frame_start, frame_end=s.frame_end,
                              channel=CHANNEL))
        # While the strokes after a junk one may be the closing cross, more junk among them
        # waits for the verdict (``_on_stroke``).
        if lock.junk > self.cfg.max_junk and lock.watch is None:
            events.append(SignalLost(f"lock released: {why}", t=s.t_end, frame=s.frame_end,
                                     channel=CHANNEL))
            self._remember(lock, s.t_end, s.frame_end)
            self._release()

    def _release(self) -> None:
        self._lock = None
        self._flow_vis = None
        self._tracker.reset()
        self._prev_small = None
        self._search_gate.reset()
        self._buffer.clear()
        self._probes.clear()
        self._search_tick = 0

    def _record(self, kind: str, s: Stroke, raw: float | None = None,
                lvu: int | None = None,
                readings: tuple[float, float] | None = None) -> None:
        """One trace record; an arc's carries its flow and clock readings (LVU, through
        the session's fits) besides the mixed ``raw``, so a misread can be told apart."""
        lock = self._lock
        unit = lock.unit * lock.gain if lock else None
        # What rho should have been for the LVU it was read as (through the calibration).
        expected = ((lock.gain * lvu + lock.offset) * lock.unit) if lock and lvu else None
        self._trace.append({"kind": kind, "frame_start": s.frame_start,
                            "frame_end": s.frame_end, "t_start": s.t_start, "t_end": s.t_end,
                            "rho_px": s.rho, "raw": raw, "lvu": lvu, "unit_px": unit,
                            "measured_lvu": s.rho / lock.unit if lock else None,
                            "expected_rho_px": expected,
                            "flow_lvu": readings[0] if readings else None,
                            "clock_lvu": readings[1] if readings else None})

    # -- overlay ------------------------------------------------------------------------

    def annotate(self, frame: np.ndarray) -> np.ndarray:
        """A copy of ``frame`` with the paper's figure-2 overlay of the current state.

        The flow field (arrows, 8x their length per frame) and the moving regions' contours
        of the last processed frame (the full frame while searching, the window in a
        session), OFC ids and rho, the ROI and circle, and a cross at every shift. Call it
        on every frame: from the first call on, the window's flow is computed for it even
        where the tool's corners alone read the sender.
        """
        self._annotating = True
        out = frame.copy() if frame.ndim == 3 else cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
        lock = self._lock
        if lock is None:
            s = self.cfg.search_scale
            ox, oy = self._flow_vis_origin
            self._draw_flow(out, self._search_blobs.last_mask, (ox / s, oy / s), s, s)
        else:
            self._draw_flow(out, lock.blobs.last_mask, lock.box[:2], lock.sx, lock.sy)
        if lock is None:
            inv = 1.0 / self.cfg.search_scale
            for tr in self._tracker.tracks.values():
                x, y = tr.centre
                p = (int(x * inv), int(y * inv))
                det = tr.state.get("det")
                rho = det.current_rho if det else 0.0
                cv2.circle(out, p, 4, (0, 255, 255), 1)
                cv2.putText(out, f"OFC {tr.id} rho={rho:.1f}", (p[0] + 6, p[1] - 6),
                            cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 255, 255), 1)
            return out
        x0, y0, x1, y1 = lock.box
        cv2.rectangle(out, (x0, y0), (x1 - 1, y1 - 1), (255, 0, 255), 1)
        cc = (int(round(lock.centre[0])), int(round(lock.centre[1])))
        cv2.circle(out, cc, int(round(lock.radius)), (255, 0, 255), 1)
        sp = lock.centre + lock.pos
        cv2.circle(out, (int(sp[0]), int(sp[1])), 3, (0, 255, 0), -1)
        for p, _ in lock.marks:
            q = lock.centre + p
            a, b = (int(q[0]) - 4, int(q[1]) - 4), (int(q[0]) + 4, int(q[1]) + 4)
            cv2.line(out, a, b, (0, 0, 255), 1)
            cv2.line(out, (a[0], b[1]), (b[0], a[1]), (0, 0, 255), 1)
        cv2.putText(out, f"OFC {lock.track_id} {lock.phase} rho={lock.detector.current_rho:.1f}"
                    f" lvu={lock.unit:.1f}px", (x0, max(12, y0 - 4)),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 0, 255), 1)
        return out

    def _draw_flow(self, out: np.ndarray, mask: np.ndarray | None, origin: tuple[float, float],
                   sx: float, sy: float, step: int = 10, gain: float = 8.0) -> None:
        """Arrows of the last flow field on a grid and contours of its moving regions."""
        flow = self._flow_vis
        if flow is None or mask is None or mask.shape != flow.shape[:2]:
            return
        ox, oy = origin
        h, w = flow.shape[:2]
        gy = np.arange(0, h, max(1, int(round(step * sy))))
        gx = np.arange(0, w, max(1, int(round(step * sx))))
        yy, xx = np.meshgrid(gy, gx, indexing="ij")
        v = flow[yy, xx]
        moving = mask[yy, xx] > 0
        for x, y, (vx, vy) in zip(xx[moving], yy[moving], v[moving], strict=True):
            p = (int(ox + x / sx), int(oy + y / sy))
            q = (int(p[0] + gain * vx / sx), int(p[1] + gain * vy / sy))
            cv2.arrowedLine(out, p, q, (255, 200, 0), 1, tipLength=0.3)
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        if contours:
            scale = np.array([1.0 / sx, 1.0 / sy])
            drawn = [np.round(c.reshape(-1, 2) * scale + (ox, oy)).astype(np.int32)
                     for c in contours]
            cv2.polylines(out, drawn, True, (0, 255, 0), 1)
