"""The cross's leader: the part of the view that traced a cross in step with a found one, larger.

At 1-2 m the arm's elbow follows the tool and traces the same cross, in step, about a
third to a half of its size. When a passer-by breaks the tool's search track, the elbow's
cross may be the only one found, and a session on it reads the elbow (bench, two lanes:
6-8 of the 26 sessions at 1 m opened on a cross 0.25-0.57 of the true size, most of them
lost). The strokes of the found cross tell *when* each stroke ran; the displacement over
each stroke, measured everywhere in the frame, tells *what* traced it and how far:

- each stroke's flow is computed between its first and last frame, forwards for the
  strokes that start at the cross's centre (2, 4, 6) and backwards for those that end there
  (1, 3, 5, 7), so every map is sampled where the sender is at the centre;
- projected on the stroke's direction, it reads the stroke's length at every pixel: about
  d on the tool, d times the follower ratio on the elbow, near zero on the still background;
- the per-pixel median over the strokes keeps what moved along *all* of them: a passer-by
  walking one way reads +v on the strokes that point its way, -v on the opposite ones
  and nothing on the others.

Pure numpy/OpenCV on frames the caller hands in (the decoder's buffer): no I/O.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np

from .gate import clipped_noise
from .toggle import CROSS_DIRECTIONS, CrossFit

#: Flow between two prepared frames: ``(a, b) -> float32 (H, W, 2)`` flow ``a -> b``.
FlowFn = Callable[[np.ndarray, np.ndarray], np.ndarray]
#: A prepared frame (working scale) by its index, None if it is not at hand.
#: The part of a leader's region that is the sender: pixels reading this fraction of its
#: stroke length or more (the blobs' ``peak_fraction``).
PEAK_FRACTION = 0.8

FrameFn = Callable[[int], "np.ndarray | None"]


@dataclass(frozen=True)
class Leader:
    """Where the leader was at the cross's centre (full-resolution px) and its stroke length."""

    centre: tuple[float, float]
    d: float
    #: The found cross's reading in the same map (its stroke length measured the same way).
    own: float
    #: What all its strokes but one moved it, over ``d``: near 1 for a sender drawing the
    #: cross, low for noise or a passer-by whose median happened to pass.
    steady: float


def stroke_numbers(fit: CrossFit) -> tuple[int, ...]:
    """The cross stroke (1-7) each of ``fit``'s strokes is."""
    if fit.numbers:
        return tuple(fit.numbers)
    n = len(fit.strokes)
    return tuple(range(8 - n, 8))


def stroke_spans(fit: CrossFit, pad: int = 2) -> list[tuple[int, int, int]]:
    """(number, first frame, last frame) of each of ``fit``'s strokes, widened to the middle
    of the gap to its neighbours (``pad`` frames where it has none): the shift detector ends
    a stroke where the sender slows down, before the corner it stops at."""
    numbers = stroke_numbers(fit)
    strokes = fit.strokes
    out = []
    for i, (number, st) in enumerate(zip(numbers, strokes, strict=True)):
        a, b = st.frame_start - pad, st.frame_end + pad
        if i > 0 and numbers[i - 1] == number - 1:
            a = st.frame_start - max(0, st.frame_start - strokes[i - 1].frame_end) // 2
        if i + 1 < len(strokes) and numbers[i + 1] == number + 1:
            b = st.frame_end + max(0, strokes[i + 1].frame_start - st.frame_end) // 2
        out.append((number, a, b))
    return out


def changed_box(pairs: list[tuple[np.ndarray, np.ndarray]], pad: int = 16, k: float = 4.0
                ) -> tuple[int, int, int, int] | None:
    """The padded bounding box (x0, y0, x1, y1) of the pixels that changed by more than ``k``
    noise sigmas (of a frame difference, smoothed) between the frames of any pair; None if
    none did. Outside it nothing moved: the flow is not worth computing there."""
    box = None
    for a, b in pairs:
        sigma = clipped_noise(a, b)
        diff = cv2.GaussianBlur(cv2.absdiff(a, b).astype(np.float32), (0, 0), 1.0)
        x, y, w, h = cv2.boundingRect((diff > k * sigma).view(np.uint8))
        if w == 0 or h == 0:
            continue
        box = (x, y, x + w, y + h) if box is None else (
            min(box[0], x), min(box[1], y), max(box[2], x + w), max(box[3], y + h))
    if box is None:
        return None
    hh, ww = pairs[0][0].shape[:2]
    return (max(0, box[0] - pad), max(0, box[1] - pad), min(ww, box[2] + pad),
            min(hh, box[3] + pad))


