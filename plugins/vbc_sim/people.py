"""Articulated walking people: a gait, clothing texture, the near limbs over the far ones.

The simple passer-by of :mod:`vbc_sim.distractors` swings straight sticks. A real person
behind a sender is what most often fools a motion decoder: legs that swing forward and back
at walking cadence (about 1.7 steps per second) with a knee that bends in the swing phase,
arms that swing opposite to the legs with a bent elbow, a body that bobs twice per gait cycle,
and clothes with texture (stripes, checks, a hi-vis vest's reflective bands) and shading.
:func:`articulate` turns the schedule's people into :class:`WalkingPerson` (same timing and
place, so the ground truth's crossings are unchanged) with a seeded look and gait.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import cv2
import numpy as np

from .distractors import Crossing, Pen, warped_bbox

_SHIFT = 4
_ONE = 1 << _SHIFT

#: Clothing patterns a person's shirt is drawn with.
SHIRTS = ("plain", "stripes", "checks", "vest")
_TROUSERS = ((120, 80, 40), (40, 40, 45), (110, 150, 170), (70, 90, 60), (150, 150, 150))
_SKIN = ((120, 150, 190), (90, 120, 165), (60, 85, 120), (150, 175, 215))
_HAIR = ((30, 35, 45), (40, 60, 90), (120, 150, 180), (200, 200, 200))


@dataclass(frozen=True)
class WalkingPerson(Crossing):
    """A :class:`Crossing` person drawn with a walking gait and textured clothes."""

    shirt: str = "plain"
    skin: tuple[int, int, int] = (120, 150, 190)
    hair: tuple[int, int, int] = (30, 35, 45)
    #: Length of one gait cycle (two steps), px of travel.
    cycle_px: float = 100.0
    #: Phase of the gait at ``t_start`` (rad).
    phase0: float = 0.0

    @property
    def half_width_px(self) -> float:
        return self.height_px * 0.36

    def bbox_px(self, t0: float, t1: float) -> tuple[float, float, float, float]:
        xa, xb = float(self.x_at(t0)), float(self.x_at(t1))
        hw, hh = self.half_width_px + 2, self.height_px * 0.56 + 2
        return warped_bbox((min(xa, xb) - hw, self.y_centre - hh, max(xa, xb) + hw,
                            self.y_centre + hh), self.warp)

    def pose(self, t: float) -> dict[str, tuple[float, float]]:
        """Joint positions (fronto-parallel frame px) at clip time ``t``: the gait model, for
        drawing and tests."""
        h = self.height_px
        walked = abs(self.speed_px) * (t - self.t_start)
        ph = self.phase0 + 2 * math.pi * walked / max(self.cycle_px, 1.0)
        fwd = 1.0 if self.speed_px >= 0 else -1.0
        cx = float(self.x_at(t))
        bob = 0.012 * h * math.cos(2 * ph)  # lowest at mid-stance, twice per cycle
        top = self.y_centre - 0.5 * h + bob
        hip = (cx, top + 0.53 * h)
        neck = (cx + fwd * 0.01 * h, top + 0.17 * h)
        out = {"hip": hip, "neck": neck, "head": (neck[0] + fwd * 0.01 * h, top + 0.08 * h)}
        thigh, shin, upper, fore = 0.245 * h, 0.245 * h, 0.19 * h, 0.17 * h
        for name, p in (("near", ph), ("far", ph + math.pi)):
            a = math.radians(24.0) * math.sin(p)  # thigh forward of vertical
            knee_flex = math.radians(6.0 + 50.0 * max(0.0, math.cos(p)) ** 1.5)
            knee = (hip[0] + fwd * thigh * math.sin(a), hip[1] + thigh * math.cos(a))
            b = a - knee_flex  # the shin folds back in the swing
            ankle = (knee[0] + fwd * shin * math.sin(b), knee[1] + shin * math.cos(b))
            out[f"{name}_knee"], out[f"{name}_ankle"] = knee, ankle
            s = -math.radians(20.0) * math.sin(p)  # the arm opposite to its leg
            e = s + math.radians(18.0 + 14.0 * max(0.0, math.sin(-p)))
            sh = (neck[0], neck[1] + 0.03 * h)
            elbow = (sh[0] + fwd * upper * math.sin(s), sh[1] + upper * math.cos(s))
            hand = (elbow[0] + fwd * fore * math.sin(e), elbow[1] + fore * math.cos(e))
            out[f"{name}_shoulder"], out[f"{name}_elbow"], out[f"{name}_hand"] = sh, elbow, hand
        return out

    def draw(self, canvas: np.ndarray, ox: float, oy: float, t: float) -> None:
        """Draw at clip time ``t`` on a canvas whose top-left is frame pixel (ox, oy)."""
        h = self.height_px
        p = {k: (v[0] - ox, v[1] - oy) for k, v in self.pose(t).items()}
        pen = self.pen(ox, oy, t)
        hs = h * pen.scale
        trousers, shirt = self.colour2, self.colour
        far_t, far_s = _dim(trousers, 0.7), _dim(shirt, 0.7)
        # far limbs first (in shadow), then the body, then the near limbs
        self._leg(canvas, pen, p, "far", far_t, h)
        self._arm(canvas, pen, p, "far", far_s, h)
        self._torso(canvas, pen, p, h)
        self._leg(canvas, pen, p, "near", trousers, h)
        self._arm(canvas, pen, p, "near", shirt, h)
        head = p["head"]
        _disc(canvas, pen, head, 0.07 * h, self.skin)
        cv2.ellipse(canvas, pen.pt(head[0], head[1] - 0.02 * h),
                    (max(1, int(0.074 * hs * _ONE)), max(1, int(0.05 * hs * _ONE))), 0, 180, 360,
                    self.hair, -1, cv2.LINE_AA, _SHIFT)

    def _leg(self, canvas: np.ndarray, pen: Pen, p: dict, side: str, colour: tuple,
             h: float) -> None:
        hs = h * pen.scale
        _seg(canvas, pen, p["hip"], p[f"{side}_knee"], colour, _w(hs, 0.075))
        _seg(canvas, pen, p[f"{side}_knee"], p[f"{side}_ankle"], colour, _w(hs, 0.06))
        a = p[f"{side}_ankle"]
        fwd = 1.0 if self.speed_px >= 0 else -1.0
        _seg(canvas, pen, (a[0] - fwd * 0.015 * h, a[1] + 0.01 * h),
             (a[0] + fwd * 0.055 * h, a[1] + 0.012 * h), (28, 28, 30), _w(hs, 0.03))

    def _arm(self, canvas: np.ndarray, pen: Pen, p: dict, side: str, colour: tuple,
             h: float) -> None:
        hs = h * pen.scale
        _seg(canvas, pen, p[f"{side}_shoulder"], p[f"{side}_elbow"], colour, _w(hs, 0.055))
        _seg(canvas, pen, p[f"{side}_elbow"], p[f"{side}_hand"], colour, _w(hs, 0.045))
        _disc(canvas, pen, p[f"{side}_hand"], 0.025 * h, self.skin)

    def _torso(self, canvas: np.ndarray, pen: Pen, p: dict, h: float) -> None:
        neck, hip = p["neck"], p["hip"]
        hs = h * pen.scale
        tw = 0.11 * h
        body = np.array([[neck[0] - tw, neck[1]], [neck[0] + tw, neck[1]],
                         [hip[0] + tw * 0.85, hip[1]], [hip[0] - tw * 0.85, hip[1]]])
        shirt = self.colour
        _poly(canvas, pen, body, shirt)
        # shading: the side away from the ceiling light's azimuth is darker
        shade = np.array([[neck[0] + tw * 0.35, neck[1]], [neck[0] + tw, neck[1]],
                          [hip[0] + tw * 0.85, hip[1]], [hip[0] + tw * 0.3, hip[1]]])
        _poly(canvas, pen, shade, _dim(shirt, 0.78))
        y0, y1 = neck[1], hip[1]
        x0, x1 = min(neck[0], hip[0]) - tw * 0.85, max(neck[0], hip[0]) + tw * 0.85
        if self.shirt == "stripes":
            ink = _dim(shirt, 0.5)
            for k in range(1, 7):
                y = y0 + (y1 - y0) * k / 7
                _seg(canvas, pen, (x0 + 1, y), (x1 - 1, y), ink, _w(hs, 0.012))
        elif self.shirt == "checks":
            ink = _dim(shirt, 0.55)
            for k in range(1, 6):
                y = y0 + (y1 - y0) * k / 6
                _seg(canvas, pen, (x0 + 1, y), (x1 - 1, y), ink, _w(hs, 0.008))
            for k in range(1, 4):
                x = x0 + (x1 - x0) * k / 4
                _seg(canvas, pen, (x, y0 + 1), (x, y1 - 1), ink, _w(hs, 0.008))
        elif self.shirt == "vest":
            for f in (0.45, 0.75):
                y = y0 + (y1 - y0) * f
                _seg(canvas, pen, (x0 + 1, y), (x1 - 1, y), (215, 225, 230), _w(hs, 0.02))


def articulate(crossings: list[Crossing], seed: int) -> list[Crossing]:
    """The same crossings with every person a :class:`WalkingPerson` (seeded look and gait)."""
    out: list[Crossing] = []
    for k, c in enumerate(crossings):
        if c.kind != "person":
            out.append(c)
            continue
        rng = np.random.default_rng([seed, 0x9E0, k])
        shirt = SHIRTS[int(rng.integers(len(SHIRTS)))]
        colour = (40, 220, 235) if shirt == "vest" else c.colour
        # a gait cycle is two steps of ~0.41 body heights each
        cycle = 2 * float(rng.uniform(0.38, 0.45)) * c.height_px
        base = {f.name: getattr(c, f.name) for f in dataclasses.fields(Crossing)}
        base["colour"] = colour
        base["colour2"] = _TROUSERS[int(rng.integers(len(_TROUSERS)))]
        out.append(WalkingPerson(
            **base, shirt=shirt, skin=_SKIN[int(rng.integers(len(_SKIN)))],
            hair=_HAIR[int(rng.integers(len(_HAIR)))], cycle_px=cycle,
            phase0=float(rng.uniform(0, 2 * math.pi))))
    return out


def _w(h: float, frac: float) -> int:
    return max(1, int(round(h * frac)))


def _dim(colour: tuple, f: float) -> tuple[int, int, int]:
    return tuple(int(v * f) for v in colour)  # type: ignore[return-value]


def _seg(canvas: np.ndarray, pen: Pen, a: tuple, b: tuple, colour: tuple, width: int) -> None:
    cv2.line(canvas, pen.pt(*a), pen.pt(*b), colour, width, cv2.LINE_AA, _SHIFT)


def _disc(canvas: np.ndarray, pen: Pen, c: tuple, r: float, colour: tuple) -> None:
    cv2.circle(canvas, pen.pt(*c), max(1, int(r * pen.scale * _ONE)), colour, -1, cv2.LINE_AA,
               _SHIFT)


def _poly(canvas: np.ndarray, pen: Pen, pts: np.ndarray, colour: tuple) -> None:
    cv2.fillConvexPoly(canvas, pen.poly(pts), colour, cv2.LINE_AA, _SHIFT)
