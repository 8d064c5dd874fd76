"""Change gate: where did the image really change over the last few frames?

DIS invents sub-pixel flow on flat, noisy background (a webcam's shot noise, JPEG blocks):
at 5 m the sender moves about half a pixel per frame, no more than that invented flow.
Brightness differences over ``lag`` frames grow with the sender's displacement while the
noise does not, so "changed by more than ``k`` noise sigmas" is a cheap, lighting-adaptive
mask that keeps real movers and drops the noise. The noise sigma is estimated from the
frames themselves: once per session window by :func:`estimate_noise` (robust to a mover
filling much of the frame), on every search frame by :func:`clipped_noise`.
"""

from __future__ import annotations

import math
from collections import deque

import cv2
import numpy as np


class ChangeGate:
    """Feed blurred grey frames in order; get a uint8 0/1 mask of changed pixels (or None).

    A pixel changed when its smoothed absolute difference to the frame ``lag`` steps back
    exceeds ``k`` noise sigmas of a frame difference.
    """

    def __init__(self, lag: int = 3, k: float = 2.0, dilate: int = 5,
                 noise: float | None = None, min_noise: float = 0.3) -> None:
        if lag < 1:
            raise ValueError(f"gate lag must be >= 1 frame, got {lag}")
        self.lag = int(lag)
        self.k = float(k)
        self.min_noise = float(min_noise)
        #: Fixed noise sigma (of a frame difference), or None to estimate every frame.
        self.fixed_noise = noise
        self.noise = noise if noise is not None else 0.0
        self._frames: deque[np.ndarray] = deque(maxlen=self.lag + 1)
        self._kernel = (cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (dilate, dilate))
                        if dilate > 1 else None)

    def reset(self) -> None:
        """Forget the frame history (a new window or a new stream)."""
        self._frames.clear()

    def update(self, frame: np.ndarray) -> np.ndarray | None:
        """Add ``frame``; the gate against the frame ``lag`` steps back, once there is one."""
        self._frames.append(frame)
        if len(self._frames) <= self.lag:
            return None
        old = self._frames[0]
        if self.fixed_noise is None:
            self.noise = clipped_noise(frame, old, self.min_noise)
        diff = cv2.absdiff(frame, old).astype(np.float32)
        smooth = cv2.GaussianBlur(diff, (0, 0), 1.0)
        gate = (smooth > self.k * self.noise).view(np.uint8)
        if self._kernel is not None:
            gate = cv2.dilate(gate, self._kernel)
        return gate


def estimate_noise(a: np.ndarray, b: np.ndarray, floor: float = 0.3, tile: int = 8) -> float:
    """Sigma of the difference of two mostly static frames, movers excluded.

    The median of the variances of ``tile`` x ``tile`` px tiles of a pixel subsample (every
    3rd pixel of a large image, every pixel of a small one), refined by the standard
    deviation of the pixels within 3 sigma of it. A mover raises only its own tiles' variance,
    so it is left out even when it fills a large part of the frame: a person walking past a
    sender at 1 m did, and a clipped standard deviation of the whole subsample started
    from the movers' spread and stayed 2-5x too high (in one frame of ten on the bench's
    two-lane clips at 1 m), which gated a dim sender's tool out of the window. Not quantised
    to whole grey levels, unlike a median of absolute differences.
    """
    step = 3 if min(a.shape[:2]) >= 240 else 1
    d = cv2.subtract(a[::step, ::step], b[::step, ::step], dtype=cv2.CV_32F)
    h, w = d.shape[:2]
    ny, nx = max(1, h // tile), max(1, w // tile)
    th, tw = h // ny, w // nx
    tiles = d[:ny * th, :nx * tw].reshape(ny, th, nx, tw)
    sigma = math.sqrt(float(np.median(tiles.var(axis=(1, 3)))))
    keep = (np.abs(d) <= 3.0 * sigma + 0.5).view(np.uint8)
    if cv2.countNonZero(keep) >= 16:
        # (OpenCV's masked standard deviation: a third of numpy's time on a window's
        # subsample, where the per-call overhead is the cost)
        sigma = float(cv2.meanStdDev(d, mask=keep)[1][0, 0])
    return max(floor, sigma)


def clipped_noise(a: np.ndarray, b: np.ndarray, floor: float = 0.3) -> float:
    """Sigma of a frame difference as the standard deviation of a pixel subsample, twice
    clipped at 3 sigma: the search gate's per-frame estimate.

    A mover filling much of the frame keeps it too high (see :func:`estimate_noise`), which
    tightens the search gate exactly while a large passer-by is in view; measured, the
    search opened fewer sessions with the robust estimate (bench two-lane clips at 1-2 m:
    18 messages of 52 against 24), so it keeps this one.
    """
    d = cv2.subtract(a[::3, ::3], b[::3, ::3], dtype=cv2.CV_32F)
    sigma = float(cv2.meanStdDev(d)[1][0, 0])
    for _ in range(2):
        keep = (np.abs(d) <= 3.0 * sigma + 0.5).view(np.uint8)
        if cv2.countNonZero(keep) < 16:
            break
        sigma = float(cv2.meanStdDev(d, mask=keep)[1][0, 0])
    return max(floor, sigma)
