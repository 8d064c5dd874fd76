"""Dense optical flow between consecutive grey frames: DIS (fast default) or Farneback.

One object per stream and per image size, so OpenCV's internal pyramids and buffers are
allocated once. The output is a float32 ``(H, W, 2)`` field in pixels per frame of the
image it was computed on (callers rescale if they downscaled).
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np

_DIS_PRESETS = {
    "ultrafast": cv2.DISOPTICAL_FLOW_PRESET_ULTRAFAST,
    "fast": cv2.DISOPTICAL_FLOW_PRESET_FAST,
    "medium": cv2.DISOPTICAL_FLOW_PRESET_MEDIUM,
}

#: Algorithms accepted by :class:`FlowEngine`.
METHODS = ("dis", "farneback")


class FlowConfigError(ValueError):
    """Unknown flow method or preset."""


class FlowEngine:
    """Computes dense flow ``prev -> curr`` with a reusable OpenCV object.

    ``dis_preset`` trades accuracy for speed (``ultrafast`` finds senders, ``fast`` or
    ``medium`` measure them); ``patch_stride`` overrides the preset's (a larger stride
    computes fewer patches: cheaper, coarser). Farneback is the seeds' method, kept for
    comparison.
    """

    def __init__(self, method: str = "dis", dis_preset: str = "ultrafast",
                 finest_scale: int | None = None, patch_stride: int | None = None) -> None:
        if method not in METHODS:
            raise FlowConfigError(f"unknown flow method {method!r} (expected one of {METHODS})")
        self.method = method
        self._dis: Any = None
        if method == "dis":
            if dis_preset not in _DIS_PRESETS:
                raise FlowConfigError(f"unknown DIS preset {dis_preset!r} "
                                      f"(expected one of {tuple(_DIS_PRESETS)})")
            self._dis = cv2.DISOpticalFlow.create(_DIS_PRESETS[dis_preset])
            if finest_scale is not None:
                self._dis.setFinestScale(int(finest_scale))
            if patch_stride:
                self._dis.setPatchStride(int(patch_stride))
        self._out: np.ndarray | None = None

    def compute(self, prev: np.ndarray, curr: np.ndarray) -> np.ndarray:
        """Flow from ``prev`` to ``curr`` (both uint8 grey, same shape)."""
        if self._out is None or self._out.shape[:2] != prev.shape[:2]:
            self._out = np.zeros(prev.shape[:2] + (2,), np.float32)
        if self._dis is not None:
            return self._dis.calc(prev, curr, self._out)
        return cv2.calcOpticalFlowFarneback(prev, curr, self._out, 0.5, 3, 15, 3, 5, 1.2, 0)
