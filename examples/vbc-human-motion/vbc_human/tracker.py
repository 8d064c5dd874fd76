"""Where the held marker is: the centroid of its colour near its last position.

A person sends by tracing the circle with a small, saturated-colour object in the hand (a
ball or a marker cap; orange by default). Its image is found by colour (hue window, high
saturation: skin shares the hue but not the saturation) inside a window around the last
position, and its position is the mask's centroid: an absolute measurement, so the track
neither drifts nor depends on the arm and body, which move too but are not marker-coloured.
When the window has lost it (a fast move, a jump of the tracker), or the tracked blob has
not moved for a long time, the marker is looked for over the whole search region among the
blobs that are not part of the static scene (a running average of the colour mask tells
an orange poster from a marker that moves) and the track jumps there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np


@dataclass
class TrackPoint:
    """The marker at one frame: position (px), whether it was seen, its area (px)."""

    x: float
    y: float
    seen: bool
    area: float


class MarkerTracker:
    """Stateful: feed BGR frames in order with :meth:`update`."""

    def __init__(self, width: int, height: int, *, hue: tuple[int, int] = (5, 25),
                 min_saturation: int = 150, min_value: int = 50, window_px: float = 40.0,
                 min_area: float = 2.0, static_after: int = 45, bg_rate: float = 0.02):
        self.width, self.height = int(width), int(height)
        self.lo = np.array([hue[0], min_saturation, min_value], np.uint8)
        self.hi = np.array([hue[1], 255, 255], np.uint8)
        self.window_px, self.min_area = float(window_px), float(min_area)
        self.static_after, self.bg_rate = int(static_after), float(bg_rate)
        self._bg = np.zeros((self.height, self.width), np.float32)
        self._still = 0
        self._anchor: tuple[float, float] | None = None
        self.pos: tuple[float, float] | None = None
        #: Pixel box (x0, y0, x1, y1) the marker is looked for in; None = the whole frame.
        self.region: tuple[int, int, int, int] | None = None

    def set_region(self, centre: tuple[float, float] | None, radius: float = 0.0) -> None:
        """Look only in a square around ``centre`` (None: the whole frame)."""
        if centre is None:
            self.region = None
            return
        x0, y0 = max(0, int(centre[0] - radius)), max(0, int(centre[1] - radius))
        x1 = min(self.width, int(centre[0] + radius) + 1)
        y1 = min(self.height, int(centre[1] + radius) + 1)
        self.region = (x0, y0, x1, y1) if x1 > x0 and y1 > y0 else None

    def update(self, frame: np.ndarray) -> TrackPoint | None:
        """Find the marker in one frame; None until it has first been seen."""
        mask = cv2.inRange(cv2.cvtColor(frame, cv2.COLOR_BGR2HSV), self.lo, self.hi)
        found = None
        if self.pos is not None:
            w = self.window_px
            found = self._centroid(mask, (self.pos[0] - w, self.pos[1] - w,
                                          self.pos[0] + w + 1, self.pos[1] + w + 1),
                                   near=(self.pos[0], self.pos[1]))
        if found is None or self._still >= self.static_after:
            moving = np.where(self._bg < 0.15, mask, 0).astype(np.uint8)
            jump = self._centroid(moving, self.region or (0, 0, self.width, self.height))
            if jump is not None and (found is None or math.dist(jump[:2], found[:2]) > 3.0):
                found = jump
                self._still = 0
        cv2.accumulateWeighted(mask, self._bg, self.bg_rate / 255.0)
        if found is None:
            if self.pos is None:
                return None
            return TrackPoint(self.pos[0], self.pos[1], False, 0.0)
        x, y, area = found
        self.pos = (x, y)
        if self._anchor is None or math.dist(self._anchor, self.pos) > 1.5:
            self._anchor, self._still = self.pos, 0
        else:
            self._still += 1
        return TrackPoint(x, y, True, area)

    def _centroid(self, mask: np.ndarray, box: tuple[float, float, float, float],
                  near: tuple[float, float] | None = None) -> tuple[float, float, float] | None:
        """Centroid of the marker-coloured blob in ``box``: the largest one, weighted
        towards ``near`` (stray marker-coloured pixels must not pull the centroid)."""
        x0, y0 = max(0, int(box[0])), max(0, int(box[1]))
        x1, y1 = min(self.width, int(box[2])), min(self.height, int(box[3]))
        if self.region is not None:
            rx0, ry0, rx1, ry1 = self.region
            x0, y0, x1, y1 = max(x0, rx0), max(y0, ry0), min(x1, rx1), min(y1, ry1)
        if x1 <= x0 or y1 <= y0:
            return None
        crop = mask[y0:y1, x0:x1]
        n, labels, stats, cents = cv2.connectedComponentsWithStats(crop, connectivity=8)
        if n <= 1:
            return None
        score = stats[1:, cv2.CC_STAT_AREA].astype(np.float64)
        if near is not None:
            dist = np.hypot(cents[1:, 0] + x0 - near[0], cents[1:, 1] + y0 - near[1])
            score = score / (1.0 + (dist / max(1.0, 0.25 * self.window_px)) ** 2)
        k = 1 + int(np.argmax(score))
        if stats[k, cv2.CC_STAT_AREA] < self.min_area:
            return None
        m = cv2.moments((labels == k).astype(np.uint8), binaryImage=True)
        if m["m00"] < self.min_area:
            return None
        return (x0 + m["m10"] / m["m00"], y0 + m["m01"] / m["m00"], float(m["m00"]))
