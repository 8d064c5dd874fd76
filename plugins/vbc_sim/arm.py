"""The sender as the camera sees it: a whole arm, not only its tool.

A front view of a UR-like arm whose tool faces the receiver: a fixed base and shoulder, an
elbow that follows the TCP only partly ("fixed-ish"), a forearm from the elbow to a wrist
assembly that translates rigidly with the TCP, and a textured tool flange with a two-finger
gripper centred on the TCP. The moving blob is therefore larger than, and offset from, the
TCP, which is what a real recording shows.

Geometry is in window-plane metres relative to the window centre (x right, y up); drawing is
in pixels with cv2's fixed-point ``shift`` so that sub-pixel motion at 5 m is rendered.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import cv2
import numpy as np

from .errors import SimError

_SHIFT = 4
_ONE = 1 << _SHIFT

# BGR colours (0..255) of a UR-like arm.
_LINK = (196, 200, 204)
_LINK_DARK = (150, 154, 158)
_CAP = (205, 160, 95)
_RING = (60, 62, 66)
_FLANGE = (88, 90, 96)
_GRIPPER = (38, 38, 42)
_FINGER = (175, 178, 182)
_LABEL = (235, 236, 238)


@dataclass(frozen=True)
class EffectorView:
    """Where the TCP is on the canvas a drawer gets, so extensions (an LED) can draw on it."""

    #: TCP in canvas pixel coordinates (the canvas may be a crop of the frame).
    u: float
    v: float
    #: Pixels per metre at the sender's distance.
    px_per_m: float
    #: Trajectory time of this (sub-frame) drawing, s.
    t: float
    #: TCP in window-plane metres.
    x: float
    y: float
    #: Length of the exposure slice this drawing stands for (s): the drawings of one frame
    #: are averaged, so a light should show its mean level over ``[t - dt/2, t + dt/2]``.
    dt: float = 0.0


#: ``drawer(canvas_bgr_uint8, view)``: draws extra elements on the end effector in place.
EffectorDrawer = Callable[[np.ndarray, EffectorView], None]


@runtime_checkable
class SenderModel(Protocol):
    """What the renderer needs of a sender's body (the arm here; a human sender later)."""

    def bbox_px(
        self, tcp: np.ndarray, to_px: Callable[[np.ndarray], np.ndarray], px_per_m: float,
        margin_px: float = 3.0,
    ) -> tuple[float, float, float, float]: ...

    def draw(
        self, canvas: np.ndarray, tcp: np.ndarray, to_px: Callable[[np.ndarray], np.ndarray],
        px_per_m: float, t: float = 0.0, drawers: Sequence[EffectorDrawer] = (),
        dt: float = 0.0,
    ) -> None: ...


@dataclass(frozen=True)
class ArmModel:
    """Front-view arm geometry (metres); ``side`` +1 puts the base lower right, -1 lower left."""

    side: int = 1
    base: tuple[float, float] = (0.34, -0.62)
    shoulder_rise: float = 0.12
    elbow: tuple[float, float] = (0.40, 0.06)
    #: Fraction of the TCP's displacement the elbow follows (0 fixed, 1 rigid).
    elbow_follow: float = 0.35
    #: Wrist assembly centre relative to the TCP (moves rigidly with it).
    wrist: tuple[float, float] = (0.075, 0.07)
    upper_width: float = 0.09
    fore_width: float = 0.072
    joint_radius: float = 0.058
    wrist_radius: float = 0.046
    flange_radius: float = 0.034
    gripper_size: tuple[float, float] = (0.105, 0.05)
    finger_size: tuple[float, float] = (0.02, 0.065)

    def __post_init__(self) -> None:
        if self.side not in (1, -1):
            raise SimError(f"arm side must be 1 (right) or -1 (left), got {self.side}")
        if not 0.0 <= self.elbow_follow <= 1.0:
            raise SimError(f"elbow_follow must be in [0, 1], got {self.elbow_follow}")

    def joints(self, tcp: np.ndarray) -> dict[str, np.ndarray]:
        """Joint positions (m) for TCP positions ``tcp`` of shape (..., 2)."""
        tcp = np.asarray(tcp, dtype=np.float64)
        m = np.array([self.side, 1.0])
        base = np.broadcast_to(np.array(self.base) * m, tcp.shape)
        shoulder = base + np.array([0.0, self.shoulder_rise])
        elbow = np.array(self.elbow) * m + self.elbow_follow * tcp
        wrist = tcp + np.array(self.wrist) * m
        return {"base": base, "shoulder": shoulder, "elbow": elbow, "wrist": wrist, "tcp": tcp}

    @property
    def reach_radius(self) -> float:
        """The largest half-size of any drawn part (m), a margin for bounding boxes."""
        return max(self.joint_radius, self.upper_width, 0.5 * self.gripper_size[0] + 0.02, 0.09)

    def bbox_px(
        self, tcp: np.ndarray, to_px: Callable[[np.ndarray], np.ndarray], px_per_m: float,
        margin_px: float = 3.0,
    ) -> tuple[float, float, float, float]:
        """Pixel bounding box (x0, y0, x1, y1) of the arm over all TCP positions ``tcp``."""
        pts = np.concatenate([to_px(p).reshape(-1, 2) for p in self.joints(tcp).values()])
        r = self.reach_radius * px_per_m + margin_px
        return (pts[:, 0].min() - r, pts[:, 1].min() - r, pts[:, 0].max() + r,
                pts[:, 1].max() + r)

    def draw(
        self, canvas: np.ndarray, tcp: np.ndarray, to_px: Callable[[np.ndarray], np.ndarray],
        px_per_m: float, t: float = 0.0, drawers: Sequence[EffectorDrawer] = (),
        dt: float = 0.0,
    ) -> None:
        """Draw the arm with its TCP at ``tcp`` (m); ``to_px`` maps metres to canvas px."""
        tcp = np.asarray(tcp, np.float64)
        j = self.joints(tcp)
        px = to_px(np.stack([j["base"], j["shoulder"], j["elbow"], j["wrist"], j["tcp"]]))
        base, shoulder, elbow, wrist, c = (tuple(map(float, p)) for p in px)
        s = px_per_m
        _circle(canvas, base, 0.11 * s, _RING)
        _circle(canvas, base, 0.085 * s, _LINK_DARK)
        _link(canvas, base, shoulder, 0.12 * s, _LINK_DARK)
        _joint(canvas, shoulder, self.joint_radius * s)
        _link(canvas, shoulder, elbow, self.upper_width * s, _LINK, stripes=3)
        _joint(canvas, elbow, self.joint_radius * 0.9 * s)
        _link(canvas, elbow, wrist, self.fore_width * s, _LINK, stripes=2)
        _joint(canvas, wrist, self.wrist_radius * s)
        _link(canvas, wrist, c, 0.06 * s, _LINK_DARK)
        self._draw_tool(canvas, c, s)
        if drawers:
            view = EffectorView(c[0], c[1], s, t, float(tcp[0]), float(tcp[1]), dt)
            for drawer in drawers:
                drawer(canvas, view)

    def _draw_tool(self, canvas: np.ndarray, c: tuple[float, float], s: float) -> None:
        """Flange with bolt holes, gripper body with a label, two aluminium fingers."""
        cx, cy = c
        gw, gh = self.gripper_size[0] * s, self.gripper_size[1] * s
        fw, fh = self.finger_size[0] * s, self.finger_size[1] * s
        _rect(canvas, c, gw, gh, _GRIPPER)
        for sx in (-1.0, 1.0):
            fc = (cx + sx * (gw / 2 - fw / 2), cy)
            _rect(canvas, fc, fw, fh, _FINGER)
            _rect(canvas, fc, fw * 0.35, fh, _RING)
        _circle(canvas, c, self.flange_radius * s, _FLANGE)
        _circle(canvas, c, self.flange_radius * 0.45 * s, _RING)
        hole_r = 0.72 * self.flange_radius * s
        dot = max(0.55, 0.0045 * s)
        for k in range(6):
            a = k * math.pi / 3 + 0.3
            _circle(canvas, (cx + hole_r * math.cos(a), cy + hole_r * math.sin(a)), dot, _LABEL)
        _rect(canvas, (cx, cy + gh * 0.38), gw * 0.3, gh * 0.12, _LABEL)


