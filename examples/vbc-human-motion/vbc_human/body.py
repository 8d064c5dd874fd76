"""A person as the camera sees one: torso, head, both arms and a hand holding a marker.

A :class:`vbc_sim.SenderModel` (the simulator's public ``sender=`` hook). The "TCP" the
simulator moves is the held object's centre. The body is not rigid: the shoulder and torso
follow the hand by ``follow`` of its displacement (people lean into the motion) and sway
slowly on their own, the elbow bends between shoulder and hand, so the moving silhouette is
large, offset from the hand and moves by different amounts in different parts.
Geometry in window-plane metres (x right, y up, origin at the circle's centre).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from vbc_sim import EffectorDrawer, EffectorView

_SHIFT = 4
_ONE = 1 << _SHIFT

_SKIN = (120, 150, 205)
_SKIN_DARK = (95, 120, 170)
_HAIR = (40, 45, 55)
_SHIRT = (150, 90, 60)
_SHIRT_STRIPE = (110, 60, 40)
_MARKER = (40, 140, 235)
_MARKER_RIM = (25, 60, 120)

ToPx = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class HumanBody:
    """Front view of a person tracing the circle with the right hand (metres)."""

    #: Torso centre (chest) relative to the circle centre, and its width / height.
    torso: tuple[float, float] = (0.38, -0.38)
    torso_size: tuple[float, float] = (0.40, 0.58)
    #: The tracing arm's shoulder (image left of the torso) and the other shoulder.
    shoulder: tuple[float, float] = (0.20, -0.12)
    head_radius: float = 0.095
    upper_arm_width: float = 0.09
    forearm_width: float = 0.07
    hand_radius: float = 0.045
    marker_radius: float = 0.04
    #: Fraction of the hand's displacement the shoulder and torso follow.
    follow: float = 0.12
    #: Peak slow sway of the whole body (m) and its two frequencies (Hz).
    sway_m: float = 0.012
    sway_hz: tuple[float, float] = (0.23, 0.61)

    def body_offset(self, tcp: np.ndarray, t: float) -> np.ndarray:
        """How far the torso/shoulders are displaced for hand position(s) ``tcp`` at ``t``."""
        f1, f2 = self.sway_hz
        sway = self.sway_m * np.array([
            0.6 * math.sin(2 * math.pi * f1 * t) + 0.4 * math.sin(2 * math.pi * f2 * t + 1.0),
            0.3 * math.sin(2 * math.pi * f1 * t + 2.0),
        ])
        return self.follow * np.asarray(tcp, float) + sway

    def _parts(self, tcp: np.ndarray, t: float) -> dict[str, np.ndarray]:
        off = self.body_offset(tcp, t)
        shoulder = np.array(self.shoulder) + off
        hand = np.asarray(tcp, float) + np.array([0.015, -0.03])
        reach = hand - shoulder
        # The elbow sags below the shoulder-hand line (the arm is bent and foreshortened).
        elbow = shoulder + 0.5 * reach + np.array([0.03, -0.11])
        return {"shoulder": shoulder, "elbow": elbow, "hand": hand,
                "torso": np.array(self.torso) + off, "tcp": np.asarray(tcp, float)}

    def bbox_px(
        self, tcp: np.ndarray, to_px: ToPx, px_per_m: float, margin_px: float = 3.0,
    ) -> tuple[float, float, float, float]:
        """Pixel box of the whole person over every hand position in ``tcp`` (any time)."""
        tcp = np.asarray(tcp, float).reshape(-1, 2)
        off = self.follow * tcp
        tw, th = self.torso_size
        hr = self.head_radius
        pts = [tcp, np.array(self.shoulder) + off, np.array(self.torso) + off]
        corners = np.array([[-tw / 2 - 0.05, -th / 2], [tw / 2 + 0.05, th / 2 + 0.06 + 2.2 * hr]])
        pts.append((np.array(self.torso) + off)[:, None, :].repeat(2, 1).reshape(-1, 2)
                   + np.tile(corners, (len(tcp), 1)))
        elbow = np.array(self.shoulder) + off + 0.5 * (tcp - np.array(self.shoulder) - off)
        pts.append(elbow + np.array([0.03, -0.11]))
        px = to_px(np.concatenate(pts))
        r = (self.sway_m + 0.06) * px_per_m + margin_px
        return (px[:, 0].min() - r, px[:, 1].min() - r, px[:, 0].max() + r, px[:, 1].max() + r)

    def draw(
        self, canvas: np.ndarray, tcp: np.ndarray, to_px: ToPx, px_per_m: float,
        t: float = 0.0, drawers: Sequence[EffectorDrawer] = (), dt: float = 0.0,
    ) -> None:
        """Draw the person with the held marker at ``tcp`` (m) on ``canvas`` (in place)."""
        j = self._parts(tcp, t)
        s = px_per_m
        torso = to_px(j["torso"])
        tw, th = self.torso_size[0] * s, self.torso_size[1] * s
        _torso(canvas, torso, tw, th)
        neck = torso + np.array([0.0, -th / 2 - 0.03 * s])
        _ellipse(canvas, neck, 0.05 * s, 0.05 * s, _SKIN_DARK)
        head = torso + np.array([0.0, -th / 2 - 0.05 * s - self.head_radius * s])
        _ellipse(canvas, head, 0.8 * self.head_radius * s, self.head_radius * s, _SKIN)
        _ellipse(canvas, head + np.array([0.0, -0.55 * self.head_radius * s]),
                 0.82 * self.head_radius * s, 0.5 * self.head_radius * s, _HAIR)
        # The other arm hangs by the torso's far side.
        other = torso + np.array([tw / 2, -th / 2 + 0.04 * s])
        _limb(canvas, other, other + np.array([0.04 * s, 0.45 * s]), 0.08 * s, _SHIRT)
        shoulder, elbow, hand, c = (to_px(j[k]) for k in ("shoulder", "elbow", "hand", "tcp"))
        _limb(canvas, shoulder, elbow, self.upper_arm_width * s, _SHIRT)
        _limb(canvas, elbow, hand, self.forearm_width * s, _SKIN_DARK)
        _ellipse(canvas, hand, self.hand_radius * s, 0.85 * self.hand_radius * s, _SKIN)
        _ellipse(canvas, c, self.marker_radius * s, self.marker_radius * s, _MARKER_RIM)
        _ellipse(canvas, c, 0.75 * self.marker_radius * s, 0.75 * self.marker_radius * s,
                 _MARKER)
        if drawers:
            view = EffectorView(float(c[0]), float(c[1]), s, t, float(tcp[0]), float(tcp[1]), dt)
            for drawer in drawers:
                drawer(canvas, view)


def _fix(p: np.ndarray) -> tuple[int, int]:
    return (int(round(float(p[0]) * _ONE)), int(round(float(p[1]) * _ONE)))


def _ellipse(canvas: np.ndarray, c: np.ndarray, rx: float, ry: float,
             colour: tuple[int, int, int]) -> None:
    axes = (max(1, int(round(rx * _ONE))), max(1, int(round(ry * _ONE))))
    cv2.ellipse(canvas, _fix(c), axes, 0.0, 0.0, 360.0, colour, -1, cv2.LINE_AA, _SHIFT)


def _poly(canvas: np.ndarray, pts: np.ndarray, colour: tuple[int, int, int]) -> None:
    fixed = np.round(np.asarray(pts) * _ONE).astype(np.int32)
    cv2.fillConvexPoly(canvas, fixed, colour, cv2.LINE_AA, _SHIFT)


def _limb(canvas: np.ndarray, a: np.ndarray, b: np.ndarray, width: float,
          colour: tuple[int, int, int]) -> None:
    """A rounded limb from ``a`` to ``b`` (px)."""
    d = b - a
    n = float(np.hypot(*d))
    r = width / 2
    if n > 1e-6:
        perp = np.array([-d[1], d[0]]) / n * r
        _poly(canvas, np.stack([a + perp, b + perp, b - perp, a - perp]), colour)
    _ellipse(canvas, a, r, r, colour)
    _ellipse(canvas, b, r, r, colour)


def _torso(canvas: np.ndarray, c: np.ndarray, w: float, h: float) -> None:
    """A tapered shirt with horizontal stripes (texture, so body motion shows in the image)."""
    top, bottom = c[1] - h / 2, c[1] + h / 2
    pts = np.array([[c[0] - w / 2, top], [c[0] + w / 2, top],
                    [c[0] + 0.4 * w, bottom], [c[0] - 0.4 * w, bottom]])
    _poly(canvas, pts, _SHIRT)
    band = max(0.8, 0.025 * h)
    for k in range(1, 5):
        y = top + h * k / 5
        half = w / 2 - 0.1 * w * k / 5
        _poly(canvas, np.array([[c[0] - half, y - band], [c[0] + half, y - band],
                                [c[0] + half, y + band], [c[0] - half, y + band]]),
              _SHIRT_STRIPE)
