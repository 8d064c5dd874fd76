"""Shaded 3-D arm bodies: the sender (and other arms) as real cells show them.

The flat :class:`~vbc_sim.arm.ArmModel` is one grey-and-blue drawing. Real senders are other
makes: a UR-like grey arm with blue joint caps, a heavy orange industrial arm with box links,
a slim white cobot. What a decoder meets on them is shading (a link is a cylinder lit from
one side: a dark edge, a lit flank, a specular streak that stays put while the link moves),
links that hide each other where they cross (drawn far to near), and round parts seen
obliquely (under an oblique view every circle is drawn as the ellipse the view's local
Jacobian makes of it, and every width is measured across the link in the window plane).

Each kind is a :class:`ArmShape` (geometry in window-plane metres, as ``ArmModel``'s, plus
colours, widths and link depth order); :class:`ShadedArm` is a ``SenderModel``. Drawing is
one ``cv2`` primitive per shading band (6 per link), at 1/16 px precision.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np

from .arm import ArmModel, EffectorDrawer, EffectorView
from .errors import SimError

_SHIFT = 4
_ONE = 1 << _SHIFT

Colour = tuple[int, int, int]

#: Shading bands across a tube (more: smoother, slower).
_BANDS = 6


@dataclass(frozen=True)
class ArmShape:
    """One make of arm: joint geometry (``ArmModel`` fields) and its look."""

    name: str
    geometry: ArmModel
    link: Colour
    joint: Colour
    ring: Colour
    base_colour: Colour
    tool: Colour
    finger: Colour
    #: "tube" (round links) or "box" (cast box links with a lit front and a darker side).
    link_style: str = "tube"
    #: Specular strength and shininess of the paint (0: matte).
    specular: float = 0.5
    shininess: float = 24.0
    base_width: float = 0.14
    #: Depth (towards the camera, m) of base, upper arm, forearm, wrist+tool: parts are drawn
    #: far to near, so a nearer link hides a farther one where they cross.
    depths: tuple[float, float, float, float] = (0.0, 0.05, 0.12, 0.2)


ARM_SHAPES: dict[str, ArmShape] = {
    "ur": ArmShape(
        "ur", ArmModel(), link=(196, 200, 204), joint=(205, 160, 95), ring=(60, 62, 66),
        base_colour=(150, 154, 158), tool=(40, 40, 44), finger=(175, 178, 182)),
    "industrial": ArmShape(
        "industrial",
        ArmModel(base=(0.42, -0.72), shoulder_rise=0.2, elbow=(0.52, 0.22), wrist=(0.1, 0.05),
                 upper_width=0.16, fore_width=0.12, joint_radius=0.095, wrist_radius=0.07,
                 flange_radius=0.045, gripper_size=(0.13, 0.07), finger_size=(0.025, 0.08)),
        link=(20, 110, 235), joint=(25, 120, 240), ring=(45, 45, 50), base_colour=(70, 70, 76),
        tool=(55, 55, 60), finger=(150, 150, 155), link_style="box", specular=0.35,
        shininess=12.0, base_width=0.26, depths=(0.0, 0.14, 0.06, 0.2)),
    "cobot": ArmShape(
        "cobot",
        ArmModel(base=(0.26, -0.55), shoulder_rise=0.09, elbow=(0.3, -0.03), wrist=(0.06, 0.06),
                 upper_width=0.062, fore_width=0.052, joint_radius=0.045, wrist_radius=0.036,
                 flange_radius=0.028, gripper_size=(0.08, 0.04), finger_size=(0.016, 0.05)),
        link=(236, 236, 234), joint=(225, 225, 222), ring=(150, 140, 120),
        base_colour=(200, 200, 198), tool=(35, 35, 38), finger=(190, 190, 195),
        specular=0.7, shininess=40.0, base_width=0.1),
}

#: The 3-D kinds a seeded draw picks from (``arm="random"``).
ARM_KINDS: tuple[str, ...] = tuple(ARM_SHAPES)


def _unit(v: Sequence[float]) -> np.ndarray:
    a = np.asarray(v, np.float64)
    return a / np.linalg.norm(a)


@dataclass(frozen=True)
class ShadedArm:
    """A shaded arm of ``kind`` (see :data:`ARM_SHAPES`) with its base on ``side``.

    ``light`` is the direction towards the light in image axes (x right, y down, z towards
    the camera); a workshop's ceiling light comes from above and in front.
    """

    kind: str = "ur"
    side: int = 1
    elbow_follow: float = 0.35
    light: tuple[float, float, float] = (-0.35, -0.55, 0.76)
    _shape: ArmShape = field(init=False, repr=False, compare=False)
    _geom: ArmModel = field(init=False, repr=False, compare=False)
    #: Pens by view Jacobian (fixed for a clip's view, so made once).
    _pens: dict = field(init=False, repr=False, compare=False, default_factory=dict)

    def __post_init__(self) -> None:
        if self.kind not in ARM_SHAPES:
            raise SimError(f"unknown arm {self.kind!r} (choose from {', '.join(ARM_SHAPES)})")
        shape = ARM_SHAPES[self.kind]
        object.__setattr__(self, "_shape", shape)
        g = shape.geometry
        object.__setattr__(self, "_geom", ArmModel(
            side=self.side, base=g.base, shoulder_rise=g.shoulder_rise, elbow=g.elbow,
            elbow_follow=self.elbow_follow, wrist=g.wrist, upper_width=g.upper_width,
            fore_width=g.fore_width, joint_radius=g.joint_radius, wrist_radius=g.wrist_radius,
            flange_radius=g.flange_radius, gripper_size=g.gripper_size,
            finger_size=g.finger_size))

    def joints(self, tcp: np.ndarray) -> dict[str, np.ndarray]:
        """Joint positions (m) for TCP positions ``tcp`` (..., 2)."""
        return self._geom.joints(tcp)

    def bbox_px(
        self, tcp: np.ndarray, to_px: Callable[[np.ndarray], np.ndarray], px_per_m: float,
        margin_px: float = 3.0,
    ) -> tuple[float, float, float, float]:
        """Pixel box of the arm over all TCP positions ``tcp`` (oblique views included)."""
        pts = np.concatenate([to_px(p).reshape(-1, 2) for p in self.joints(tcp).values()])
        reach = max(self._geom.reach_radius, self._shape.base_width * 0.6 + 0.03)
        r = 1.25 * reach * px_per_m + margin_px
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
        names = ("base", "shoulder", "elbow", "wrist", "tcp")
        pm = np.stack([j[n] for n in names])
        px = to_px(np.concatenate([pm, pm + [1e-3, 0.0], pm + [0.0, 1e-3]]))
        jac = np.column_stack([(px[5] - px[0]) / 1e-3, (px[10] - px[0]) / 1e-3])
        key = tuple(np.round(jac, 2).ravel())
        pen = self._pens.get(key)
        if pen is None:
            if len(self._pens) > 64:  # a moving view: keep the cache bounded
                self._pens.clear()
            pen = self._pens[key] = _Pen(_unit(self.light), self._shape, jac)
        pen.canvas = canvas
        p = {n: px[i] for i, n in enumerate(names)}
        m = dict(zip(names, pm, strict=True))
        s, g = self._shape, self._geom
        d_base, d_upper, d_fore, d_tool = s.depths
        parts: list[tuple[float, Callable[[], None]]] = [
            (d_base, lambda: pen.base(p["base"], p["shoulder"], m["base"], m["shoulder"],
                                      s.base_width)),
            (d_upper, lambda: (pen.link(m["shoulder"], m["elbow"], p["shoulder"], p["elbow"],
                                        g.upper_width),
                               pen.joint(p["shoulder"], g.joint_radius),
                               pen.joint(p["elbow"], g.joint_radius * 0.9))),
            (d_fore, lambda: (pen.link(m["elbow"], m["wrist"], p["elbow"], p["wrist"],
                                       g.fore_width),
                              pen.joint(p["elbow"], g.joint_radius * 0.85))),
            (d_tool, lambda: (pen.joint(p["wrist"], g.wrist_radius),
                              pen.link(m["wrist"], m["tcp"], p["wrist"], p["tcp"],
                                       g.wrist_radius * 1.1),
                              pen.tool(p["tcp"], g))),
        ]
        for _, part in sorted(parts, key=lambda x: x[0]):
            part()
        if drawers:
            c = p["tcp"]
            view = EffectorView(float(c[0]), float(c[1]), px_per_m, t, float(tcp[0]),
                                float(tcp[1]), dt)
            for drawer in drawers:
                drawer(canvas, view)


def _fix(p: Sequence[float]) -> tuple[int, int]:
    return (int(round(float(p[0]) * _ONE)), int(round(float(p[1]) * _ONE)))


class _Pen:
    """Shaded primitives for one drawing: the light, the paint and the view's Jacobian."""

    def __init__(self, light: np.ndarray, shape: ArmShape, jac: np.ndarray) -> None:
        self.canvas = np.zeros((1, 1, 3), np.uint8)  # set before each drawing
        self.light, self.shape, self.jac = light, shape, jac
        self._shades: dict[tuple, Colour] = {}
        self._spheres: dict[tuple, list] = {}
        u, sv, _ = np.linalg.svd(jac)
        self._axes = sv  # px per metre along the ellipse axes
        self._angle = math.degrees(math.atan2(u[1, 0], u[0, 0]))
        half = _unit(light + np.array([0.0, 0.0, 1.0]))
        self._half = half

    def shade(self, colour: Colour, normal: np.ndarray, spec: bool = True) -> Colour:
        """Lambert + Blinn-Phong of ``colour`` for a unit ``normal`` (image axes, z to camera).

        Memoised on the normal to 1/100 (a shade step far below one grey level's worth)."""
        key = (colour, round(float(normal[0]), 2), round(float(normal[1]), 2),
               round(float(normal[2]), 2), spec)
        hit = self._shades.get(key)
        if hit is not None:
            return hit
        lam = 0.38 + 0.62 * max(0.0, float(normal @ self.light))
        hl = 0.0
        if spec and self.shape.specular > 0:
            hl = self.shape.specular * max(0.0, float(normal @ self._half)) ** self.shape.shininess
        out: Colour = tuple(int(min(255.0, c * lam + 255.0 * hl)) for c in colour)  # type: ignore[assignment]
        self._shades[key] = out
        return out

    def ellipse(self, c: np.ndarray, r_m: float, colour: Colour) -> None:
        ax = self._axes_of(r_m)
        cv2.ellipse(self.canvas, _fix(c), ax, self._angle, 0, 360, colour, -1, cv2.LINE_AA,
                    _SHIFT)

    def poly(self, pts: np.ndarray, colour: Colour) -> None:
        fixed = np.round(np.asarray(pts) * _ONE).astype(np.int32)
        cv2.fillConvexPoly(self.canvas, fixed, colour, cv2.LINE_AA, _SHIFT)

    def _across(self, ma: np.ndarray, mb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Image vector of half a metre across the link ``ma -> mb`` and its image unit."""
        d = mb - ma
        n = float(np.hypot(d[0], d[1]))
        perp = np.array([-d[1], d[0]]) / n if n > 1e-9 else np.array([1.0, 0.0])
        v = self.jac @ perp
        nv = float(np.hypot(v[0], v[1]))
        return v, v / max(nv, 1e-9)

    def link(self, ma: np.ndarray, mb: np.ndarray, a: np.ndarray, b: np.ndarray,
             width_m: float) -> None:
        """A link from ``a`` to ``b`` (px; ``ma``, ``mb`` in metres): a shaded tube or box."""
        across, unit = self._across(ma, mb)
        half = across * width_m / 2
        colour = self.shape.link
        if self.shape.link_style == "box":
            self._box_link(a, b, half, unit, colour)
            return
        self.ellipse(a, width_m / 2, self.shade(colour, np.array([0.0, 0.0, 1.0]), False))
        self.ellipse(b, width_m / 2, self.shade(colour, np.array([0.0, 0.0, 1.0]), False))
        edges = np.linspace(-1.0, 1.0, _BANDS + 1)
        for f0, f1 in zip(edges[:-1], edges[1:], strict=True):
            fm = 0.5 * (f0 + f1)
            normal = np.array([fm * unit[0], fm * unit[1], math.sqrt(max(0.0, 1 - fm * fm))])
            self.poly(np.array([a + f0 * half, b + f0 * half, b + f1 * half, a + f1 * half]),
                      self.shade(colour, normal))
        # painted bands across the link (texture the flow can hold on to)
        ring = self.shape.ring
        for f in (0.3, 0.7):
            mid = a + (b - a) * f
            along = (b - a) / max(float(np.linalg.norm(b - a)), 1e-9) * max(
                0.6, 0.05 * float(np.linalg.norm(half)) * 2)
            self.poly(np.array([mid - along + half, mid + along + half, mid + along - half,
                                mid - along - half]), self.shade(ring, np.array([0.0, 0.0, 1.0])))

    def _box_link(self, a: np.ndarray, b: np.ndarray, half: np.ndarray, unit: np.ndarray,
                  colour: Colour) -> None:
        """A cast box link: a darker side face offset along the light's shadow, a lit front."""
        depth = half * 0.45 * (-1.0 if float(unit @ self.light[:2]) > 0 else 1.0)
        side_n = np.array([*(-unit * np.sign(float(unit @ self.light[:2]) or 1.0)), 0.3])
        self.poly(np.array([a + half, b + half, b + half + depth, a + half + depth]),
                  self.shade(colour, _unit(side_n)))
        self.poly(np.array([a - half, b - half, b - half + depth, a - half + depth]),
                  self.shade(colour, _unit(side_n)))
        front = np.array([a - half, b - half, b + half, a + half])
        self.poly(front, self.shade(colour, _unit([0.1, -0.2, 1.0])))
        edge = half * 0.18
        self.poly(np.array([a - half, b - half, b - half + edge, a - half + edge]),
                  self.shade(colour, _unit([*(-unit), 0.8])))

    def joint(self, c: np.ndarray, r_m: float) -> None:
        """A joint housing seen end-on: dark ring, shaded cap with a highlight, centre boss."""
        s = self.shape
        self.ellipse(c, r_m, s.ring)
        self.sphere(c, r_m * 0.8, s.joint)
        self.ellipse(c, r_m * 0.28, self.shade(s.link, np.array([0.0, 0.0, 1.0]), False))

    def sphere(self, c: np.ndarray, r_m: float, colour: Colour) -> None:
        """A shaded dome: rings of decreasing size shifted towards the light, then the glint
        (the rings' offsets, sizes and shades are fixed for a pen, so made once)."""
        key = (colour, r_m)
        rings = self._spheres.get(key)
        if rings is None:
            rings = self._spheres[key] = self._sphere_rings(r_m, colour)
        cx, cy = float(c[0]), float(c[1])
        for ox, oy, ax, colour_k in rings:
            cv2.ellipse(self.canvas, (int(round((cx + ox) * _ONE)), int(round((cy + oy) * _ONE))),
                        ax, self._angle, 0, 360, colour_k, -1, cv2.LINE_AA, _SHIFT)

    def _axes_of(self, r_m: float) -> tuple[int, int]:
        return (max(1, int(round(r_m * self._axes[0] * _ONE))),
                max(1, int(round(r_m * self._axes[1] * _ONE))))

    def _sphere_rings(self, r_m: float, colour: Colour) -> list:
        lx, ly = float(self.light[0]), float(self.light[1])
        scale = float(self._axes.mean())
        norm = max(math.hypot(lx, ly), 1e-9)
        rings = []
        for k, f in enumerate((1.0, 0.75, 0.5, 0.28)):
            nz = 0.25 + 0.75 * k / 3
            rxy = math.sqrt(1 - nz * nz)
            n = np.array([lx * rxy / norm, ly * rxy / norm, nz])
            off = (1 - f) * r_m * scale * 0.8
            rings.append((lx * off, ly * off, self._axes_of(r_m * f),
                          self.shade(colour, n, spec=k == 3)))
        glint = 0.45 * r_m * scale
        rings.append((lx * glint, ly * glint, self._axes_of(r_m * 0.12), tuple(
            int(min(255, v + 255 * self.shape.specular)) for v in colour)))
        return rings

    def base(self, b: np.ndarray, sh: np.ndarray, mb: np.ndarray, msh: np.ndarray,
             width_m: float) -> None:
        """The fixed base: a pedestal to the shoulder with a foot plate."""
        s = self.shape
        across, unit = self._across(mb, msh)
        half = across * width_m / 2
        for f0, f1 in ((-1.0, -0.3), (-0.3, 0.4), (0.4, 1.0)):
            fm = 0.5 * (f0 + f1)
            n = np.array([fm * unit[0], fm * unit[1], math.sqrt(1 - fm * fm)])
            self.poly(np.array([b + f0 * half, sh + f0 * half, sh + f1 * half, b + f1 * half]),
                      self.shade(s.base_colour, n))
        self.ellipse(b, width_m * 0.75, s.ring)
        self.ellipse(b, width_m * 0.6, self.shade(s.base_colour, _unit([0.0, -0.3, 1.0])))

    def tool(self, c: np.ndarray, g: ArmModel) -> None:
        """Flange with bolt holes, a shaded gripper body, two fingers, centred on the TCP."""
        s = self.shape
        jx, jy = self.jac[:, 0], self.jac[:, 1]
        gw, gh = g.gripper_size
        fw, fh = g.finger_size

        def rect(cx: float, cy: float, w: float, h: float, colour: Colour) -> None:
            ctr = c + jx * cx + jy * cy
            hx, hy = jx * w / 2, jy * h / 2
            self.poly(np.array([ctr - hx - hy, ctr + hx - hy, ctr + hx + hy, ctr - hx + hy]),
                      colour)

        rect(0.0, 0.0, gw, gh, self.shade(s.tool, _unit([0.0, -0.2, 1.0])))
        rect(0.0, gh * 0.35, gw, gh * 0.3, self.shade(s.tool, _unit([0.0, 0.6, 0.8]), False))
        for sx in (-1.0, 1.0):
            fx = sx * (gw / 2 - fw / 2)
            rect(fx, 0.0, fw, fh, self.shade(s.finger, _unit([sx * 0.3, -0.2, 1.0])))
            rect(fx, 0.0, fw * 0.35, fh, s.ring)
        self.sphere(c, g.flange_radius, s.link)
        self.ellipse(c, g.flange_radius * 0.45, s.ring)
        hole = 0.72 * g.flange_radius
        for k in range(6):
            a = k * math.pi / 3 + 0.3
            self.ellipse(c + jx * hole * math.cos(a) + jy * hole * math.sin(a),
                         max(0.0045, 0.12 * g.flange_radius), (235, 236, 238))
