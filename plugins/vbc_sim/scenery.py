"""A procedural photographic-like room behind the sender (``background="room"``).

The ``texture`` background is a flat collage. A photograph of a workshop has structure that
matters to a motion decoder: a floor in perspective (tile joints converging on a vanishing
point), a back wall and side walls meeting in long straight edges, shelves full of boxes,
posters with print, windows far brighter than the walls with a brightness gradient, and fine
texture everywhere (concrete, paint, fabric), under a light that falls off. All of it is drawn
here from the seed (no images are read), once per clip.
"""

from __future__ import annotations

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


def room_background(width: int, height: int, seed: int = 0) -> np.ndarray:
    """A room in perspective with shelves, posters and windows (BGR uint8), seeded."""
    rng = np.random.default_rng([seed, 0x800])
    w, h = width, height
    img = np.zeros((h, w, 3), np.float32)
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
    corners = {"tl": (0, 0), "tr": (w, 0), "br": (w, h), "bl": (0, h)}
    back = {"tl": (bx0, by0), "tr": (bx1, by0), "br": (bx1, by1), "bl": (bx0, by1)}

    def quad(a: str, b: str, colour: np.ndarray) -> None:
        pts = np.array([corners[a], corners[b], back[b], back[a]], np.float64)
        cv2.fillConvexPoly(img, np.round(pts * 16).astype(np.int32),
                           tuple(float(c) for c in colour), cv2.LINE_AA, 4)

    quad("tl", "tr", ceiling)
    quad("bl", "br", floor)
    quad("tl", "bl", side)
    quad("tr", "br", side * 0.92)
    # floor tiles: joints converging on the vanishing point, rows spaced in perspective
    joint = tuple(float(c) for c in floor * 0.7)
    for k in range(-12, 13):
        x = vx + k * w * 0.09
        t = np.clip((h - by1) / max(h - vy, 1.0), 0.0, 1.0)
        x_back = vx + (x - vx) * (1 - t)
        cv2.line(img, (int(x_back * 16), int(by1 * 16)), (int(x * 16), h * 16), joint, 1,
                 cv2.LINE_AA, 4)
    for d in np.geomspace(1.0, 8.0, 9):
        y = vy + (by1 - vy) * 8.0 / d
        if by1 < y < h:
            cv2.line(img, (0, int(y * 16)), (w * 16, int(y * 16)), joint, 1, cv2.LINE_AA, 4)
    # windows on the back wall: bright, brighter at the top, with mullions
    for _ in range(int(rng.integers(0, 3))):
        ww, wh = float(rng.uniform(0.08, 0.18)) * w, float(rng.uniform(0.12, 0.25)) * h
        x0 = float(rng.uniform(bx0, max(bx0 + 1, bx1 - ww)))
        y0 = float(rng.uniform(by0, max(by0 + 1, by1 - wh - 0.05 * h)))
        xs, ys = int(max(0, x0)), int(max(0, y0))
        xe, ye = int(min(w, x0 + ww)), int(min(h, y0 + wh))
        if xe <= xs or ye <= ys:
            continue
        grad = np.linspace(1.0, 0.8, ye - ys, dtype=np.float32)[:, None, None]
        sky = np.array([0.98, 0.95, 0.9], np.float32) * float(rng.uniform(0.95, 1.05))
        img[ys:ye, xs:xe] = np.minimum(1.0, sky * grad + 0.03 * rng.random((ye - ys, 1, 1)))
        frame = (0.35, 0.35, 0.37)
        cv2.rectangle(img, (xs, ys), (xe - 1, ye - 1), frame, 2, cv2.LINE_AA)
        cv2.line(img, ((xs + xe) // 2, ys), ((xs + xe) // 2, ye - 1), frame, 2, cv2.LINE_AA)
        cv2.line(img, (xs, (ys + ye) // 2), (xe - 1, (ys + ye) // 2), frame, 2, cv2.LINE_AA)
    # shelves with boxes, on the back wall and the side walls' near parts
    for _ in range(int(rng.integers(1, 4))):
        sw, sh = float(rng.uniform(0.12, 0.3)) * w, float(rng.uniform(0.2, 0.45)) * h
        x0 = float(rng.uniform(-0.05, 0.95)) * w - sw / 2
        y1 = float(rng.uniform(by1, min(h, by1 + 0.3 * h)))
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
    for _ in range(int(rng.integers(1, 5))):
        pw, ph = float(rng.uniform(0.05, 0.14)) * w, float(rng.uniform(0.08, 0.2)) * h
        x0, y0 = float(rng.uniform(0, w - pw)), float(rng.uniform(0, max(1.0, by1 - ph)))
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
    grey = _grain(rng, h, w, 0.7, 0.035) + _grain(rng, h, w, 3.0, 0.05)
    img += grey[..., None]
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    lx, ly = float(rng.uniform(0.2, 0.8)) * w, float(rng.uniform(-0.2, 0.3)) * h
    fall = 1.0 - float(rng.uniform(0.25, 0.45)) * (((xx - lx) / w) ** 2 + ((yy - ly) / h) ** 2)
    img *= fall[..., None]
    return np.clip(img * 255.0, 0, 255).astype(np.uint8)
