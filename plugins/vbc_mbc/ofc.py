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
import math
from dataclasses import dataclass, field

import cv2
import numpy as np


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
        self.last_mask: np.ndarray | None = None
        self.last_labels: np.ndarray | None = None

    def extract(self, flow: np.ndarray, gate: np.ndarray | None = None,
                max_magnitude: float | None = None) -> list[Blob]:
        """Blobs of ``flow`` (float32 ``(H, W, 2)``), largest first.

        ``gate`` (uint8, same size, non-zero = allowed) restricts where motion may be: the
        decoder passes the pixels whose brightness really changed, because DIS invents
        sub-pixel flow on flat, noisy background. Pixels faster than ``max_magnitude``
        (px/frame) are left out: inside the window the decoder knows how fast a sender can
        possibly move, and people walking behind it move faster.
        """
        p = self.p
        fx, fy = flow[..., 0], flow[..., 1]
        mag = cv2.magnitude(fx, fy)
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
        n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        self.last_labels = labels
        if n <= 1:
            return []
        keep = np.flatnonzero(stats[1:, cv2.CC_STAT_AREA] >= p.min_area) + 1
        if keep.size == 0:
            return []
        idx = np.flatnonzero(labels.ravel())
        lab = labels.ravel()[idx]
        m = mag.ravel()[idx]
        use = m > p.floor
        idx, lab, m = idx[use], lab[use], m[use]
        vx = fx.ravel()[idx]
        vy = fy.ravel()[idx]
        if p.measure == "peak":
            idx, lab, m, vx, vy = self._peak(idx, lab, m, vx, vy, n)
        w = flow.shape[1]
        px = (idx % w).astype(np.float64)
        py = (idx // w).astype(np.float64)
        cnt = np.bincount(lab, minlength=n)
        s_m = np.bincount(lab, m, n)
        s_vx = np.bincount(lab, vx, n)
        s_vy = np.bincount(lab, vy, n)
        s_x = np.bincount(lab, m * px, n)
        s_y = np.bincount(lab, m * py, n)
        s_cos = np.bincount(lab, vx / m, n)
        s_sin = np.bincount(lab, vy / m, n)
        blobs = []
        for k in keep:
            c = cnt[k]
            if c == 0:
                continue
            x, y, bw, bh, area = (int(v) for v in stats[k])
            blobs.append(Blob(
                cx=float(s_x[k] / s_m[k]), cy=float(s_y[k] / s_m[k]), area=area,
                magnitude=float(s_m[k] / c), angle=float(math.atan2(s_sin[k], s_cos[k])),
                vx=float(s_vx[k] / c), vy=float(s_vy[k] / c), bbox=(x, y, bw, bh), n=int(c)))
        blobs.sort(key=lambda b: -b.area)
        return blobs

    def _peak(self, idx: np.ndarray, lab: np.ndarray, m: np.ndarray, vx: np.ndarray,
              vy: np.ndarray, n: int) -> tuple[np.ndarray, ...]:
        """Keep, per blob, the pixels moving at least ``peak_fraction`` of its 90th percentile."""
        order = np.lexsort((m, lab))
        lab_s, m_s = lab[order], m[order]
        starts = np.searchsorted(lab_s, np.arange(n))
        ends = np.searchsorted(lab_s, np.arange(n), side="right")
        counts = ends - starts
        q = np.zeros(n)
        has = counts > 0
        pos = starts[has] + np.floor(0.9 * (counts[has] - 1)).astype(np.int64)
        q[has] = m_s[pos]
        sel = m >= self.p.peak_fraction * q[lab]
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
    #: Free slot for the decoder's per-track state (its shift detector, history...).
    state: dict = field(default_factory=dict)

    @property
    def centre(self) -> tuple[float, float]:
        s = self.kf.statePost
        return float(s[0, 0]), float(s[1, 0])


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
    """Greedy nearest-centre association of blobs to tracks within ``T_t`` pixels.

    A blob whose bounding box contains a track's centre also matches it: the centroid of a
    whole arm jumps when a different part of it moves (down strokes vs sideways strokes).

    A track survives ``max_gap`` seconds without a blob (a sender dwells motionless at every
    corner, so its blob vanishes for a few frames); it does not coast on its velocity
    meanwhile, because a dwelling sender does not move.
    """

    def __init__(self, t_t: float = 22.5, max_gap: float = 1.0, max_tracks: int = 64) -> None:
        self.t_t = float(t_t)
        self.max_gap = float(max_gap)
        self.max_tracks = int(max_tracks)
        self.tracks: dict[int, Track] = {}
        self._ids = itertools.count(1)

    def update(self, blobs: list[Blob], t: float, index: int) -> list[tuple[Track, Blob]]:
        """Associate this frame's blobs; returns the (track, blob) pairs updated or created."""
        pairs: list[tuple[float, int, int]] = []
        tracks = list(self.tracks.values())
        for ti, tr in enumerate(tracks):
            tx, ty = tr.centre
            for bi, b in enumerate(blobs):
                dist = math.hypot(b.cx - tx, b.cy - ty)
                x, y, w, h = b.bbox
                inside = x <= tx < x + w and y <= ty < y + h
                if dist <= self.t_t or inside:
                    # Big blobs win over small noise specks that happen to sit closer.
                    pairs.append((dist / math.sqrt(max(b.n, 1)), ti, bi))
        pairs.sort()
        used_t: set[int] = set()
        used_b: set[int] = set()
        out: list[tuple[Track, Blob]] = []
        for _, ti, bi in pairs:
            if ti in used_t or bi in used_b:
                continue
            used_t.add(ti)
            used_b.add(bi)
            tr, b = tracks[ti], blobs[bi]
            tr.kf.predict()
            tr.kf.correct(np.array([[b.cx], [b.cy]], np.float32))
            tr.last_frame, tr.last_t, tr.blob = index, t, b
            tr.hits += 1
            out.append((tr, b))
        for bi, b in enumerate(blobs):
            if bi in used_b:
                continue
            if len(self.tracks) >= self.max_tracks:
                # Full: the least confirmed, stalest track makes room (noise blobs must
                # never lock a real sender out).
                stale = min(self.tracks.values(), key=lambda tr: (tr.hits, tr.last_t))
                if stale.last_t >= t:
                    continue
                del self.tracks[stale.id]
            tr = Track(id=next(self._ids), kf=_kalman(b.cx, b.cy), last_frame=index,
                       last_t=t, blob=b)
            self.tracks[tr.id] = tr
            out.append((tr, b))
        for tid in [k for k, tr in self.tracks.items() if t - tr.last_t > self.max_gap]:
            del self.tracks[tid]
        return out

    def reset(self) -> None:
        """Forget every track (after a session, the receiver starts afresh)."""
        self.tracks.clear()
