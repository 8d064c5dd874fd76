"""Optical-flow contours (OFC): moving blobs in a flow field, and their tracking over time.

:func:`extract_blobs` turns one flow field into blobs (magnitude threshold, Gaussian blur,
morphological opening/closing, connected regions = filled external contours) with the
seeds' per-blob measurements (mean non-zero magnitude and circular-mean angle, eq. 2) plus
the mean flow *vector*, which the decoder integrates into a displacement. :class:`OFCTracker`
associates blobs frame to frame by centre distance (tracking threshold ``T_t``) with one
Kalman filter per track smoothing the centre.
"""

from __future__ import annotations

import itertools
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import cv2
import numpy as np

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class BlobParams:
    """Segmentation parameters, in pixels (per frame) of the flow image."""

    #: Flow magnitude (px/frame) above which a pixel moves.
    threshold: float = 0.2
    #: Sigma of the Gaussian blur applied to the magnitude before thresholding (0: none).
    blur_sigma: float = 1.0
    #: Side of the square opening / closing kernels (0 or 1: skip).
    open_size: int = 3
    close_size: int = 5
    #: Smallest blob kept (px of the flow image).
    min_area: int = 6
    #: Pixels below this magnitude are left out of a blob's means (the seeds' "non-zero").
    floor: float = 0.05
    #: "mean": all blob pixels; "peak": only pixels >= peak_fraction of the blob's 90th
    #: percentile magnitude (the fastest part, e.g. the tool rather than the whole arm).
    measure: str = "mean"
    peak_fraction: float = 0.5
    #: For "peak": only pixels whose flow points within this many degrees of the blob's
    #: mean flow count toward the fastest part (0: any direction).
    peak_cone_deg: float = 0.0


@dataclass(frozen=True)
class Blob:
    """One moving region of a flow field (coordinates in the flow image's pixels)."""

    cx: float
    cy: float
    area: int
    #: Mean magnitude of the blob's moving pixels (eq. 2).
    magnitude: float
    #: Circular mean angle of those pixels (eq. 2), radians, image axes (y down).
    angle: float
    #: Mean flow vector of those pixels (px/frame).
    vx: float
    vy: float
    bbox: tuple[int, int, int, int]
    #: Pixels the means were taken over (all moving pixels, or the fastest part for "peak").
    n: int = 0
    #: Its label in the extractor's ``last_labels`` (0: not from a label image).
    label: int = 0


