"""Paint the LED over with the view from just before it lit, moved along with the LED.

The LED rides on the end effector, so whatever it hides moves with it. Holding the hidden
pixels still (the ``hold`` fill) leaves a patch standing on a moving tool: the optical flow
reads no motion there, and a stroke's worth of drift as the patch is let go. At 4-5 m the
LED's mask covers most of the tool itself, which is where the motion channel measures.

So the masked pixels are taken from the last unlit view (the reference), translated by how
far the LED has moved since: ``D = c_now - c_ref``. ``c_now`` is the LED's core centroid in
this frame (brightest-channel pixels at or above ``core_v`` inside the mask, weighted by how
far above). ``c_ref``, where the LED was when the reference was seen, is unknown (it was
dark): it is the first lit position less one frame of the LED's velocity, from where it was
last seen lit (at most ``max_gap`` frames ago, within ``track_radius`` px); else the first
lit frame holds still. Every frame of a lit run is painted from the same reference, so
interpolation never blurs it frame after frame.

Measured on the 130 scenes of the hybrid benchmark, motion channel, blob mask: replayed on
cached grey frames, ``hold`` 114 read right, a chain of one-frame moves 116 (bilinear blur
builds up), ``follow`` 120, without the first frame's velocity 117, a bloom-weighted
centroid 110; the benchmark itself, ``hold`` 114 (session 5), ``follow`` 116.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(eq=False)
class _Run:
    """One LED seen lit in consecutive frames, painted from one reference view."""

    ref: np.ndarray
    ref_xy: tuple[float, float]
    xy: tuple[float, float]
    index: int


class FollowFill:
    """Motion-compensated hold fill for the hybrid decoder's LED mask (module docstring)."""

    def __init__(self, core_v: int = 230, max_gap: int = 12, track_radius: float = 48.0
                 ) -> None:
        self.core_v = int(core_v)
        self.max_gap, self.track_radius = int(max_gap), float(track_radius)
        self._runs: list[_Run] = []
        #: Where lit runs were last seen when they ended: ``(index, x, y)``.
        self._ended: list[tuple[int, float, float]] = []

    def set_core_level(self, level: float) -> None:
        """Follow the light decoder's core threshold (its levels, calibrated on the session)."""
        self.core_v = max(1, min(255, int(math.ceil(level))))

    def centre(self, frame: np.ndarray, mask: np.ndarray,
               box: tuple[int, int, int, int]) -> tuple[float, float] | None:
        """The LED's core centroid inside ``mask`` within ``box`` (None: no core there)."""
        x0, y0, x1, y1 = box
        patch = frame[y0:y1, x0:x1]
        v = patch.max(axis=2) if patch.ndim == 3 else patch
        w = cv2.subtract(v, self.core_v - 1)  # saturating: 0 below the core level
        w = cv2.bitwise_and(w, w, mask=mask[y0:y1, x0:x1])
        m = cv2.moments(w)
        if m["m00"] <= 0:
            return None
        return x0 + m["m10"] / m["m00"], y0 + m["m01"] / m["m00"]

    def unlit(self) -> None:
        """A frame with nothing masked: every run ends."""
        self._end(self._runs)
        self._runs = []

    def _end(self, runs: list[_Run]) -> None:
        self._ended = (self._ended + [(r.index, r.xy[0], r.xy[1]) for r in runs])[-16:]

    def _start(self, xy: tuple[float, float], prev: np.ndarray, index: int) -> _Run:
        """A new run from the previous cleaned view, its LED position back-dated a frame."""
        vx = vy = 0.0
        best = None
        for i, x, y in self._ended:
            gap = index - i
            dist = math.hypot(xy[0] - x, xy[1] - y)
            if 0 < gap <= self.max_gap and dist <= self.track_radius and (
                    best is None or dist < best[0]):
                best = (dist, gap, x, y)
        if best is not None:
            _, gap, x, y = best
            vx, vy = (xy[0] - x) / gap, (xy[1] - y) / gap
        return _Run(prev, (xy[0] - vx, xy[1] - vy), xy, index)

    def paint(self, out: np.ndarray, frame: np.ndarray, mask: np.ndarray,
              boxes: list[tuple[int, int, int, int]], prev: np.ndarray, index: int) -> None:
        """Paint ``mask``'s pixels in ``out`` (a copy of ``frame``); ``prev`` is the previous
        cleaned frame (kept by reference as a run's view: it must not change later)."""
        h, w = frame.shape[:2]
        runs: list[_Run] = []
        for box in boxes:
            x0, y0, x1, y1 = box
            sel = mask[y0:y1, x0:x1] > 0
            xy = self.centre(frame, mask, box)
            if xy is None:  # no core to follow: hold still
                out[y0:y1, x0:x1][sel] = prev[y0:y1, x0:x1][sel]
                continue
            run = self._continuing(xy, index, runs)
            if run is None:
                run = self._start(xy, prev, index)
            elif run in self._runs:
                self._runs.remove(run)
            if run not in runs:
                runs.append(run)
            run.xy, run.index = xy, index
            dx, dy = xy[0] - run.ref_xy[0], xy[1] - run.ref_xy[1]
            e = int(math.ceil(max(abs(dx), abs(dy)))) + 2
            rx0, ry0 = max(x0 - e, 0), max(y0 - e, 0)
            rx1, ry1 = min(x1 + e, w), min(y1 + e, h)
            shift = np.float32([[1, 0, dx], [0, 1, dy]])
            moved = cv2.warpAffine(run.ref[ry0:ry1, rx0:rx1], shift, (rx1 - rx0, ry1 - ry0),
                                   flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
            out[y0:y1, x0:x1][sel] = moved[y0 - ry0:y1 - ry0, x0 - rx0:x1 - rx0][sel]
        self._end(self._runs)  # runs no box continued
        self._runs = runs

    def _continuing(self, xy: tuple[float, float], index: int, found: list[_Run]
                    ) -> _Run | None:
        """The run nearest ``xy`` within ``track_radius``: lit in the frame before, or
        already matched in this one (two boxes of one LED, as the light mask may give)."""
        best, best_d = None, self.track_radius
        for r in self._runs + found:
            d = math.hypot(xy[0] - r.xy[0], xy[1] - r.xy[1])
            if index - 1 <= r.index <= index and d <= best_d:
                best, best_d = r, d
        return best
