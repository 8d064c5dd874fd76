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
        fx, fy = cv2.split(flow)  # contiguous planes: magnitude and ravel() copy nothing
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
    #: Half-diagonal of the track's blobs (px), slowly forgetting: the last blob of a
    #: stroke is often a small remnant, which must not shrink the association reach.
    extent: float = 0.0
    #: Free slot for the decoder's per-track state (its shift detector, history...).
    state: dict = field(default_factory=dict)

    @property
    def centre(self) -> tuple[float, float]:
        s = self.kf.statePost
        return float(s[0, 0]), float(s[1, 0])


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
            reach = self._reach(tr)
            for bi, b in enumerate(blobs):
                dist = math.hypot(b.cx - tx, b.cy - ty)
                x, y, w, h = b.bbox
                inside = x <= tx < x + w and y <= ty < y + h
                if dist <= reach or inside:
                    # The biggest blob in reach wins: a noise speck sitting right on the
                    # track's centre must not steal the arm, whose centroid jumps. Of two
                    # tracks reaching it, the older wins: a second track on another part
                    # of the same arm must not take the sender's history over.
                    pairs.append((-b.n, -tr.hits, dist, ti, bi))
        pairs.sort()
        used_t: set[int] = set()
        used_b: set[int] = set()
        out: list[tuple[Track, Blob]] = []
        for _, _, _, ti, bi in pairs:
            if ti in used_t or bi in used_b:
                continue
            used_t.add(ti)
            used_b.add(bi)
            tr, b = tracks[ti], blobs[bi]
            tr.kf.predict()
            tr.kf.correct(np.array([[b.cx], [b.cy]], np.float32))
            tr.last_frame, tr.last_t, tr.blob = index, t, b
            tr.extent = max(_half_diagonal(b), 0.97 * tr.extent)
            tr.hits += 1
            out.append((tr, b))
        matched = [tr for tr, _ in out]
        for bi, b in enumerate(blobs):
            if bi in used_b or self._fragment(b, matched):
                continue
            if len(self.tracks) >= self.max_tracks:
                # Full: the least confirmed, stalest track makes room (noise blobs must
                # never lock a real sender out).
                stale = min(self.tracks.values(), key=lambda tr: (tr.hits, tr.last_t))
                if stale.last_t >= t:
                    continue
                del self.tracks[stale.id]
            tr = Track(id=next(self._ids), kf=_kalman(b.cx, b.cy), last_frame=index,
                       last_t=t, blob=b, extent=_half_diagonal(b))
            self.tracks[tr.id] = tr
            out.append((tr, b))
        for tid in [k for k, tr in self.tracks.items() if t - tr.last_t > self.max_gap]:
            del self.tracks[tid]
        self._prune_duplicates()
        return [(tr, b) for tr, b in out if tr.id in self.tracks]

    def _prune_duplicates(self) -> None:
        """Of two tracks closer than ``T_t``, keep the one with more hits.

        Two tracks on one mover take turns at its blob, and each collects only part of its
        strokes; the older one holds the longer history.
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

    def _fragment(self, b: Blob, matched: list[Track]) -> bool:
        """Whether ``b`` is a piece of a mover already matched this frame.

        An arm's flow often splits into two blobs (tool and forearm); a second blob right
        next to a track that just got its blob must not start a rival track, or the two
        tracks take turns at the sender's blob and neither collects the whole cross.
        """
        for tr in matched:
            x, y, w, h = tr.blob.bbox
            tx, ty = tr.centre
            if math.hypot(b.cx - tx, b.cy - ty) <= self._reach(tr):
                return True
            bx, by, bw, bh = b.bbox
            if bx < x + w and x < bx + bw and by < y + h and y < by + bh:
                return True
        return False

    def reset(self) -> None:
        """Forget every track (after a session, the receiver starts afresh)."""
        self.tracks.clear()
