"""Change gate: where did the image really change over the last few frames?

DIS invents sub-pixel flow on flat, noisy background (a webcam's shot noise, JPEG blocks):
at 5 m the sender moves about half a pixel per frame, no more than that invented flow.
Brightness differences over ``lag`` frames grow with the sender's displacement while the
noise does not, so "changed by more than ``k`` noise sigmas" is a cheap, lighting-adaptive
mask that keeps real movers and drops the noise. The noise sigma is estimated robustly
(clipped standard deviation of a pixel subsample of the difference) from the frames themselves.
"""

from __future__ import annotations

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
            self.noise = estimate_noise(frame, old, self.min_noise)
        diff = cv2.absdiff(frame, old).astype(np.float32)
        smooth = cv2.GaussianBlur(diff, (0, 0), 1.0)
        gate = (smooth > self.k * self.noise).view(np.uint8)
        if self._kernel is not None:
            gate = cv2.dilate(gate, self._kernel)
        return gate


def estimate_noise(a: np.ndarray, b: np.ndarray, floor: float = 0.3) -> float:
    """Sigma of the difference of two mostly static frames, movers excluded.

    The standard deviation of a pixel subsample, twice clipped at 3 sigma: unlike a median
    it is not quantised to whole grey levels, and the clipping drops whatever moved.
    """
    d = cv2.subtract(a[::3, ::3], b[::3, ::3], dtype=cv2.CV_32F)
    sigma = float(cv2.meanStdDev(d)[1][0, 0])
    for _ in range(2):
        # (OpenCV's masked standard deviation: a third of numpy's time on a window's
        # subsample, where the per-call overhead is the cost)
        keep = (np.abs(d) <= 3.0 * sigma + 0.5).view(np.uint8)
        if cv2.countNonZero(keep) < 16:
            break
        sigma = float(cv2.meanStdDev(d, mask=keep)[1][0, 0])
    return max(floor, sigma)
