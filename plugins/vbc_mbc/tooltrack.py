"""The sender's tool followed by its own texture (pyramidal Lucas-Kanade on a few corners).

Inside a session's window the sender's motion is read from dense flow over its blob. A
person or cart passing right behind the arm makes its flow region merge with the arm's,
and DIS's patches (8 px, about the tool's size at the window's working resolution) mix
the two: the blob then moves like the passer-by. The tool itself is in front and its
texture does not change, so corners on it, tracked frame to frame with a forward-backward
check, move exactly as the tool does whatever walks behind it. Their median displacement
is the sender's motion while enough of them agree; corners that drift onto the background
disagree with the others and are dropped, and the tracker is seeded again from the
sender's blob when too few are left.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .ofc import column_medians


@dataclass(frozen=True)
class ToolTrackParams:
    """Corner tracking in the window (full-resolution pixels)."""

    #: Corners kept on the tool (at most), and fewer than which it is seeded again.
    max_points: int = 16
    min_points: int = 4
    #: Lucas-Kanade window (px) and pyramid levels above the window's full-resolution image
    #: (0: none; the search starts from the last motion, so it need reach only its change).
    win: int = 7
    levels: int = 0
    #: A corner whose backward track misses its start by more than this (px) is lost.
    max_fb_error: float = 0.3
    #: Corners whose displacement differs from the median by more than this many px plus
    #: ``rel_tolerance`` of the median's length are not on the tool (dropped).
    abs_tolerance: float = 0.25
    rel_tolerance: float = 0.3
    #: Shi-Tomasi quality (fraction of the best corner's) and spacing of seeded corners.
    quality: float = 0.02
    min_distance: float = 2.0


class ToolTracker:
    """Corners on the sender's tool in one window, tracked from frame to frame."""

    def __init__(self, params: ToolTrackParams | None = None) -> None:
        self.p = params or ToolTrackParams()
        self.points: np.ndarray | None = None  # (N, 1, 2) float32, previous frame's
        #: Frames since the corners were seeded or tracked (moved by ``shift`` since).
        self.age = 0
        self._last_v = np.zeros(2, np.float32)
        w = self.p.win
        self._lk = {"winSize": (w, w), "maxLevel": self.p.levels,
                    "criteria": (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 20, 0.01)}

    @property
    def count(self) -> int:
        return 0 if self.points is None else len(self.points)

    def on_mask(self, mask: np.ndarray, sx: float = 1.0, sy: float = 1.0) -> bool:
        """Whether any corner lies on a non-zero pixel of ``mask``, whose pixels are
        ``sx`` x ``sy`` of the corners' (a downscaled mask)."""
        if self.points is None:
            return False
        h, w = mask.shape[:2]
        xy = self.points.reshape(-1, 2)
        x = np.clip((xy[:, 0] * sx).astype(np.intp), 0, w - 1)
        y = np.clip((xy[:, 1] * sy).astype(np.intp), 0, h - 1)
        return bool(mask[y, x].any())

    def shift(self, d: np.ndarray) -> None:
        """Move the corners by ``d`` px without tracking them (their motion is known)."""
        if self.points is not None:
            self._last_v = np.float32([d[0], d[1]])
            self.points = self.points + self._last_v
            self.age += 1

    def seed(self, image: np.ndarray, mask: np.ndarray) -> int:
        """Corners of ``image`` (uint8) inside ``mask`` (uint8, non-zero: the sender's
        moving pixels) replace the current ones; how many were found."""
        self.points = _corners(image, mask, self.p.max_points, self.p.quality,
                               self.p.min_distance)
        return self.count

    def track(self, prev: np.ndarray, cur: np.ndarray,
              expect: tuple[float, float] | None = None) -> np.ndarray | None:
        """The tool's displacement (px) from ``prev`` to ``cur``, or None when too few
        corners agree (the corners are then dropped: seed again).

        ``expect``: the displacement the corners must show (just seeded: the blob's flow),
        instead of their median; corners that do not are not on the tool.
        """
        pts = self.points
        if pts is None or len(pts) < self.p.min_points:
            self.points = None
            return None
        # From where the corners' last motion takes them: the search then needs to
        # reach only the change of motion, so few pyramid levels (coarse levels blur the
        # tool into whatever walks behind it).
        guess = pts + self._last_v if expect is None else pts + np.float32(expect)
        nxt, st, _ = cv2.calcOpticalFlowPyrLK(prev, cur, pts, guess,
                                              flags=cv2.OPTFLOW_USE_INITIAL_FLOW, **self._lk)
        back, st2, _ = cv2.calcOpticalFlowPyrLK(cur, prev, nxt, pts.copy(),  # written to
                                                flags=cv2.OPTFLOW_USE_INITIAL_FLOW, **self._lk)
        fb = np.abs(back - pts).reshape(-1, 2).max(axis=1)
        ok = (st.ravel() == 1) & (st2.ravel() == 1) & (fb <= self.p.max_fb_error)
        if int(ok.sum()) < self.p.min_points:
            self.points = None
            return None
        d = (nxt - pts).reshape(-1, 2)
        if expect is not None:  # a corner standing still must not pass for a slow tool
            ref = np.asarray(expect, np.float64)
            tol = self.p.rel_tolerance * float(np.hypot(*ref))
        else:
            ref = column_medians(d[ok])
            tol = self.p.abs_tolerance + self.p.rel_tolerance * float(np.hypot(*ref))
        ok &= np.hypot(d[:, 0] - ref[0], d[:, 1] - ref[1]) <= tol
        if int(ok.sum()) < self.p.min_points:
            self.points = None
            return None
        self.points = nxt[ok]
        self.age = 0
        v = column_medians(d[ok])
        self._last_v = v.astype(np.float32)
        if len(self.points) < self.p.max_points // 2:
            self._top_up(cur)
        return v.astype(np.float64)

    def _top_up(self, image: np.ndarray) -> None:
        """New corners among the surviving ones (their bounding box on ``image``), where
        the tool is: corners die at its rim, where what walks behind shows in their
        window. The next frame's agreement test drops those that are not on it; the old
        corners stay the majority."""
        pts = self.points
        assert pts is not None
        xy = pts.reshape(-1, 2)
        h, w = image.shape[:2]
        x0, y0 = np.floor(xy.min(axis=0)).astype(int)
        x1, y1 = np.ceil(xy.max(axis=0)).astype(int) + 1
        x0, y0, x1, y1 = max(0, x0), max(0, y0), min(w, x1), min(h, y1)
        if x1 - x0 < 2 or y1 - y0 < 2:
            return
        mask = np.zeros((h, w), np.uint8)
        mask[y0:y1, x0:x1] = 1
        for x, y in np.rint(xy).astype(int).tolist():  # not on top of a surviving corner
            cv2.circle(mask, (x, y), int(self.p.min_distance), 0, -1)
        new = _corners(image, mask, len(pts), self.p.quality, self.p.min_distance)
        if new is not None:
            self.points = np.concatenate([pts, new])


def _corners(image: np.ndarray, mask: np.ndarray, n: int, quality: float,
             min_distance: float) -> np.ndarray | None:
    """Shi-Tomasi corners of ``image`` inside ``mask`` ((N, 1, 2) float32, or None),
    computed on the mask's bounding box only (padded by the corner measure's reach, so the
    corners are those of the whole image): the tool is a small part of the window, and
    the measure over the whole window cost several times the tracking."""
    x, y, w, h = cv2.boundingRect(mask)
    if w == 0 or h == 0:
        return None
    pad = 4
    H, W = image.shape[:2]
    x0, y0 = max(0, x - pad), max(0, y - pad)
    x1, y1 = min(W, x + w + pad), min(H, y + h + pad)
    pts = cv2.goodFeaturesToTrack(image[y0:y1, x0:x1], n, quality, min_distance,
                                  mask=mask[y0:y1, x0:x1], blockSize=3)
    if pts is None:
        return None
    pts = pts.astype(np.float32)
    pts[..., 0] += x0
    pts[..., 1] += y0
    return pts