def _aligned_float32(shape: tuple[int, ...]) -> np.ndarray:
    """An uninitialised float32 array whose data starts on a 64-byte boundary."""
    n = math.prod(shape)
    buf = np.empty(n + 16, np.float32)
    start = (-buf.ctypes.data // 4) % 16
    return buf[start:start + n].reshape(shape)


def flow_planes(flow: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The x, y and magnitude planes of a flow field, each contiguous.

    The magnitude is written to a 64-byte aligned array: OpenCV's magnitude computes the
    elements before its output's first 32-byte boundary by other code than the rest, which
    rounds differently in the last bit, so an output wherever numpy happens to allocate it
    made the same flow give different blobs from one run to the next.
    """
    fx, fy = cv2.split(flow)
    return fx, fy, cv2.magnitude(fx, fy, _aligned_float32(fx.shape))


def median_1d(a: np.ndarray) -> float:
    """``np.median`` of a non-empty 1-D array without NaN, bit for bit, by partition (no
    copy of a strided column, no generic axis handling). Of a float32 array, the median
    of its values as float64 (the two middle values averaged in float64), which is
    ``np.median`` of the array cast to float64: the selection runs on half the memory."""
    return _median_of_own(a.copy())  # what ``np.partition`` selects in: a copy


def _median_of_own(a: np.ndarray) -> float:
    """:func:`median_1d` of an array the caller owns and no longer needs: selected in
    place (the same selection, without the copy)."""
    n = a.size
    k = n // 2
    a.partition(k)
    if n & 1:
        return float(a[k])
    # everything before k is at most a[k]: the next lower value is their largest (one
    # pass, cheaper than selecting both middle values)
    return float((np.float64(a[:k].max()) + np.float64(a[k])) / 2)


def _sq_dist(vx: np.ndarray, vy: np.ndarray, x: float, y: float) -> np.ndarray:
    """``(vx - x) ** 2 + (vy - y) ** 2``, elementwise, with its values (a square is the
    product of the value with itself), in two temporaries instead of five."""
    dx = vx - x
    dx *= dx
    dy = vy - y
    dy *= dy
    dx += dy
    return dx


def _p90(r: np.ndarray) -> float:
    """The 90th percentile of a non-empty 1-D array, the lower of the two values it falls
    between (by selection, not a sort)."""
    k = int(math.floor(0.9 * (r.size - 1)))
    part = r.copy()
    part.partition(k)
    return float(part[k])


def column_medians(d: np.ndarray) -> np.ndarray:
    """``np.median(d, axis=0)`` of an (N, 2) array without NaN, bit for bit and of its
    dtype, one column at a time (the generic median's axis handling dominates on a few points)."""
    return np.array([median_1d(d[:, 0]), median_1d(d[:, 1])], d.dtype)


class BlobExtractor:
    """Reusable segmentation of flow fields into :class:`Blob` objects."""

    def __init__(self, params: BlobParams | None = None) -> None:
        self.p = params or BlobParams()
        if self.p.measure not in ("mean", "peak"):
            raise ValueError(f"blob measure must be 'mean' or 'peak', got {self.p.measure!r}")
        self._open = (cv2.getStructuringElement(cv2.MORPH_RECT, (self.p.open_size,) * 2)
                      if self.p.open_size > 1 else None)
        self._close = (cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (self.p.close_size,) * 2)
                       if self.p.close_size > 1 else None)
        #: cos of ``peak_cone_deg`` (once, not per frame); None: no cone.
        self._cone_cos = (math.cos(math.radians(self.p.peak_cone_deg))
                          if self.p.peak_cone_deg > 0 else None)
        self.last_mask: np.ndarray | None = None
        self.last_labels: np.ndarray | None = None
        self.last_flow: np.ndarray | None = None
        #: Where the last flow field's top-left pixel is in the caller's frame.
        self.last_origin: tuple[int, int] = (0, 0)
        #: Label -> (x, y, flow) of its pixels (row-major) in the last extraction,
        #: gathered once for :meth:`split`: every established track near a passer-by asks
        #: about the same blob.
        self._pixels: dict[int, tuple[np.ndarray, ...]] = {}

    def extract(self, flow: np.ndarray, gate: np.ndarray | None = None,
                max_magnitude: float | None = None,
                planes: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
                origin: tuple[int, int] = (0, 0)) -> list[Blob]:
        """Blobs of ``flow`` (float32 ``(H, W, 2)``), largest first.

        ``gate`` (uint8, same size, non-zero = allowed) restricts where motion may be: the
        decoder passes the pixels whose brightness really changed, because DIS invents
        sub-pixel flow on flat, noisy background. Pixels faster than ``max_magnitude``
        (px/frame) are left out: inside the window the decoder knows how fast a sender can
        possibly move, and people walking behind it move faster. ``planes`` are the
        flow's x, y and magnitude planes when the caller has them already. ``origin`` is
        where ``flow``'s top-left pixel lies in the caller's frame, when ``flow`` (and
        ``gate``) are a crop of it holding every pixel that may move: blobs come in frame
        coordinates, the same as from the whole frame.
        """
        p = self.p
        self.last_origin = origin
        if flow.size == 0:
            self.last_mask = self.last_labels = self.last_flow = None
            self._pixels.clear()
            return []
        # contiguous planes: magnitude and ravel() copy nothing
        fx, fy, mag = planes if planes is not None else flow_planes(flow)
        smooth = cv2.GaussianBlur(mag, (0, 0), p.blur_sigma) if p.blur_sigma > 0 else mag
        mask = (smooth > p.threshold).view(np.uint8)
        if gate is not None:
            mask = cv2.bitwise_and(mask, gate)
        if max_magnitude is not None:
            mask = cv2.bitwise_and(mask, (mag < max_magnitude).view(np.uint8))
        if self._open is not None:
            mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, self._open)
        if self._close is not None:
            mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, self._close)
        self.last_mask = mask
        self.last_flow = flow
        self._pixels.clear()
        # Grana's block-based labelling: the same labels and stats as the default
        # (Spaghetti), in half its time on a 320x240 search mask (0.32 vs 0.68 ms, OpenCV 5.1).
        n, labels, stats, _ = cv2.connectedComponentsWithStatsWithAlgorithm(
            mask, 8, cv2.CV_32S, cv2.CCL_GRANA)
        self.last_labels = labels
        if n <= 1:
            return []
        keep = (stats[1:, cv2.CC_STAT_AREA] >= p.min_area).nonzero()[0] + 1
        if keep.size == 0:
            return []
        lab_all = labels.ravel()
        mag_all = mag.ravel()
        idx = ((lab_all > 0) & (mag_all > p.floor)).nonzero()[0]
        lab = lab_all[idx]
        m = mag_all[idx]
        vx = fx.ravel()[idx]
        vy = fy.ravel()[idx]
        if p.measure == "peak":
            idx, lab, m, vx, vy = self._peak(idx, lab, m, vx, vy, n)
        py, px = np.divmod(idx, flow.shape[1])
        ox, oy = origin
        if ox or oy:
            px += ox
            py += oy
        cnt = np.bincount(lab, minlength=n)
        s_m = np.bincount(lab, m, n)
        s_vx = np.bincount(lab, vx, n)
        s_vy = np.bincount(lab, vy, n)
        s_x = np.bincount(lab, m * px, n)
        s_y = np.bincount(lab, m * py, n)
        inv = 1.0 / m
        s_cos = np.bincount(lab, vx * inv, n)
        s_sin = np.bincount(lab, vy * inv, n)
        keep = keep[cnt[keep] > 0]
        # Every kept label's means at once (the same float64 divisions as one by one).
        c = cnt[keep]
        sm = s_m[keep]
        blobs = [Blob(cx=bx_, cy=by_, area=area, magnitude=mg, angle=math.atan2(sn, cs),
                      vx=ux, vy=uy, bbox=(x + ox, y + oy, bw, bh), n=ci, label=k)
                 for k, ci, bx_, by_, mg, sn, cs, ux, uy, (x, y, bw, bh, area) in zip(
                     keep.tolist(), c.tolist(), (s_x[keep] / sm).tolist(),
                     (s_y[keep] / sm).tolist(), (sm / c).tolist(), s_sin[keep].tolist(),
                     s_cos[keep].tolist(), (s_vx[keep] / c).tolist(), (s_vy[keep] / c).tolist(),
                     stats[keep].tolist(), strict=True)]
        blobs.sort(key=lambda b: -b.area)
        return blobs

    def split(self, blob: Blob, box: tuple[int, int, int, int], own_v: tuple[float, float],
              min_pixels: int, max_speed: float = math.inf
              ) -> tuple[Blob | None, tuple[float, float]]:
        """The part of ``blob`` inside ``box`` that does not move like the rest of it.

        For a small mover whose blob merged with a bigger one passing right behind it (a
        person walking behind the arm): the pixels of the last extracted ``blob`` inside
        ``box`` (x0, y0, x1, y1) are given to whichever of two velocities they are nearer,
        the intruder's (the median flow of the blob outside the box) or the small mover's
        (``own_v``, its last velocity, re-estimated from the pixels it got). Returns
        the small mover's part measured like any blob (None if fewer than ``min_pixels``
        pixels are left: it stands still behind the passer-by) and the intruder's velocity.
        Pixels faster than ``max_speed`` are never the small mover's (two people crossing
        behind it make a blob with two intruder velocities, and the flow of a passer-by
        bleeds into the pixels around it).
        """
        labels, flow = self.last_labels, self.last_flow
        if labels is None or flow is None or blob.label <= 0:
            return None, (blob.vx, blob.vy)
        px = self._pixels.get(blob.label)
        if px is None:
            bx, by, bw, bh = blob.bbox
            ox, oy = self.last_origin
            lx, ly = bx - ox, by - oy  # in the label image
            mine = labels[ly:ly + bh, lx:lx + bw] == blob.label
            yy, xx = np.nonzero(mine)
            # each plane by the boolean mask (row-major, like nonzero): a quarter of the
            # time of indexing the interleaved field by the two index arrays
            f = flow[ly:ly + bh, lx:lx + bw]
            # float32 as measured (the intruder's medians select among them: half the
            # memory to partition) and float64 for the sums
            f_x, f_y = f[..., 0][mine], f[..., 1][mine]
            px = self._pixels[blob.label] = (xx + bx, yy + by, f_x, f_y,
                                             f_x.astype(np.float64), f_y.astype(np.float64))
        xx, yy, f_x, f_y, v_x, v_y = px
        x0, y0, x1, y1 = box
        # Row-major pixels: the box's rows are one slice, only their columns are tested.
        lo, hi = yy.searchsorted((y0, y1)).tolist()
        row_x = xx[lo:hi]
        cols = row_x >= x0
        cols &= row_x < x1
        sel = cols.nonzero()[0]
        if sel.size == len(xx):
            return blob, (blob.vx, blob.vy)
        if sel.size == 0:
            return None, (blob.vx, blob.vy)
        sel += lo
        # the pixels outside the box: the rows above and below it, and its rows' others
        # (each concatenation a fresh array, selected in place)
        rest = ~cols
        out_v = (_median_of_own(np.concatenate((f_x[:lo], f_x[lo:hi][rest], f_x[hi:]))),
                 _median_of_own(np.concatenate((f_y[:lo], f_y[lo:hi][rest], f_y[hi:]))))
        xi, yi = xx[sel], yy[sel]
        own_x, own_y = float(own_v[0]), float(own_v[1])
        vx, vy = v_x[sel], v_y[sel]
        mag = np.hypot(vx, vy)
        slow = mag <= max_speed if max_speed < math.inf else None
        # The intruder's distance is the same in both passes (squares as products: the
        # same values as ``** 2``, into the arrays just made).
        d_out = _sq_dist(vx, vy, out_v[0], out_v[1])
        for _ in range(2):
            mine = _sq_dist(vx, vy, own_x, own_y) < d_out
            if slow is not None:
                mine &= slow
            k = int(np.count_nonzero(mine))
            if not k:
                break
            # The running sum over the pixels in order, then / k: exactly the mean of
            # their (k, 2) velocity rows along axis 0, as this was measured before.
            own_x = float(vx[mine].cumsum()[-1] / k)
            own_y = float(vy[mine].cumsum()[-1] / k)
        mine &= mag > self.p.floor  # (slow already holds)
        keep = mine.nonzero()[0]
        if keep.size < min_pixels:
            return None, (float(out_v[0]), float(out_v[1]))
        m = mag[keep]
        area = int(m.size)
        if self.p.measure == "peak" and area > 1:
            keep = keep[m >= self.p.peak_fraction * _p90(m)]
            m = mag[keep]
        vx, vy, xi, yi = vx[keep], vy[keep], xi[keep], yi[keep]
        sx, sy = float((m * xi).sum()), float((m * yi).sum())
        tot = float(m.sum())
        ang = math.atan2(float((vy / m).sum()), float((vx / m).sum()))
        x_lo, y_lo = int(xi.min()), int(yi.min())
        # (a mean is the pairwise sum over the count: ``mean()``'s own arithmetic)
        part = Blob(cx=sx / tot, cy=sy / tot, area=area, magnitude=tot / m.size, angle=ang,
                    vx=float(vx.sum() / m.size), vy=float(vy.sum() / m.size),
                    bbox=(x_lo, y_lo, int(xi.max()) - x_lo + 1, int(yi.max()) - y_lo + 1),
                    n=int(m.size))
        return part, (float(out_v[0]), float(out_v[1]))

    def _peak(self, idx: np.ndarray, lab: np.ndarray, m: np.ndarray, vx: np.ndarray,
              vy: np.ndarray, n: int) -> tuple[np.ndarray, ...]:
        """Keep, per blob, the pixels moving at least ``peak_fraction`` of its 90th percentile."""
        if self._cone_cos is not None:
            # Flow that strays from the blob's own direction is not the tool's: DIS smears
            # motion along a background line the arm slides over, fast and sideways. (The
            # sums, not the means: only their direction counts.)
            mx, my = np.bincount(lab, vx, n), np.bincount(lab, vy, n)
            norm = np.hypot(mx, my)
            ok = (vx * mx[lab] + vy * my[lab]) >= self._cone_cos * m * norm[lab]
            if not ok.all():
                idx, lab, m, vx, vy = idx[ok], lab[ok], m[ok], vx[ok], vy[ok]
        # Per label, the 90th percentile by selection, not a sort: a window holds one or
        # two blobs, the search a few more.
        counts = np.bincount(lab, minlength=n)
        present = counts.nonzero()[0]
        frac = self.p.peak_fraction
        if present.size == 1:
            sel = m >= frac * _p90(m)
        else:
            thr = np.zeros(n)
            if present.size < 4:  # a pass per label is cheaper than grouping for a few
                for label in present.tolist():
                    thr[label] = frac * _p90(m[lab == label])
            else:
                # Each label's magnitudes as one slice of them grouped by label (a stable
                # counting sort when the labels fit 16 bits): one pass, not one per label;
                # the selection does not depend on the order within a label.
                order = np.argsort(lab.astype(np.uint16) if n <= 0xFFFF else lab,
                                   kind="stable")
                grouped = m[order]
                ends = counts.cumsum().tolist()
                for label in present.tolist():
                    thr[label] = frac * _p90(grouped[ends[label - 1] if label else 0:
                                                     ends[label]])
            sel = m >= thr[lab]
        return idx[sel], lab[sel], m[sel], vx[sel], vy[sel]