def stroke_lengths(fit: CrossFit, frame: FrameFn, flow: FlowFn, scale: float
                   ) -> tuple[np.ndarray, np.ndarray] | None:
    """Per pixel of the prepared frames (working scale), the median over ``fit``'s strokes
    of the displacement along each stroke's direction, in full-resolution px (0 where
    nothing changed over any stroke), and the second smallest of them (what every stroke
    but one moved it at least); None when fewer than four strokes have both their
    frames or they do not include a left and a right stroke (without both, a passer-by's
    steady walk would pass)."""
    pairs, units = [], []
    for number, a_i, b_i in stroke_spans(fit):
        a, b = frame(a_i), frame(b_i)
        if a is None or b is None:
            continue
        ux, uy = CROSS_DIRECTIONS[number - 1]
        if number % 2:  # ends at the centre: measured backwards, from the centre
            pairs.append((b, a))
            units.append((-float(ux), -float(uy)))
        else:
            pairs.append((a, b))
            units.append((float(ux), float(uy)))
    if len(pairs) < 4 or not {(-1.0, 0.0), (1.0, 0.0)} <= set(units):
        return None
    out = np.zeros(pairs[0][0].shape[:2], np.float32)
    low = np.zeros_like(out)
    box = changed_box(pairs)
    if box is None:
        return out, low
    x0, y0, x1, y1 = box
    maps = []
    for (a, b), (ux, uy) in zip(pairs, units, strict=True):
        f = flow(np.ascontiguousarray(a[y0:y1, x0:x1]), np.ascontiguousarray(b[y0:y1, x0:x1]))
        maps.append(f[..., 0] * ux + f[..., 1] * uy)
    stack = np.stack(maps)
    out[y0:y1, x0:x1] = np.median(stack, axis=0) / scale
    low[y0:y1, x0:x1] = np.partition(stack, 1, axis=0)[1] / scale
    return out, low


def reading_at(lengths: np.ndarray, centre: tuple[float, float], radius: float,
               scale: float) -> float:
    """The 90th percentile of ``lengths`` within ``radius`` full-resolution px of ``centre``."""
    h, w = lengths.shape
    cx, cy = (centre[0] + 0.5) * scale - 0.5, (centre[1] + 0.5) * scale - 0.5
    r = max(1.5, radius * scale)
    x0, x1 = max(0, int(cx - r)), min(w, int(cx + r) + 2)
    y0, y1 = max(0, int(cy - r)), min(h, int(cy + r) + 2)
    if x0 >= x1 or y0 >= y1:
        return 0.0
    yy, xx = np.mgrid[y0:y1, x0:x1]
    disc = (xx - cx) ** 2 + (yy - cy) ** 2 <= r * r
    v = lengths[y0:y1, x0:x1][disc]
    return float(np.percentile(v, 90)) if v.size else 0.0


def find_leader(lengths: np.ndarray, low: np.ndarray, own: float, ratio: float, scale: float,
                min_pixels: int = 4) -> Leader | None:
    """The region of ``lengths`` (with ``low``: see :func:`stroke_lengths`) that traced the
    cross at least ``ratio`` times larger than ``own`` (the found cross's reading in the
    same map, full-resolution px), the largest such; None if there is none.

    A region is the pixels reading at least half of ``ratio * own``; its stroke length is
    its pixels' 90th percentile (the tool's fastest part, as the blobs measure it); its
    centre is that of its pixels reading ``PEAK_FRACTION`` of that or more, its
    ``steady`` the median over them of ``low`` (:func:`stroke_lengths`' second smallest)
    over its length.
    """
    floor = 0.5 * ratio * own
    mask = (lengths >= floor).astype(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, 8, cv2.CV_32S)
    best: Leader | None = None
    for k in range(1, n):
        if stats[k, cv2.CC_STAT_AREA] < min_pixels:
            continue
        x, y, bw, bh = stats[k, :4].tolist()
        yy, xx = np.nonzero(labels[y:y + bh, x:x + bw] == k)
        v = lengths[y:y + bh, x:x + bw][yy, xx]
        length = float(np.percentile(v, 90))
        if length < ratio * own or (best is not None and length <= best.d):
            continue
        # Its fastest part is the tool (the region takes in the forearm that follows it).
        top = v >= PEAK_FRACTION * length
        v, xx, yy = v[top], xx[top] + x, yy[top] + y
        wt = v / float(v.sum())
        steady = float(np.median(low[yy, xx])) / length
        best = Leader(centre=(float((xx * wt).sum() + 0.5) / scale - 0.5,
                              float((yy * wt).sum() + 0.5) / scale - 0.5),
                      d=length, own=own, steady=steady)
    return best


def leader_of(fit: CrossFit, centre: tuple[float, float], frame: FrameFn, flow: FlowFn,
              scale: float, ratio: float, min_pixels: int = 4) -> Leader | None:
    """The part of the view that traced ``fit``'s cross (centred at ``centre``, full-resolution
    px) in step with it, ``ratio`` times larger or more (see the module's docstring); None
    when nothing did or it cannot be told."""
    if not math.isfinite(fit.d) or fit.d <= 0:
        return None
    maps = stroke_lengths(fit, frame, flow, scale)
    if maps is None:
        return None
    lengths, low = maps
    own = reading_at(lengths, centre, 0.5 * fit.d, scale)
    # A cross read less than a pixel in the map (a distant one): nothing to compare.
    if own * scale < 1.0:
        return None
    return find_leader(lengths, low, own, ratio, scale, min_pixels)
