"""Static backgrounds: a procedural cluttered room texture or a user image.

Made once per clip (the per-frame cost is a copy), deterministic for a seed. The texture has
structure at several scales (blotches, furniture-like rectangles, shelf lines, fine grain) so
that dense optical flow has real gradients to be fooled by, as in a lab.
"""

from __future__ import annotations

import logging
from pathlib import Path

import cv2
import numpy as np

from .errors import SimError

log = logging.getLogger(__name__)

#: A region of the backdrop in frame pixels: ``(x0, y0, x1, y1)``, ints, ``x0 <= 0``,
#: ``y0 <= 0``, ``x1 >= width``, ``y1 >= height``.
Extent = tuple[int, int, int, int]


def _noise_layer(rng: np.random.Generator, w: int, h: int, cells: int) -> np.ndarray:
    """Smooth colour noise with about ``cells`` features across the width, in [0, 1]."""
    gw = max(2, cells)
    gh = max(2, int(round(cells * h / w)))
    grid = rng.random((gh, gw, 3), dtype=np.float32)
    return cv2.resize(grid, (w, h), interpolation=cv2.INTER_CUBIC)


def _desaturate(rgb: np.ndarray, keep: float) -> np.ndarray:
    """Pull colours towards their grey level, keeping ``keep`` of the chroma (rooms are muted)."""
    grey = rgb.mean(axis=-1, keepdims=True)
    return (grey + keep * (rgb - grey)).astype(np.float32)


def texture_background(width: int, height: int, seed: int = 0,
                       extent: Extent | None = None) -> np.ndarray:
    """A cluttered indoor scene texture (BGR uint8).

    ``extent`` ``(x0, y0, x1, y1)``: draw the region of the backdrop plane those frame pixels
    cover (it holds the frame ``(0, 0, width, height)``), with the features' sizes, density
    and light of a ``width`` x ``height`` frame: what a camera turned away from the
    fronto-parallel view sees of the same wall (a different draw than without it).
    """
    rng = np.random.default_rng([seed, 0xB6])
    ex0, ey0, ex1, ey1 = extent or (0, 0, width, height)
    w, h = width, height
    cw, ch = ex1 - ex0, ey1 - ey0
    more = (cw * ch) / (w * h)
    base = _desaturate(rng.uniform(0.35, 0.65, 3), 0.3)
    img = np.empty((ch, cw, 3), np.float32)
    img[:] = base
    img += 0.25 * _desaturate(_noise_layer(rng, cw, ch, max(2, round(6 * cw / w))) - 0.5, 0.25)
    img += 0.12 * _desaturate(_noise_layer(rng, cw, ch, round(40 * cw / w)) - 0.5, 0.25)
    # Furniture, posters, boxes: random rectangles, some with a printed pattern.
    for _ in range(int(round(rng.integers(10, 18) * more))):
        x0 = int(rng.integers(-w // 8, w)) if extent is None else \
            int(rng.integers(-w // 8, cw))
        y0 = int(rng.integers(-h // 8, h)) if extent is None else \
            int(rng.integers(-h // 8, ch))
        rw, rh = int(rng.integers(w // 20, w // 3)), int(rng.integers(h // 20, h // 3))
        colour = tuple(float(c) for c in _desaturate(rng.uniform(0.1, 0.9, 3), 0.45))
        cv2.rectangle(img, (x0, y0), (x0 + rw, y0 + rh), colour, -1, cv2.LINE_AA)
        if rng.random() < 0.4:
            ink = tuple(float(c) * 0.5 for c in colour)
            step = int(rng.integers(4, 12))
            for yy in range(y0 + step, y0 + rh, step):
                cv2.line(img, (x0 + 2, yy), (x0 + rw - 2, yy), ink, 1, cv2.LINE_AA)
    # Shelf and wall edges.
    for _ in range(int(round(rng.integers(3, 7) * ch / h))):
        y = int(rng.integers(0, ch))
        shade = float(rng.uniform(0.05, 0.3))
        cv2.line(img, (0, y), (cw - 1, y + int(rng.integers(-8, 9))), (shade,) * 3, 2,
                 cv2.LINE_AA)
    for _ in range(int(round(rng.integers(2, 5) * cw / w))):
        x = int(rng.integers(0, cw))
        cv2.line(img, (x, 0), (x, ch - 1), (float(rng.uniform(0.1, 0.4)),) * 3, 3, cv2.LINE_AA)
    # Fine grain (paint, fabric): mild and blurred so it is texture, not sensor noise.
    grain = rng.standard_normal((ch, cw, 1), dtype=np.float32)
    img += 0.04 * cv2.GaussianBlur(grain, (0, 0), 0.8)[..., None]
    # Light falls off away from the lamp.
    yy, xx = np.mgrid[ey0:ey1, ex0:ex1].astype(np.float32)
    lx, ly = rng.uniform(0.2, 0.8) * w, rng.uniform(0.0, 0.4) * h
    fall = 1.0 - 0.35 * (((xx - lx) / w) ** 2 + ((yy - ly) / h) ** 2)
    # beyond the frame the lamp's fall-off is bounded (it would go negative far off)
    img *= (fall if extent is None else np.clip(fall, 0.3, None))[..., None]
    return np.clip(img * 255.0, 0, 255).astype(np.uint8)


def image_background(path: str | Path, width: int, height: int) -> np.ndarray:
    """A user image, resized (cropping to keep the aspect) to the camera size."""
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise SimError(f"cannot read background image {path}")
    ih, iw = img.shape[:2]
    scale = max(width / iw, height / ih)
    nw, nh = max(width, int(round(iw * scale))), max(height, int(round(ih * scale)))
    img = cv2.resize(img, (nw, nh), interpolation=cv2.INTER_AREA if scale < 1 else cv2.INTER_CUBIC)
    x0, y0 = (nw - width) // 2, (nh - height) // 2
    return np.ascontiguousarray(img[y0 : y0 + height, x0 : x0 + width])


def make_background(spec: str | Path, width: int, height: int, seed: int = 0,
                    extent: Extent | None = None) -> np.ndarray:
    """``"texture"`` for the procedural collage, ``"room"`` for a procedural room in
    perspective (:mod:`vbc_sim.scenery`), ``"plain"`` for a flat grey wall, else a path.
    ``extent``: the region of the backdrop to draw in frame pixels (see
    :func:`texture_background`). An image keeps its scale (fitted to the frame as without
    ``extent``) and is mirrored at its edges beyond: a photograph shows no more than it
    shows, and zooming it would change what a camera angle does to it."""
    ex0, ey0, ex1, ey1 = extent or (0, 0, width, height)
    if str(spec) == "room":
        from .scenery import room_background

        return room_background(width, height, seed, extent)
    if str(spec) == "texture":
        return texture_background(width, height, seed, extent)
    if str(spec) == "plain":
        return np.full((ey1 - ey0, ex1 - ex0, 3), 128, np.uint8)
    img = image_background(spec, width, height)
    if extent is None:
        return img
    return cv2.copyMakeBorder(img, -ey0, ey1 - height, -ex0, ex1 - width,
                              cv2.BORDER_REFLECT_101)
