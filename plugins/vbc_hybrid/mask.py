"""Suppress the LED's flicker in a frame before optical flow sees it.

The LED rides on the end effector, so its on/off steps are the brightest, closest "motion" in
the flow's view. Three ways to find it, each returning a uint8 mask (255 = LED) and its boxes,
which the hybrid decoder paints over (by default with the view from before the LED lit,
moved with the LED: :mod:`vbc_hybrid.follow`; else held still, or :func:`fill_masked`'s
blur of the surroundings):

* :class:`LightMasker` (the default): the LED's glow around the lights the light decoder
  already found, in this frame and the next (the motion channel runs a frame behind).

* :class:`BlobMasker`: the LED's blob as the light decoder sees it -- a blown-out core
  (brightest channel >= ``core_v``) with LED-coloured bloom around it -- dilated by a margin.
* :class:`FlickerMasker`: a temporal FFT over the last ``frames`` grey frames at reduced
  resolution; pixels whose amplitude in the high-frequency bins (>= ``min_hz``) exceeds
  ``min_amplitude`` grey levels flicker, as an LED does and a moving surface rarely does.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from vbc_lbc.bloom import bloom_kernel, bloom_touches

from vbc_core.params import ParamError


class MaskError(ParamError):
    """Bad masking or hybrid decoder parameters (unknown method, sizes out of range)."""


MASK_METHODS = ("light", "blob", "fft", "none")


def fill_masked(frame: np.ndarray, mask: np.ndarray, boxes: list[tuple[int, int, int, int]],
                radius: int) -> None:
    """Paint masked pixels of ``frame`` in place with a normalised blur of their surroundings.

    Only the ``boxes`` (x0, y0, x1, y1) are touched, so the cost follows the LED's size. The
    blur window spans the masked part, so even its middle sees unmasked pixels.
    """
    h, w = frame.shape[:2]
    for x0, y0, x1, y1 in boxes:
        x0, y0 = max(x0 - radius, 0), max(y0 - radius, 0)
        x1, y1 = min(x1 + radius, w), min(y1 + radius, h)
        if x1 <= x0 or y1 <= y0:
            continue
        roi = frame[y0:y1, x0:x1]
        m = mask[y0:y1, x0:x1]
        sel = m > 0
        keep = (~sel).astype(np.float32)
        if not keep.any():
            continue
        _, _, mw, mh = cv2.boundingRect(m)  # the window just reaches past the masked part
        k = 2 * (max(mw, mh) // 2) + 3
        wsum = cv2.boxFilter(keep, -1, (k, k), normalize=False,
                             borderType=cv2.BORDER_CONSTANT)
        src = roi.astype(np.float32) * keep[..., None]
        acc = cv2.boxFilter(src, -1, (k, k), normalize=False, borderType=cv2.BORDER_CONSTANT)
        fill = acc / np.maximum(wsum, 1e-3)[..., None]
        roi[sel] = np.clip(fill[sel], 0, 255).astype(np.uint8)


class BlobMasker:
    """The LED's saturated core plus coloured bloom, found anew in every frame."""

    def __init__(self, hue_ranges: tuple[tuple[int, int], ...] = ((0, 12), (168, 179)),
                 core_v: int = 230, s_min: int = 60, v_min: int = 100,
                 max_core_area: int = 600, min_color_px: int = 3, margin_px: int = 3,
                 max_candidates: int = 6, max_core_side: int = 24, bloom_px: int = 2) -> None:
        if margin_px < 0 or max_core_area < 1:
            raise MaskError("margin_px must be >= 0 and max_core_area >= 1")
        self.hue_ranges, self.core_v, self.s_min, self.v_min = hue_ranges, core_v, s_min, v_min
        self.max_core_area, self.min_color_px = max_core_area, min_color_px
        self.margin = int(margin_px)
        self._kernel = cv2.getStructuringElement(
            cv2.MORPH_ELLIPSE, (2 * self.margin + 1, 2 * self.margin + 1))
        self.max_candidates, self.max_core_side = int(max_candidates), int(max_core_side)
        if bloom_px < 1:
            raise MaskError("bloom_px must be >= 1")
        self._bloom_kernel = bloom_kernel(int(bloom_px))
        self._mask: np.ndarray | None = None
        self._core = np.empty((0, 0), np.uint8)
        self._zero, self._below = (0, 0, 0), (max(int(core_v) - 1, 0),) * 3
        self._dirty = False

    def set_core_level(self, level: float) -> None:
        """Follow the light decoder's core threshold (its levels, calibrated on the session's
        own signal: in dim light the LED's core never reaches the default 230)."""
        self.core_v = max(1, min(255, int(math.ceil(level))))
        self._below = (self.core_v - 1,) * 3

    def find(self, frame: np.ndarray) -> tuple[np.ndarray, list[tuple[int, int, int, int]]]:
        """The LED mask of ``frame`` (BGR uint8) and the boxes it covers."""
        h, w = frame.shape[:2]
        if self._mask is None or self._mask.shape != (h, w):
            self._mask = np.zeros((h, w), np.uint8)
            self._core = np.empty((h, w), np.uint8)
        mask = self._mask
        if self._dirty:
            mask[...] = 0
            self._dirty = False
        # the core is the brightest channel at its peak (HSV's V): a small, far LED blurred by
        # the lens stays saturated in its own colour's channel while its grey level does not.
        # V >= core_v is "not every channel below core_v": one range test and an inversion
        # in place (measured: 6x faster than splitting the channels and taking their maximum)
        cv2.inRange(frame, self._zero, self._below, dst=self._core)
        cv2.bitwise_not(self._core, dst=self._core)
        if not cv2.countNonZero(self._core):
            return mask, []
        contours, _ = cv2.findContours(self._core, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        rects = []
        for c in contours:
            x, y, bw, bh = cv2.boundingRect(c)
            # an LED's core is a compact disc: not a lamp, a white wall or a long bright edge
            if (bw * bh > self.max_core_area or max(bw, bh) > self.max_core_side
                    or max(bw, bh) > 3 * min(bw, bh) + 2):
                continue
            rects.append((x, y, bw, bh))
        # biggest cores first: specks of white texture are many and tiny, the LED's is not
        rects.sort(key=lambda r: -r[2] * r[3])
        boxes = []
        grow = 2 * self.margin + 4  # the bloom reaches a few core radii out
        for x, y, bw, bh in rects[: self.max_candidates]:
            r = max(bw, bh)
            x0, y0 = max(x - r - grow, 0), max(y - r - grow, 0)
            x1, y1 = min(x + bw + r + grow, w), min(y + bh + r + grow, h)
            hsv = cv2.cvtColor(frame[y0:y1, x0:x1], cv2.COLOR_BGR2HSV)
            colour = np.zeros(hsv.shape[:2], np.uint8)
            for lo, hi in self.hue_ranges:
                colour |= cv2.inRange(hsv, (lo, self.s_min, self.v_min), (hi, 255, 255))
            if cv2.countNonZero(colour) < self.min_color_px:
                continue  # white, not the LED's colour
            # ...touching the core, as the light decoder requires
            core = self._core[y0:y1, x0:x1]
            blob = np.zeros_like(core)
            blob[y - y0:y - y0 + bh, x - x0:x - x0 + bw] = core[y - y0:y - y0 + bh,
                                                                x - x0:x - x0 + bw]
            if not bloom_touches(colour, blob, self._bloom_kernel, self.min_color_px):
                continue
            region = colour | core
            mask[y0:y1, x0:x1] |= cv2.dilate(region, self._kernel)
            boxes.append((x0, y0, x1, y1))
        self._dirty = bool(boxes)
        return mask, boxes


class FlickerMasker:
    """Pixels whose brightness flickers fast: high temporal-frequency FFT amplitude."""

    def __init__(self, fps: float = 30.0, frames: int = 8, min_hz: float = 5.0,
                 min_amplitude: float = 60.0, scale: int = 2, margin_px: int = 3) -> None:
        if frames < 4 or scale < 1 or fps <= 0:
            raise MaskError("the FFT mask needs frames >= 4, scale >= 1 and fps > 0")
        self.n, self.scale, self.min_amplitude = int(frames), int(scale), float(min_amplitude)
        k_min = max(1, int(math.ceil(min_hz * self.n / fps)))
        ks = np.arange(k_min, self.n // 2 + 1)
        if ks.size == 0:
            raise MaskError(f"fft_min_hz {min_hz} is above the Nyquist rate of {fps / 2:g} Hz",
                            "fft_min_hz")
        # only the wanted DFT bins, as one real matrix product: |X_k| is invariant to the
        # ring buffer's rotation, so the buffer never needs reordering
        n = np.arange(self.n)
        ang = 2.0 * np.pi * np.outer(ks, n) / self.n
        scale_k = np.where(ks == self.n / 2, 1.0, 2.0) / self.n  # one-sided amplitude
        self._w = np.concatenate([np.cos(ang) * scale_k[:, None],
                                  np.sin(ang) * scale_k[:, None]]).astype(np.float32)
        self._nk = ks.size
        self.margin = int(margin_px)
        self._kernel = cv2.getStructuringElement(
            cv2.MORPH_ELLIPSE, (2 * self.margin + 1, 2 * self.margin + 1))
        self._buf: np.ndarray | None = None
        self._proj = np.empty((0, 0), np.float32)
        self._mask: np.ndarray | None = None
        self._last: list[tuple[int, int, int, int]] = []
        self._i = 0
        self._count = 0

    def find(self, frame: np.ndarray) -> tuple[np.ndarray, list[tuple[int, int, int, int]]]:
        """Push ``frame`` into the buffer; the flicker mask (full size) and its boxes."""
        h, w = frame.shape[:2]
        grey = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY) if frame.ndim == 3 else frame
        small = cv2.resize(grey, (max(w // self.scale, 1), max(h // self.scale, 1)),
                           interpolation=cv2.INTER_AREA)
        if self._buf is None or self._buf.shape[1] != small.size:
            self._buf = np.zeros((self.n, small.size), np.float32)
            self._proj = np.empty((2 * self._nk, small.size), np.float32)
            self._count = 0
        self._buf[self._i] = small.reshape(-1)
        self._i = (self._i + 1) % self.n
        self._count += 1
        if self._count < self.n:
            return np.zeros((h, w), np.uint8), []  # not enough history yet
        # (2 nk, pixels): real and imaginary parts; an explicit sum over the few frames is
        # far cheaper than a BLAS call for this shape on a busy machine
        proj = self._proj
        np.multiply(self._w[:, :1], self._buf[0], out=proj)
        for n in range(1, self.n):
            proj += self._w[:, n : n + 1] * self._buf[n]
        re, im = proj[: self._nk], proj[self._nk:]
        amp = cv2.magnitude(re, im).sum(axis=0) if self._nk > 1 else cv2.magnitude(re, im)[0]
        hot = cv2.compare(amp.reshape(small.shape), self.min_amplitude, cv2.CMP_GE)
        if self._mask is None or self._mask.shape != (h, w):
            self._mask = np.zeros((h, w), np.uint8)
        mask = self._mask
        for x0, y0, x1, y1 in self._last:  # clear only what was set last time
            mask[y0:y1, x0:x1] = 0
        self._last = []
        if not cv2.countNonZero(hot):
            return mask, []
        contours, _ = cv2.findContours(hot, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        sc, m = self.scale, self.margin
        for c in sorted(contours, key=cv2.contourArea, reverse=True)[:8]:
            x, y, bw, bh = cv2.boundingRect(c)
            x0, y0 = max(x * sc - m, 0), max(y * sc - m, 0)
            x1, y1 = min((x + bw) * sc + m, w), min((y + bh) * sc + m, h)
            cell = cv2.resize(hot[y:y + bh, x:x + bw], (bw * sc, bh * sc),
                              interpolation=cv2.INTER_NEAREST)
            tile = np.zeros((y1 - y0, x1 - x0), np.uint8)
            ox, oy = x * sc - x0, y * sc - y0
            tile[oy:oy + bh * sc, ox:ox + bw * sc] = cell[: y1 - y0 - oy, : x1 - x0 - ox]
            mask[y0:y1, x0:x1] |= cv2.dilate(tile, self._kernel)
            self._last.append((x0, y0, x1, y1))
        return mask, list(self._last)


class LightMasker:
    """The LED's glow around the lights the light decoder saw, this frame and the next.

    The light decoder has already found the LED (a saturated core with its colour around it)
    in the raw frame, so it is not searched for a second time: :meth:`update` takes its lights,
    rows ``(x, y, core_px)``, and :meth:`find` also gets the next frame's (the hybrid decoder
    runs the motion channel one frame behind), so the half-lit frame before a pulse and the
    ones after it, which the light decoder does not call lit but which still carry the LED's
    glow, are masked too. Around each light, within a disc of ``radius_per_core`` core radii
    plus ``radius_px`` (the glow spreads with the LED's bloom and, whatever the distance, over
    a few pixels: lens, mosaic, JPEG), the pixels masked are the LED's own: its colour
    channel at least ``min_excess`` above both others, or a near-saturated core (brightest
    channel >= ``core_fraction * core_v``), dilated by ``margin_px``. Measured against the
    same clip rendered with the LED dark, at 1-5 m nominal and dim this covers 98-100 % of the
    pixels the LED changes by more than 8 grey levels.
    """

    def __init__(self, bgr: tuple[int, int, int] = (30, 30, 255), core_v: int = 230,
                 radius_per_core: float = 2.5, radius_px: float = 8.0, after_frames: int = 2,
                 min_excess: int = 12, core_fraction: float = 1.0, margin_px: int = 2,
                 max_radius_px: float = 40.0) -> None:
        if (radius_per_core < 0 or radius_px < 0 or after_frames < 0 or max_radius_px <= 0
                or margin_px < 0 or not 0 < core_fraction <= 1):
            raise MaskError("light mask radii, margin and after_frames must be >= 0 and "
                            "core_fraction in (0, 1]")
        self.radius_per_core, self.radius_px = float(radius_per_core), float(radius_px)
        self.after_frames, self.max_radius = int(after_frames), float(max_radius_px)
        #: The LED's own channel (0 B, 1 G, 2 R) and the two others.
        self._dom = int(np.argmax(bgr))
        self._others = [c for c in range(3) if c != self._dom]
        self.min_excess = int(min_excess)
        self.core_fraction = float(core_fraction)
        self.core_level = int(math.ceil(core_fraction * core_v))
        self.margin = int(margin_px)
        self._kernel = cv2.getStructuringElement(
            cv2.MORPH_ELLIPSE, (2 * self.margin + 1, 2 * self.margin + 1))
        #: Recently seen lights: ``[x, y, radius, frames since seen]``.
        self._recent: list[list[float]] = []
        self._mask: np.ndarray | None = None
        self._last: list[tuple[int, int, int, int]] = []

    def set_core_level(self, level: float) -> None:
        """Follow the light decoder's core threshold (see :meth:`BlobMasker.set_core_level`)."""
        self.core_level = max(1, min(255, int(math.ceil(self.core_fraction * level))))

    def _radius(self, core_px: float) -> float:
        r = math.sqrt(max(float(core_px), 1.0) / math.pi)
        return min(self.radius_per_core * r + self.radius_px, self.max_radius)

    def update(self, lights: np.ndarray) -> None:
        """Age the remembered lights by a frame and add ``lights`` (rows ``x, y, core_px``)."""
        keep = []
        for rec in self._recent:
            rec[3] += 1
            if rec[3] <= self.after_frames:
                keep.append(rec)
        for x, y, n in np.asarray(lights, float).reshape(-1, 3):
            keep.append([float(x), float(y), self._radius(n), 0.0])
        self._recent = keep

    def find(self, frame: np.ndarray, ahead: np.ndarray | None = None
             ) -> tuple[np.ndarray, list[tuple[int, int, int, int]]]:
        """Mask (uint8, 255 = LED) of the remembered lights' and the ``ahead`` ones' glow."""
        h, w = frame.shape[:2]
        if self._mask is None or self._mask.shape != (h, w):
            self._mask = np.zeros((h, w), np.uint8)
        mask = self._mask
        for x0, y0, x1, y1 in self._last:
            mask[y0:y1, x0:x1] = 0
        discs = [(x, y, r) for x, y, r, _ in self._recent]
        if ahead is not None:
            discs += [(float(x), float(y), self._radius(n))
                      for x, y, n in np.asarray(ahead, float).reshape(-1, 3)]
        boxes: list[tuple[int, int, int, int]] = []
        for x, y, r in discs:
            x0, y0 = max(int(x - r), 0), max(int(y - r), 0)
            x1, y1 = min(int(x + r) + 2, w), min(int(y + r) + 2, h)
            if x1 <= x0 or y1 <= y0:
                continue
            patch = frame[y0:y1, x0:x1]
            dom = patch[..., self._dom]
            excess = cv2.subtract(dom, cv2.max(patch[..., self._others[0]],
                                               patch[..., self._others[1]]))
            led = cv2.compare(excess, self.min_excess, cv2.CMP_GE)
            led |= cv2.compare(patch.max(axis=2), self.core_level, cv2.CMP_GE)
            if self.margin:
                led = cv2.dilate(led, self._kernel)
            disc = np.zeros_like(led)
            cv2.circle(disc, (int(round(x)) - x0, int(round(y)) - y0), int(round(r)), 255, -1)
            mask[y0:y1, x0:x1] |= led & disc
            boxes.append((x0, y0, x1, y1))
        self._last = boxes
        return mask, boxes