@dataclass
class Track:
    """One OFC followed over time (centre smoothed by a Kalman filter)."""

    id: int
    kf: cv2.KalmanFilter
    last_frame: int
    last_t: float
    blob: Blob
    hits: int = 1
    #: Half-diagonal of the track's blobs (px), slowly forgetting: the last blob of a
    #: stroke is often a small remnant, which must not shrink the association reach.
    extent: float = 0.0
    #: Free slot for the decoder's per-track state (its shift detector, history...).
    state: dict = field(default_factory=dict)
    #: Last time it was told apart from a bigger blob it had merged with.
    merged_t: float = -math.inf
    #: Top speed of its own (unmerged) blobs, px/frame, slowly forgetting.
    v_peak: float = 0.0
    #: ``centre`` read off the filter once per correction (reading ``statePost`` copies
    #: the state out of OpenCV on every access, and the tracker asks many times a frame).
    _xy: tuple[float, float] | None = field(default=None, repr=False, compare=False)

    @property
    def centre(self) -> tuple[float, float]:
        """The filtered centre (px); valid until the filter is stepped (``moved``)."""
        if self._xy is None:
            s = self.kf.statePost
            self._xy = (float(s[0, 0]), float(s[1, 0]))
        return self._xy

    def moved(self, x: float, y: float) -> None:
        """Step the filter on a measured centre (predict, then correct)."""
        self.kf.predict()
        self.kf.correct(np.array([[x], [y]], np.float32))
        self._xy = None


