"""Cheap synthetic clips: an orange marker following a path over a grey, noisy wall."""

from __future__ import annotations

import cv2
import numpy as np
from vbc_mbc.encoder import Trajectory


def marker_frames(path: Trajectory, *, px_per_m: float = 300.0, size: tuple[int, int] = (320, 240),
                  fps: float = 30.0, lead_s: float = 0.5, tail_s: float = 0.5,
                  radius_px: float = 5.0, hide: tuple[float, float] | None = None, seed: int = 0):
    """Yield ``(index, t, frame)``; the marker is hidden during clip times ``hide``."""
    w, h = size
    rng = np.random.default_rng(seed)
    base = np.full((h, w, 3), 128, np.uint8)
    noise = np.round(rng.normal(0.0, 2.0, (5, h, w, 3))).astype(np.int16)  # reused, cheap
    n = int((lead_s + path.duration + tail_s) * fps) + 1
    for i in range(n):
        t = i / fps
        frame = base.copy()
        if hide is None or not hide[0] <= t <= hide[1]:
            x, y = path.position(t - lead_s + float(path.t[0]))
            c = (int(round((w / 2 + x * px_per_m) * 16)), int(round((h / 2 - y * px_per_m) * 16)))
            cv2.circle(frame, c, int(radius_px * 16), (40, 140, 235), -1, cv2.LINE_AA, 4)
        yield i, t, np.clip(frame + noise[i % len(noise)], 0, 255).astype(np.uint8)
