"""A procedural photographic-like room behind the sender (``background="room"``).

The ``texture`` background is a flat collage. A photograph of a workshop has structure that
matters to a motion decoder: a floor in perspective (tile joints converging on a vanishing
point), a back wall and side walls meeting in long straight edges, shelves full of boxes,
posters with print, windows far brighter than the walls with a brightness gradient, and fine
texture everywhere (concrete, paint, fabric), under a light that falls off. All of it is drawn
here from the seed (no images are read), once per clip.
"""

from __future__ import annotations

import math

import cv2
import numpy as np


def _muted(rng: np.random.Generator, lo: float = 0.25, hi: float = 0.85,
           keep: float = 0.4) -> tuple[float, float, float]:
    c = rng.uniform(lo, hi, 3)
    g = float(c.mean())
    return tuple(float(g + keep * (v - g)) for v in c)  # type: ignore[return-value]


def _grain(rng: np.random.Generator, h: int, w: int, sigma: float, amp: float) -> np.ndarray:
    n = rng.standard_normal((h, w), dtype=np.float32)
    return amp * cv2.GaussianBlur(n, (0, 0), sigma)


def room_background(width: int, height: int, seed: int = 0,
                    extent: tuple[int, int, int, int] | None = None) -> np.ndarray:
    """A room in perspective with shelves, posters and windows (BGR uint8), seeded.

    ``extent`` ``(x0, y0, x1, y1)``: draw the region of the backdrop those frame pixels cover
    (holding the frame), the room laid out for the ``width`` x ``height`` frame and its walls,
    floor, ceiling, shelves and posters carried on to the region's edges: what a camera
    turned away from the fronto-parallel view sees of the same room (drawn anew, so not the
    same draw as without it).
    """
    rng = np.random.default_rng([seed, 0x800])
    w, h = width, height
    ex0, ey0, ex1, ey1 = extent or (0, 0, w, h)
    cw, ch = ex1 - ex0, ey1 - ey0
    img = np.zeros((ch, cw, 3), np.float32)
    vx = float(rng.uniform(0.3, 0.7)) * w
    vy = float(rng.uniform(0.3, 0.5)) * h
    # the back wall: a rectangle around the vanishing point
    bx0, bx1 = vx - float(rng.uniform(0.2, 0.35)) * w, vx + float(rng.uniform(0.2, 0.35)) * w
    by0, by1 = vy - float(rng.uniform(0.25, 0.4)) * h, vy + float(rng.uniform(0.12, 0.25)) * h
    wall = np.array(_muted(rng, 0.45, 0.85, 0.3), np.float32)
    side = wall * float(rng.uniform(0.7, 0.9))
    floor = np.array(_muted(rng, 0.25, 0.55, 0.35), np.float32)
    ceiling = wall * 1.05
    img[:] = wall
    # frame pixels -> canvas pixels: the canvas starts at frame pixel (ex0, ey0)
    off = np.array([ex0, ey0], np.float64)
    if extent is None:
        corners = {"tl": (0, 0), "tr": (w, 0), "br": (w, h), "bl": (0, h)}
    else:  # the walls' corner edges run on, away from the vanishing point, to the region's
        corners = {k: _beyond((vx, vy), c, extent) for k, c in
                   {"tl": (0, 0), "tr": (w, 0), "br": (w, h), "bl": (0, h)}.items()}
    back = {"tl": (bx0, by0), "tr": (bx1, by0), "br": (bx1, by1), "bl": (bx0, by1)}

    def quad(a: str, b: str, colour: np.ndarray) -> None:
        pts = np.array([corners[a], corners[b], back[b], back[a]], np.float64) - off
        cv2.fillConvexPoly(img, np.round(pts * 16).astype(np.int32),
                           tuple(float(c) for c in colour), cv2.LINE_AA, 4)

    quad("tl", "tr", ceiling)
    quad("bl", "br", floor)
    quad("tl", "bl", side)
    quad("tr", "br", side * 0.92)
    ox, oy = float(ex0), float(ey0)
    # floor tiles: joints converging on the vanishing point, rows spaced in perspective
    joint = tuple(float(c) for c in floor * 0.7)
    reach = 12 if extent is None else int(np.ceil(12 * max(-ex0, ex1 - w, w) / w))
    bottom = h if extent is None else ey1
    for k in range(-reach, reach + 1):
        x = vx + k * w * 0.09
        t = np.clip((h - by1) / max(h - vy, 1.0), 0.0, 1.0)
        x_back = vx + (x - vx) * (1 - t)
        if extent is not None:  # the joint carried on along its line to the region's bottom
            x = x_back + (x - x_back) * (bottom - by1) / max(h - by1, 1.0)
        cv2.line(img, (int((x_back - ox) * 16), int((by1 - oy) * 16)),
                 (int((x - ox) * 16), int((bottom - oy) * 16)), joint, 1, cv2.LINE_AA, 4)
    rows = np.geomspace(1.0, 8.0, 9) if extent is None else \
        np.geomspace(max((by1 - vy) * 8.0 / max(bottom - vy, 1.0), 0.05), 8.0, 12)
    for d in rows:
        y = vy + (by1 - vy) * 8.0 / d
        if by1 < y < bottom:
            cv2.line(img, (0, int((y - oy) * 16)), (cw * 16, int((y - oy) * 16)), joint, 1,
                     cv2.LINE_AA, 4)
    # windows on the back wall: bright, brighter at the top, with mullions
    for _ in range(int(rng.integers(0, 3))):
        ww, wh = float(rng.uniform(0.08, 0.18)) * w, float(rng.uniform(0.12, 0.25)) * h
        x0 = float(rng.uniform(bx0, max(bx0 + 1, bx1 - ww))) - ox
        y0 = float(rng.uniform(by0, max(by0 + 1, by1 - wh - 0.05 * h))) - oy
        xs, ys = int(max(0, x0)), int(max(0, y0))
        xe, ye = int(min(cw, x0 + ww)), int(min(ch, y0 + wh))
        if xe <= xs or ye <= ys:
            continue
        grad = np.linspace(1.0, 0.8, ye - ys, dtype=np.float32)[:, None, None]
        sky = np.array([0.98, 0.95, 0.9], np.float32) * float(rng.uniform(0.95, 1.05))
        img[ys:ye, xs:xe] = np.minimum(1.0, sky * grad + 0.03 * rng.random((ye - ys, 1, 1)))
        frame = (0.35, 0.35, 0.37)
        cv2.rectangle(img, (xs, ys), (xe - 1, ye - 1), frame, 2, cv2.LINE_AA)
        cv2.line(img, ((xs + xe) // 2, ys), ((xs + xe) // 2, ye - 1), frame, 2, cv2.LINE_AA)
        cv2.line(img, (xs, (ys + ye) // 2), (xe - 1, (ys + ye) // 2), frame, 2, cv2.LINE_AA)
    # shelves with boxes, on the back wall and the side walls' near parts (beyond the
    # frame, as many again per frame's width of wall)
    wide = cw / w
    for _ in range(int(round(rng.integers(1, 4) * wide))):
        sw, sh = float(rng.uniform(0.12, 0.3)) * w, float(rng.uniform(0.2, 0.45)) * h
        x0 = (float(rng.uniform(-0.05, 0.95)) * w - sw / 2 if extent is None
              else float(rng.uniform(ex0 - 0.05 * w, ex1 - 0.05 * w)) - sw / 2) - ox
        y1 = float(rng.uniform(by1, min(h, by1 + 0.3 * h))) - oy
        y0 = y1 - sh
        board = (0.3, 0.32, 0.36) if rng.random() < 0.5 else (0.25, 0.4, 0.55)
        cv2.rectangle(img, (int(x0), int(y0)), (int(x0 + sw), int(y1)), board, 3, cv2.LINE_AA)
        levels = int(rng.integers(2, 5))
        for j in range(levels):
            ya = y0 + sh * j / levels
            yb = y0 + sh * (j + 1) / levels
            cv2.line(img, (int(x0), int(yb)), (int(x0 + sw), int(yb)), board, 3, cv2.LINE_AA)
            x = x0 + 3
            while x < x0 + sw - 6:
                bw = float(rng.uniform(0.04, 0.25)) * sw
                bh = float(rng.uniform(0.4, 0.9)) * (yb - ya)
                col = _muted(rng, 0.15, 0.9, 0.6)
                cv2.rectangle(img, (int(x), int(yb - bh)), (int(min(x + bw, x0 + sw - 3)),
                                                           int(yb - 2)), col, -1, cv2.LINE_AA)
                if rng.random() < 0.4:  # a label
                    cv2.rectangle(img, (int(x + bw * 0.2), int(yb - bh * 0.6)),
                                  (int(x + bw * 0.7), int(yb - bh * 0.4)), (0.9, 0.9, 0.88),
                                  -1, cv2.LINE_AA)
                x += bw + float(rng.uniform(1, 6))
    # posters with colour blocks and lines of print
    for _ in range(int(round(rng.integers(1, 5) * wide))):
        pw, ph = float(rng.uniform(0.05, 0.14)) * w, float(rng.uniform(0.08, 0.2)) * h
        x0 = float(rng.uniform(0, w - pw) if extent is None else rng.uniform(ex0, ex1 - pw)) - ox
        y0 = float(rng.uniform(0, max(1.0, by1 - ph))) - oy
        paper = _muted(rng, 0.7, 0.98, 0.2)
        cv2.rectangle(img, (int(x0), int(y0)), (int(x0 + pw), int(y0 + ph)), paper, -1,
                      cv2.LINE_AA)
        cv2.rectangle(img, (int(x0 + pw * 0.1), int(y0 + ph * 0.1)),
                      (int(x0 + pw * 0.9), int(y0 + ph * 0.45)), _muted(rng, 0.1, 0.9, 0.9),
                      -1, cv2.LINE_AA)
        yy = y0 + ph * 0.55
        while yy < y0 + ph * 0.92:
            cv2.line(img, (int(x0 + pw * 0.1), int(yy)),
                     (int(x0 + pw * float(rng.uniform(0.5, 0.9))), int(yy)), (0.2, 0.2, 0.22),
                     1, cv2.LINE_AA)
            yy += max(2.0, ph * 0.07)
    # fine texture (concrete, paint) at two scales, and a light that falls off
    grey = _grain(rng, ch, cw, 0.7, 0.035) + _grain(rng, ch, cw, 3.0, 0.05)
    img += grey[..., None]
    yy, xx = np.mgrid[ey0:ey1, ex0:ex1].astype(np.float32)
    lx, ly = float(rng.uniform(0.2, 0.8)) * w, float(rng.uniform(-0.2, 0.3)) * h
    fall = 1.0 - float(rng.uniform(0.25, 0.45)) * (((xx - lx) / w) ** 2 + ((yy - ly) / h) ** 2)
    # beyond the frame the lamp's fall-off is bounded (it would go negative far off)
    img *= (fall if extent is None else np.clip(fall, 0.3, None))[..., None]
    return np.clip(img * 255.0, 0, 255).astype(np.uint8)


def _beyond(vp: tuple[float, float], corner: tuple[float, float],
            extent: tuple[int, int, int, int]) -> tuple[float, float]:
    """Where the ray from the vanishing point ``vp`` through a frame corner leaves the region
    ``extent`` (a wall's corner edge carried on)."""
    x0, y0, x1, y1 = extent
    dx, dy = corner[0] - vp[0], corner[1] - vp[1]
    t = math.inf
    if dx:
        t = min(t, ((x1 if dx > 0 else x0) - vp[0]) / dx)
    if dy:
        t = min(t, ((y1 if dy > 0 else y0) - vp[1]) / dy)
    return (vp[0] + t * dx, vp[1] + t * dy) if math.isfinite(t) else corner