#: ``split(blob, box, own_v, min_pixels, max_speed) -> (part or None, intruder velocity)``,
#: see :meth:`BlobExtractor.split`.
Splitter = Callable[[Blob, tuple[int, int, int, int], tuple[float, float], int, float],
                    tuple[Blob | None, tuple[float, float]]]


def _same_motion(part: tuple[float, float], rest: tuple[float, float]) -> bool:
    """Whether a track's ``part`` of a blob moves with the ``rest`` of it (one mover).

    On one arm the part a track follows (the tool end) moves at least about as fast as the
    rest of the blob (the slower forearm) and the same way. A sender behind which a person
    walks is the slower part: people walk at 0.8-1.6 m/s, a sender moves at <= 0.25 m/s.
    """
    sp, sr = math.hypot(*part), math.hypot(*rest)
    if sp == 0 or sr == 0:
        return False
    cos = (part[0] * rest[0] + part[1] * rest[1]) / (sp * sr)
    return cos >= 0.8 and 0.5 <= sp / sr <= 3.0


#: Relative slack of the vectorised distance test that picks the (track, blob) pairs whose
#: exact distance (``math.hypot``, as the association has always measured it) is then taken:
#: wide enough that no pair within reach is missed by a rounding of the squared distance.
_REACH_SLACK = 1e-9