Point = tuple[float, float]


def _fix(p: Point) -> tuple[int, int]:
    return (int(round(p[0] * _ONE)), int(round(p[1] * _ONE)))


def _circle(canvas: np.ndarray, c: Point, r: float, colour: tuple[int, int, int]) -> None:
    cv2.circle(canvas, _fix(c), max(1, int(round(r * _ONE))), colour, -1, cv2.LINE_AA, _SHIFT)


def _poly(canvas: np.ndarray, pts: Sequence[Point], colour: tuple[int, int, int]) -> None:
    fixed = np.array([_fix(p) for p in pts], np.int32)
    cv2.fillConvexPoly(canvas, fixed, colour, cv2.LINE_AA, _SHIFT)


def _rect(canvas: np.ndarray, c: Point, w: float, h: float, colour: tuple[int, int, int]) -> None:
    x, y, hw, hh = c[0], c[1], w / 2, h / 2
    _poly(canvas, ((x - hw, y - hh), (x + hw, y - hh), (x + hw, y + hh), (x - hw, y + hh)), colour)


def _quad(m: Point, q: Point, p: Point) -> tuple[Point, Point, Point, Point]:
    """The rectangle centred on ``m`` with half-axes ``q`` (along) and ``p`` (across)."""
    return ((m[0] - q[0] + p[0], m[1] - q[1] + p[1]), (m[0] + q[0] + p[0], m[1] + q[1] + p[1]),
            (m[0] + q[0] - p[0], m[1] + q[1] - p[1]), (m[0] - q[0] - p[0], m[1] - q[1] - p[1]))


def _link(
    canvas: np.ndarray, a: Point, b: Point, width: float, colour: tuple[int, int, int],
    stripes: int = 0,
) -> None:
    """A rounded tube from ``a`` to ``b`` with dark bands across it (texture for the flow)."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    n = math.hypot(dx, dy)
    if n < 1e-6:
        _circle(canvas, a, width / 2, colour)
        return
    ux, uy = dx / n, dy / n
    perp = (-uy * width / 2, ux * width / 2)
    mid = ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
    _poly(canvas, _quad(mid, (dx / 2, dy / 2), perp), colour)
    _circle(canvas, a, width / 2, colour)
    _circle(canvas, b, width / 2, colour)
    band = max(0.6, 0.07 * width)
    for i in range(1, stripes + 1):
        f = i / (stripes + 1)
        _poly(canvas, _quad((a[0] + dx * f, a[1] + dy * f), (ux * band, uy * band), perp),
              _LINK_DARK)
    if stripes:
        f = 0.5 / (stripes + 1)
        q = min(n * 0.12, 3 * width)
        _poly(canvas, _quad((a[0] + dx * f, a[1] + dy * f), (ux * q, uy * q),
                            (perp[0] * 0.45, perp[1] * 0.45)), _LABEL)


def _joint(canvas: np.ndarray, c: Point, r: float) -> None:
    """A joint housing: dark ring, light-blue cap."""
    _circle(canvas, c, r, _RING)
    _circle(canvas, c, r * 0.78, _CAP)
    _circle(canvas, c, r * 0.3, _LINK)
