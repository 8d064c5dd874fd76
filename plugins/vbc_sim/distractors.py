"""Moving distractors: people and machines crossing the view behind the sender.

They are what a receiver in a real workshop sees besides the sender: bigger than a distant
sender (a person 1.6-1.9 m tall, a cart ~1 m long), textured, with limbs and wheels that move
in other directions than the body, and a fraction of them pass right behind the sender's
window. ``lanes`` independent lanes each send one distractor after another across the view,
so ``lanes`` is how many are around at a time; the schedule is deterministic for a seed.
Optionally a fraction walks in front of the sender and hides it for a moment.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from .optics import FAR_PX as _FAR
from .optics import local_scale, map_points

_SHIFT = 4
_ONE = 1 << _SHIFT


@dataclass(frozen=True)
class Crossing:
    """One distractor crossing the frame horizontally (pixel units, clip time)."""

    kind: str  # "person" | "machine"
    t_start: float
    t_end: float
    x_start: float
    speed_px: float  # signed, px/s
    y_centre: float
    height_px: float
    colour: tuple[int, int, int]
    colour2: tuple[int, int, int]
    striped: bool
    stride_px: float
    #: Its body crosses the sender's window row (passes right behind, or in front of, it).
    crosses_window: bool
    #: Walks between the camera and the sender (drawn over it) instead of behind it.
    in_front: bool = False
    #: Distance from the camera (m), 0 when unknown.
    depth_m: float = 0.0
    #: The view's map of its plane (``WindowView.frontal_to_view(depth_m)`` as nested
    #: tuples; None: the fronto-parallel view). Everything else here is fronto-parallel px.
    warp: tuple | None = None

    def x_at(self, t: float | np.ndarray) -> float | np.ndarray:
        """Horizontal centre at clip time ``t``."""
        return self.x_start + self.speed_px * (np.asarray(t) - self.t_start)

    @property
    def half_width_px(self) -> float:
        return self.height_px * (0.33 if self.kind == "person" else 0.85)

    def bbox_px(self, t0: float, t1: float) -> tuple[float, float, float, float]:
        xa, xb = float(self.x_at(t0)), float(self.x_at(t1))
        hw = self.half_width_px + 2
        hh = self.height_px * 0.55 + 2
        return warped_bbox((min(xa, xb) - hw, self.y_centre - hh, max(xa, xb) + hw,
                            self.y_centre + hh), self.warp)

    def pen(self, ox: float, oy: float, t: float) -> Pen:
        """The pen that draws it at clip time ``t`` on a canvas whose top-left is (ox, oy)."""
        return Pen(self.warp, ox, oy, (float(self.x_at(t)), self.y_centre))

    def draw(self, canvas: np.ndarray, ox: float, oy: float, t: float) -> None:
        """Draw at clip time ``t`` on a canvas whose top-left is frame pixel (ox, oy)."""
        cx = float(self.x_at(t)) - ox
        cy = self.y_centre - oy
        walked = abs(self.speed_px) * (t - self.t_start)
        if self.kind == "person":
            _draw_person(canvas, cx, cy, self, walked, self.pen(ox, oy, t))
        else:
            _draw_machine(canvas, cx, cy, self, walked, self.pen(ox, oy, t))


def _pt(x: float, y: float) -> tuple[int, int]:
    return (int(round(x * _ONE)), int(round(y * _ONE)))


class Pen:
    """Puts a drawing made in the fronto-parallel camera's pixels into the scene's view.

    ``warp`` is the view's map of the drawn object's plane (``WindowView.frontal_to_view``,
    a 3x3 on frame pixels; None: the fronto-parallel view, where the pen changes nothing);
    the canvas's top-left is frame pixel ``(ox, oy)``. Points and polygon vertices go
    through the map; line widths and radii are multiplied by ``scale``, the map's
    magnification at the object (``centre``, frame pixels), since a stroke's width is not a
    point.
    """

    def __init__(self, warp: Any = None, ox: float = 0.0, oy: float = 0.0,
                 centre: tuple[float, float] = (0.0, 0.0)) -> None:
        self.warp = None if warp is None else np.asarray(warp, np.float64)
        self.off = np.array([ox, oy], np.float64)
        self.scale = 1.0 if self.warp is None else local_scale(self.warp, centre)
        # single points in plain floats (a drawing maps dozens of them per sub-frame)
        self._h = None if self.warp is None else [float(v) for v in self.warp.ravel()]
        self._ox, self._oy = float(ox), float(oy)

    def xy(self, pts: np.ndarray) -> np.ndarray:
        """Canvas coordinates ``(..., 2)`` of fronto-parallel canvas coordinates."""
        if self.warp is None:
            return np.asarray(pts, np.float64)
        return map_points(self.warp, np.asarray(pts, np.float64) + self.off) - self.off

    def pt(self, x: float, y: float) -> tuple[int, int]:
        """A point for OpenCV's fixed-point drawing (4 fractional bits)."""
        h = self._h
        if h is None:
            return _pt(x, y)
        fx, fy = x + self._ox, y + self._oy
        w = max(h[6] * fx + h[7] * fy + h[8], 1e-6)  # as map_points: behind = far away
        u = min(max((h[0] * fx + h[1] * fy + h[2]) / w, -_FAR), _FAR) - self._ox
        v = min(max((h[3] * fx + h[4] * fy + h[5]) / w, -_FAR), _FAR) - self._oy
        return _pt(u, v)

    def poly(self, pts: np.ndarray) -> np.ndarray:
        """Polygon vertices for OpenCV's fixed-point drawing."""
        return np.round(self.xy(pts) * _ONE).astype(np.int32)