def _near(centres: list[tuple[float, float]], reaches: list[float], blobs: list[Blob]
          ) -> np.ndarray:
    """(tracks, blobs) booleans: the blob's centre may lie within the track's reach (a
    superset of the pairs whose exact distance is within it)."""
    c = np.array(centres, np.float64).reshape(-1, 2)
    b = np.array([(bl.cx, bl.cy) for bl in blobs], np.float64).reshape(-1, 2)
    d2 = (b[None, :, 0] - c[:, None, 0]) ** 2 + (b[None, :, 1] - c[:, None, 1]) ** 2
    r = np.asarray(reaches, np.float64) * (1.0 + _REACH_SLACK)
    return d2 <= (r * r)[:, None]


def _candidates(centres: list[tuple[float, float]], reaches: list[float], blobs: list[Blob]
                ) -> list[tuple[int, int, bool]]:
    """The (track, blob) index pairs a track may take, with whether the track's centre lies
    in the blob's box: every pair in reach (see :func:`_near`) or with the centre inside."""
    if not centres or not blobs:
        return []
    c = np.array(centres, np.float64)
    box = np.array([bl.bbox for bl in blobs], np.int64)
    tx, ty = c[:, 0:1], c[:, 1:2]
    inside = ((box[None, :, 0] <= tx) & (tx < box[None, :, 0] + box[None, :, 2])
              & (box[None, :, 1] <= ty) & (ty < box[None, :, 1] + box[None, :, 3]))
    ti, bi = np.nonzero(_near(centres, reaches, blobs) | inside)
    return list(zip(ti.tolist(), bi.tolist(), inside[ti, bi].tolist(), strict=True))