def warped_bbox(box: tuple[float, float, float, float], warp: Any
                ) -> tuple[float, float, float, float]:
    """The bounds of a fronto-parallel pixel box ``(x0, y0, x1, y1)`` in the view ``warp``
    (None: the box), with a margin for the widths the pen scales."""
    if warp is None:
        return box
    x0, y0, x1, y1 = box
    q = map_points(np.asarray(warp, np.float64),
                   np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1],
                             [(x0 + x1) / 2, y0], [(x0 + x1) / 2, y1]]))
    return (float(q[:, 0].min()) - 2, float(q[:, 1].min()) - 2, float(q[:, 0].max()) + 2,
            float(q[:, 1].max()) + 2)


def _thick(h: float, frac: float) -> int:
    return max(1, int(round(h * frac)))


def _draw_person(canvas: np.ndarray, cx: float, cy: float, c: Crossing, walked: float,
                 pen: Pen) -> None:
    h = c.height_px
    hs = h * pen.scale
    top = cy - 0.5 * h
    phase = 2 * math.pi * walked / max(c.stride_px, 1.0)
    swing = math.sin(phase)
    hip = (cx, top + 0.53 * h)
    shoulder_y = top + 0.19 * h
    leg_len, arm_len = 0.47 * h, 0.36 * h
    trousers, skin = c.colour2, (120, 150, 190)
    for sgn in (1.0, -1.0):  # legs
        a = sgn * 0.42 * swing
        foot = (hip[0] + leg_len * math.sin(a), hip[1] + leg_len * math.cos(a))
        cv2.line(canvas, pen.pt(*hip), pen.pt(*foot), trousers, _thick(hs, 0.085), cv2.LINE_AA,
                 _SHIFT)
        cv2.line(canvas, pen.pt(foot[0] - 0.03 * h, foot[1]), pen.pt(foot[0] + 0.05 * h, foot[1]),
                 (30, 30, 30), _thick(hs, 0.035), cv2.LINE_AA, _SHIFT)
    tw = 0.13 * h
    body = np.array([[cx - tw, shoulder_y], [cx + tw, shoulder_y], [cx + tw * 0.85, hip[1]],
                     [cx - tw * 0.85, hip[1]]])
    cv2.fillConvexPoly(canvas, pen.poly(body), c.colour, cv2.LINE_AA,
                       _SHIFT)
    if c.striped:
        dark = tuple(int(v * 0.55) for v in c.colour)
        n = 5
        for i in range(1, n):
            y = shoulder_y + (hip[1] - shoulder_y) * i / n
            cv2.line(canvas, pen.pt(cx - tw * 0.92, y), pen.pt(cx + tw * 0.92, y), dark,
                     _thick(hs, 0.018), cv2.LINE_AA, _SHIFT)
    for sgn in (1.0, -1.0):  # arms swing opposite to the legs
        a = -sgn * 0.35 * swing
        sh = (cx + sgn * tw * 0.95, shoulder_y + 0.02 * h)
        hand = (sh[0] + arm_len * math.sin(a), sh[1] + arm_len * math.cos(a))
        cv2.line(canvas, pen.pt(*sh), pen.pt(*hand), c.colour, _thick(hs, 0.06), cv2.LINE_AA,
                 _SHIFT)
        cv2.circle(canvas, pen.pt(*hand), max(1, int(0.03 * hs * _ONE)), skin, -1, cv2.LINE_AA,
                   _SHIFT)
    cv2.circle(canvas, pen.pt(cx, top + 0.08 * h), max(1, int(0.075 * hs * _ONE)), skin, -1,
               cv2.LINE_AA, _SHIFT)
    cv2.ellipse(canvas, pen.pt(cx, top + 0.06 * h), (int(0.078 * hs * _ONE), int(0.05 * hs * _ONE)),
                0, 180, 360, (40, 45, 60), -1, cv2.LINE_AA, _SHIFT)