def _half_diagonal(b: Blob) -> float:
    return 0.5 * math.hypot(b.bbox[2], b.bbox[3])


def _kalman(x: float, y: float) -> cv2.KalmanFilter:
    """A constant-position-plus-velocity filter on the blob centre (pixels)."""
    kf = cv2.KalmanFilter(4, 2)
    kf.transitionMatrix = np.array([[1, 0, 1, 0], [0, 1, 0, 1], [0, 0, 1, 0], [0, 0, 0, 1]],
                                   np.float32)
    kf.measurementMatrix = np.eye(2, 4, dtype=np.float32)
    kf.processNoiseCov = np.diag([1.0, 1.0, 0.5, 0.5]).astype(np.float32)
    kf.measurementNoiseCov = np.eye(2, dtype=np.float32) * 2.0
    kf.errorCovPost = np.eye(4, dtype=np.float32) * 10.0
    kf.statePost = np.array([[x], [y], [0], [0]], np.float32)
    return kf


class OFCTracker:
    """Greedy association of blobs to tracks: each takes the biggest blob within its reach.

    The reach is ``T_t`` pixels plus the track's extent (see :meth:`_reach`); a blob in
    reach of a track that already got one is a fragment of that mover, and of two tracks
    closer than ``T_t`` only the older survives.

    A blob whose bounding box contains a track's centre also matches it: the centroid of a
    whole arm jumps when a different part of it moves (down strokes vs sideways strokes).

    A track survives ``max_gap`` seconds without a blob (a sender dwells motionless at every
    corner, so its blob vanishes for a few frames); it does not coast on its velocity
    meanwhile, because a dwelling sender does not move.
    """

    def __init__(self, t_t: float = 22.5, max_gap: float = 1.0, max_tracks: int = 64,
                 merge_ratio: float = 1.5, merge_min_hits: int = 3,
                 merge_min_pixels: int = 3, merge_speed_factor: float = 3.0,
                 merge_min_speed: float = 0.2) -> None:
        self.t_t = float(t_t)
        self.max_gap = float(max_gap)
        self.max_tracks = int(max_tracks)
        #: A blob whose half-diagonal exceeds this multiple of an established track's
        #: extent may be that track merged with another mover (see :meth:`_merged`).
        self.merge_ratio = float(merge_ratio)
        self.merge_min_hits = int(merge_min_hits)
        self.merge_min_pixels = int(merge_min_pixels)
        #: In a merged blob, a track's part moves at most this multiple of its own top
        #: speed (and at least ``merge_min_speed`` px/frame is allowed).
        self.merge_speed_factor = float(merge_speed_factor)
        self.merge_min_speed = float(merge_min_speed)
        self.tracks: dict[int, Track] = {}
        self._ids = itertools.count(1)
        self._now = -math.inf

    def update(self, blobs: list[Blob], t: float, index: int,
               split: Splitter | None = None) -> list[tuple[Track, Blob]]:
        """Associate this frame's blobs; returns the (track, blob) pairs updated or created.

        ``split`` (e.g. :meth:`BlobExtractor.split` of the extractor that made ``blobs``)
        lets an established track take its own part of a much bigger blob it merged with
        (see :meth:`_merged`) instead of the whole blob or nothing.
        """
        self._now = t
        pairs: list[tuple[float, int, int]] = []
        tracks = list(self.tracks.values())
        centres = [tr.centre for tr in tracks]
        reaches = [self._reach(tr) for tr in tracks]
        for ti, bi, inside in _candidates(centres, reaches, blobs):
            tx, ty = centres[ti]
            b = blobs[bi]
            dist = math.hypot(b.cx - tx, b.cy - ty)
            if dist <= reaches[ti] or inside:
                # The biggest blob in reach wins: a noise speck sitting right on the
                # track's centre must not steal the arm, whose centroid jumps. Of two
                # tracks reaching it, the older wins: a second track on another part
                # of the same arm must not take the sender's history over.
                pairs.append((-b.n, -tracks[ti].hits, dist, ti, bi))
        pairs.sort()
        used_t: set[int] = set()
        used_b: set[int] = set()
        out: list[tuple[Track, Blob]] = []
        for _, _, _, ti, bi in pairs:
            if ti in used_t:
                continue
            tr, b = tracks[ti], blobs[bi]
            kind, part = self._merged(tr, b, index, split)
            if kind == "skip" or (kind == "same" and bi in used_b):
                continue
            used_t.add(ti)
            if kind == "covered":
                # Standing still behind (or in front of) a passer-by: alive, not moving.
                tr.last_t, tr.merged_t = t, t
                continue
            if kind == "part":
                b, tr.merged_t = part, t
            else:
                used_b.add(bi)
                tr.v_peak = max(math.hypot(b.vx, b.vy), 0.99 * tr.v_peak)
            tr.moved(b.cx, b.cy)
            tr.last_frame, tr.last_t, tr.blob = index, t, b
            if kind == "same":
                # A part keeps the footprint it was cut with (its pixels are scattered).
                tr.extent = max(_half_diagonal(b), 0.97 * tr.extent)
            tr.hits += 1
            out.append((tr, b))
        matched = [tr for tr, _ in out]
        fragments = self._fragments(blobs, matched)
        for bi, b in enumerate(blobs):
            if bi in used_b or bi in fragments:
                continue
            if len(self.tracks) >= self.max_tracks:
                # Full: the least confirmed, stalest track makes room (noise blobs must
                # never lock a real sender out).
                stale = min(self.tracks.values(), key=lambda tr: (tr.hits, tr.last_t))
                if stale.last_t >= t:
                    continue
                del self.tracks[stale.id]
            tr = Track(id=next(self._ids), kf=_kalman(b.cx, b.cy), last_frame=index,
                       last_t=t, blob=b, extent=_half_diagonal(b),
                       v_peak=math.hypot(b.vx, b.vy))
            self.tracks[tr.id] = tr
            out.append((tr, b))
        for tid in [k for k, tr in self.tracks.items() if t - tr.last_t > self.max_gap]:
            del self.tracks[tid]
        self._prune_duplicates(t)
        return [(tr, b) for tr, b in out if tr.id in self.tracks]

    def _merged(self, tr: Track, b: Blob, index: int, split: Splitter | None
                ) -> tuple[str, Blob | None]:
        """How ``tr`` relates to blob ``b``: "same" mover, its "part" of it, "covered" or
        "skip" (not its blob; it may take another).

        A person or cart passing right behind a sender is much bigger and faster; their flow
        regions touch and become one blob, whose (peak) motion is the passer-by's. An
        established track that meets a blob far bigger than its own extent therefore asks
        ``split`` for the pixels inside its own footprint that move unlike the rest of the
        blob. If they move like it, the track simply grew ("same"); if none are left and the
        track was not already moving with the intruder, it stands still behind the passer-by
        ("covered").
        """
        if split is None or tr.hits < self.merge_min_hits:
            return "same", None
        cap = max(self.merge_speed_factor * tr.v_peak, self.merge_min_speed)
        if _half_diagonal(b) <= self.merge_ratio * max(tr.extent, 1.0):
            if math.hypot(b.vx, b.vy) <= cap:
                return "same", None
            # Its own size, but far faster than it ever moved: a passer-by's limb or a
            # fragment of one in its reach, not this mover (which stays alive and may
            # still take a smaller blob).
            tr.last_t = max(tr.last_t, self._now)
            return "skip", None
        tx, ty = tr.centre
        r = max(tr.extent, 0.5 * self.t_t)
        box = (int(math.floor(tx - r)), int(math.floor(ty - r)),
               int(math.ceil(tx + r)) + 1, int(math.ceil(ty + r)) + 1)
        x, y, w, h = b.bbox
        if x >= box[2] or x + w <= box[0] or y >= box[3] or y + h <= box[1]:
            return "skip", None  # in reach, but off its footprint: not its blob
        moving = tr.last_frame >= index - 1
        own_v = (tr.blob.vx, tr.blob.vy) if moving else (0.0, 0.0)
        part, out_v = split(b, box, own_v, self.merge_min_pixels, cap)
        out_speed = math.hypot(*out_v)
        if log.isEnabledFor(logging.DEBUG):
            log.debug("track %d in a blob %.1fx its extent: own v (%.2f, %.2f), intruder v "
                      "(%.2f, %.2f), part %s", tr.id, _half_diagonal(b) / max(tr.extent, 1.0),
                      own_v[0], own_v[1], out_v[0], out_v[1],
                      None if part is None else f"n {part.n} v ({part.vx:.2f}, {part.vy:.2f})")
        if part is None:
            if moving and math.hypot(own_v[0] - out_v[0], own_v[1] - out_v[1]) \
                    <= 0.5 * out_speed:
                return "same", None
            return "covered", None
        if _same_motion((part.vx, part.vy), out_v):
            return "same", None
        return "part", part

    def _prune_duplicates(self, t: float) -> None:
        """Of two tracks closer than ``T_t``, keep the one with more hits.

        Two tracks on one mover take turns at its blob, and each collects only part of its
        strokes; the older one holds the longer history. A track that was told apart from a
        blob it merged with (within ``max_gap``) is another mover passing close by, not a
        duplicate.
        """
        if len(self.tracks) < 2:
            return
        trs = sorted(self.tracks.values(), key=lambda tr: -tr.hits)
        c = np.array([tr.centre for tr in trs])
        d2 = np.sum((c[:, None, :] - c[None, :, :]) ** 2, axis=2)
        close = np.triu(d2 <= self.t_t * self.t_t, k=1)
        if not close.any():
            return
        dead: set[int] = set()
        for i, j in zip(*np.nonzero(close), strict=True):
            if t - max(trs[i].merged_t, trs[j].merged_t) <= self.max_gap:
                continue
            if i not in dead:
                dead.add(int(j))
        for j in dead:
            del self.tracks[trs[j].id]

    def _reach(self, tr: Track) -> float:
        """Association radius: ``T_t`` plus the track's blob extent (half-diagonal).

        A big mover's flow centroid moves with whichever part of it is fastest (the wrist
        on a sideways stroke, the forearm on a down stroke), by up to its own size.
        """
        return self.t_t + tr.extent

    def _fragments(self, blobs: list[Blob], matched: list[Track]) -> set[int]:
        """The indices of ``blobs`` that are pieces of a mover already matched this frame:
        within a matched track's reach of its centre, or overlapping its blob's box.

        An arm's flow often splits into two blobs (tool and forearm); a second blob right
        next to a track that just got its blob must not start a rival track, or the two
        tracks take turns at the sender's blob and neither collects the whole cross.
        """
        if not blobs or not matched:
            return set()
        centres = [tr.centre for tr in matched]
        reaches = [self._reach(tr) for tr in matched]
        near = _near(centres, reaches, blobs)
        out: set[int] = set()
        for bi, b in enumerate(blobs):
            bx, by, bw, bh = b.bbox
            for ti in near[:, bi].nonzero()[0].tolist():
                tx, ty = centres[ti]
                if math.hypot(b.cx - tx, b.cy - ty) <= reaches[ti]:
                    out.add(bi)
                    break
            else:
                for tr in matched:
                    x, y, w, h = tr.blob.bbox
                    if bx < x + w and x < bx + bw and by < y + h and y < by + bh:
                        out.add(bi)
                        break
        return out

    def reset(self) -> None:
        """Forget every track (after a session, the receiver starts afresh)."""
        self.tracks.clear()