def _draw_machine(canvas: np.ndarray, cx: float, cy: float, c: Crossing, walked: float,
                  pen: Pen) -> None:
    h = c.height_px
    hs = h * pen.scale
    w = 1.7 * h
    x0, x1 = cx - w / 2, cx + w / 2
    y0, y1 = cy - 0.22 * h, cy + 0.3 * h
    body = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    cv2.fillConvexPoly(canvas, pen.poly(body), c.colour, cv2.LINE_AA,
                       _SHIFT)
    # Hazard stripes along the bottom and a mast with a box on top.
    band_y0, band_y1 = y1 - 0.12 * h, y1
    step = 0.12 * h
    x = x0
    while x < x1 - step:
        poly = np.array([[x, band_y1], [x + step * 0.5, band_y1], [x + step, band_y0],
                         [x + step * 0.5, band_y0]])
        cv2.fillConvexPoly(canvas, pen.poly(poly), (20, 20, 20),
                           cv2.LINE_AA, _SHIFT)
        x += step
    mast = np.array([[cx - 0.06 * h, cy - 0.5 * h], [cx + 0.06 * h, cy - 0.5 * h],
                     [cx + 0.06 * h, y0], [cx - 0.06 * h, y0]])
    cv2.fillConvexPoly(canvas, pen.poly(mast), c.colour2, cv2.LINE_AA,
                       _SHIFT)
    box = np.array([[cx - 0.3 * h, cy - 0.5 * h], [cx + 0.2 * h, cy - 0.5 * h],
                    [cx + 0.2 * h, cy - 0.32 * h], [cx - 0.3 * h, cy - 0.32 * h]])
    cv2.fillConvexPoly(canvas, pen.poly(box), (70, 110, 150),
                       cv2.LINE_AA, _SHIFT)
    r = 0.13 * h
    ang = walked / max(r, 1.0)
    for wx in (x0 + 0.22 * w, x1 - 0.22 * w):
        wy = y1 + 0.02 * h
        cv2.circle(canvas, pen.pt(wx, wy), max(1, int(r * pen.scale * _ONE)), (25, 25, 25), -1,
                   cv2.LINE_AA, _SHIFT)
        for k in range(3):
            a = ang + k * 2 * math.pi / 3
            cv2.line(canvas, pen.pt(wx, wy), pen.pt(wx + 0.8 * r * math.cos(a), wy + 0.8 * r *
                     math.sin(a)), (150, 150, 150), _thick(hs, 0.02), cv2.LINE_AA, _SHIFT)


def schedule(
    lanes: int, duration: float, *, seed: int, fx: float, width: int, height: int,
    sender_distance: float, roi_centre: tuple[float, float], window_fraction: float = 0.5,
    front_fraction: float = 0.0, near_fraction: float = 0.0,
) -> list[Crossing]:
    """Every crossing of ``lanes`` lanes over ``[0, duration]`` s of clip time.

    ``near_fraction`` of those behind the sender walk right behind it (0.15-0.5 m behind the
    window plane, across its window row): the case where their motion and the sender's mix.
    """
    out: list[Crossing] = []
    for lane in range(lanes):
        rng = np.random.default_rng([seed, 0xD15, lane])
        t = -float(rng.uniform(0.0, 3.0))
        while t < duration:
            kind = "person" if rng.random() < 0.7 else "machine"
            in_front = bool(rng.random() < front_fraction) and sender_distance > 0.9
            near = False
            if in_front:  # between the camera and the sender, at least 0.5 m from each
                depth = float(rng.uniform(0.5, sender_distance - 0.4))
            else:
                near = near_fraction > 0 and bool(rng.random() < near_fraction)
                depth = sender_distance + (float(rng.uniform(0.15, 0.5)) if near
                                           else float(rng.uniform(0.4, 3.0)))
            s = fx / depth
            if kind == "person":
                height_m, speed_m = float(rng.uniform(1.6, 1.9)), float(rng.uniform(0.8, 1.6))
            else:
                height_m, speed_m = float(rng.uniform(0.6, 0.9)), float(rng.uniform(0.4, 1.0))
            hpx = height_m * s
            crosses = bool(rng.random() < window_fraction)
            crosses = crosses or near
            if crosses:  # the body passes through the sender's window row
                y = roi_centre[1] + float(rng.uniform(-0.25, 0.25)) * hpx
            else:
                y = float(rng.uniform(0.1, 0.9)) * height
            direction = 1.0 if rng.random() < 0.5 else -1.0
            half = hpx * (0.33 if kind == "person" else 0.85) + 4
            x_start = -half if direction > 0 else width + half
            speed_px = direction * speed_m * s
            crossing_time = (width + 2 * half) / abs(speed_px)
            colour = tuple(int(v) for v in rng.integers(30, 230, 3))
            colour2 = tuple(int(v) for v in rng.integers(20, 140, 3))
            out.append(
                Crossing(kind, t, t + crossing_time, x_start, speed_px, y, hpx, colour, colour2,
                         bool(rng.random() < 0.5), 0.75 * s, crosses, in_front, depth)
            )
            t += crossing_time + float(rng.uniform(0.3, 4.0))
    out.sort(key=lambda c: c.t_start)
    return out
