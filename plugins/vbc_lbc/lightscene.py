"""A wider camera model for LED clips: LED looks, a moving LED, other lights, auto-exposure.

:mod:`vbc_lbc.render` draws one LED of a fixed look on a still background. This module
widens that the way the motion simulator was widened (a distribution of scenes, drawn per
seed, split into DEV and VALIDATION):

* the LED's look (:class:`LedLook`): its colour (any of ``LedParams``' named colours), size,
  a diffuser (a wider core that no longer saturates: the decoder's levels must come from
  the video), its gain and its beam: emission falls off as ``cos(angle) ** beam_exp`` away
  from its axis;
* its path (:class:`LedPath`): still, or on the moving arm (a circle at a given speed, the
  arm's straight approach moves, the LED's axis swinging off the camera's as it goes round),
  and short occlusions (the arm passing in front of it);
* other lights (:class:`Blinker`: a second LED elsewhere blinking its own pattern, a lamp,
  specular glints; :class:`Panel`: a window, a screen whose content and brightness change);
* the room's light switched on and off (``room_steps``) and the camera's auto-exposure
  (:class:`AutoExposure`) answering it: every level in the frame, the LED's included, moves
  with the exposure's gain.

Pure NumPy / OpenCV drawing; frames are BGR uint8, timestamps from :func:`render.frame_times`.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from typing import Any

import cv2
import numpy as np

from .encoder import LedSchedule
from .params import NAMED_BGR
from .render import frame_times, led_patch, make_background


class LightSceneError(ValueError):
    """An impossible scene (no frame, a negative size, an unknown colour...)."""


@dataclass(frozen=True)
class LedLook:
    """How the sender's LED looks: colour name, core radius (px), gain, diffuser, beam."""

    color: str = "red"
    radius: float = 3.0
    gain: float = 1.0
    #: 0: a clear lens (a tiny blown-out core); 1: fully diffused (a core up to 2.5x wider,
    #: driven a quarter as hard: it may not saturate at all)
    diffuser: float = 0.0
    bloom: float = 1.5
    #: emission ~ cos(angle) ** beam_exp off the LED's axis (1: Lambertian; 5 mm LEDs with a
    #: narrow beam ~10-30)
    beam_exp: float = 1.0

    def __post_init__(self) -> None:
        if self.color not in NAMED_BGR:
            raise LightSceneError(f"unknown LED colour {self.color!r}")
        if self.radius <= 0 or self.gain < 0 or not 0 <= self.diffuser <= 1 or self.beam_exp < 0:
            raise LightSceneError("need radius > 0, gain >= 0, diffuser in [0, 1], beam_exp >= 0")

    @property
    def bgr(self) -> tuple[int, int, int]:
        return NAMED_BGR[self.color]


@dataclass(frozen=True)
class LedPath:
    """Where the LED is at time ``t`` (s, the clip's clock), how far off-axis, and whether a
    passing object hides it.

    Still at ``center`` unless ``circle_px`` > 0 (a circle of that radius at ``speed_px`` px/s)
    and/or ``approach`` (``(t0, t1, dx, dy)``: a straight move of ``(dx, dy)`` px between
    ``t0`` and ``t1``, smooth at both ends). The LED's axis is ``tilt_deg`` off the camera's,
    swinging ``swing_deg`` more and less as it goes round. ``occlusions`` are ``(t0, t1)``
    intervals in which it is hidden.
    """

    center: tuple[float, float] = (320.0, 240.0)
    circle_px: float = 0.0
    speed_px: float = 0.0
    phase: float = 0.0
    approach: tuple[tuple[float, float, float, float], ...] = ()
    tilt_deg: float = 0.0
    swing_deg: float = 0.0
    occlusions: tuple[tuple[float, float], ...] = ()

    def at(self, t: float) -> tuple[float, float, float, bool]:
        """``(x, y, off_axis_deg, visible)`` at ``t``."""
        x, y = self.center
        ang = self.phase
        if self.circle_px > 0 and self.speed_px > 0:
            ang += self.speed_px / self.circle_px * t
            x += self.circle_px * math.cos(ang)
            y += self.circle_px * math.sin(ang)
        for t0, t1, dx, dy in self.approach:
            s = min(1.0, max(0.0, (t - t0) / max(t1 - t0, 1e-6)))
            s = s * s * (3.0 - 2.0 * s)  # smooth start and stop
            x, y = x + s * dx, y + s * dy
        off = abs(self.tilt_deg + self.swing_deg * math.sin(ang))
        visible = not any(t0 <= t < t1 for t0, t1 in self.occlusions)
        return x, y, off, visible

    @property
    def moving(self) -> bool:
        return (self.circle_px > 0 and self.speed_px > 0) or bool(self.approach)


@dataclass(frozen=True)
class Blinker:
    """Another light: a second LED (its own colour and blink pattern), a lamp, a glint.

    ``pattern`` is ``(on_s, off_s, on_s, off_s, ...)`` repeated from ``phase``; empty: steady.
    ``drive`` is how hard its core is driven (600: a blown-out LED, as the sender's).
    """

    center: tuple[float, float]
    color: tuple[int, int, int] = (255, 255, 255)
    radius: float = 4.0
    bloom: float = 1.5
    gain: float = 1.0
    pattern: tuple[float, ...] = ()
    phase: float = 0.0
    drive: float = 600.0

    def on_fraction(self, t0: float, t1: float) -> float:
        """Lit fraction of ``[t0, t1]`` (sampled at 9 instants; exact enough for drawing)."""
        if not self.pattern:
            return 1.0
        period = float(sum(self.pattern))
        ts = (np.linspace(t0, t1, 9) + self.phase) % period
        edges = np.cumsum((0.0,) + tuple(self.pattern))
        k = np.searchsorted(edges, ts, side="right") - 1
        return float(np.mean(k % 2 == 0))


@dataclass(frozen=True)
class Panel:
    """A bright rectangle: a window (steady) or a screen (``content_hz`` > 0: its content, blocks
    of random colour, changes that often; ``flicker_hz``/``flicker_depth``: its brightness
    beats against the camera's frame rate)."""

    box: tuple[int, int, int, int]
    color: tuple[int, int, int] = (250, 245, 235)
    level: float = 120.0
    content_hz: float = 0.0
    flicker_hz: float = 0.0
    flicker_depth: float = 0.0
    seed: int = 0


@dataclass(frozen=True)
class AutoExposure:
    """The camera's auto-exposure: a gain (``lo``..``hi``) driving the frame's mean grey level
    to ``target``, following it with time constant ``tau`` s."""

    target: float = 110.0
    tau: float = 0.6
    lo: float = 0.3
    hi: float = 3.0


@dataclass(frozen=True)
class LightScene:
    """Everything one LED clip is made of (see the module's docstring)."""

    look: LedLook = field(default_factory=LedLook)
    path: LedPath = field(default_factory=LedPath)
    lights: tuple[Blinker, ...] = ()
    panels: tuple[Panel, ...] = ()
    size: tuple[int, int] = (640, 480)
    fps: float = 30.0
    brightness: float = 1.0
    noise: float = 2.0
    #: seconds the sensor integrates before each timestamp (None: half a frame period)
    exposure: float | None = None
    jitter: float = 0.0
    drop_prob: float = 0.0
    auto_exposure: AutoExposure | None = None
    #: ``(t, factor)``: from ``t`` on the room's light is ``factor`` of ``brightness``
    room_steps: tuple[tuple[float, float], ...] = ()
    pad: float = 0.6

    def describe(self) -> dict[str, Any]:
        """A short JSON-able summary (for bench reports)."""
        return {"color": self.look.color, "radius_px": round(self.look.radius, 2),
                "gain": round(self.look.gain, 3), "diffuser": round(self.look.diffuser, 2),
                "beam_exp": self.look.beam_exp, "moving": self.path.moving,
                "occlusions": len(self.path.occlusions), "lights": len(self.lights),
                "panels": len(self.panels), "brightness": round(self.brightness, 2),
                "auto_exposure": self.auto_exposure is not None,
                "room_steps": len(self.room_steps), "fps": self.fps}


def _add_light(canvas: np.ndarray, center: tuple[float, float], strength: float,
               color: tuple[int, int, int], radius: float, bloom: float, drive: float) -> None:
    """Add a light's core (``drive`` x its strength, all channels) and halo (its colour) to a
    float32 canvas in place (no clipping: the exposure's gain comes after)."""
    if strength <= 0:
        return
    placed = led_patch(center, radius, bloom, canvas.shape)
    if placed is None:
        return
    where, c, g = placed
    col = np.asarray(color, np.float32)
    canvas[where] += strength * (c[..., None] * drive + g[..., None] * col * 1.1)


def _panel_image(p: Panel, t: float) -> np.ndarray:
    x0, y0, x1, y1 = p.box
    h, w = max(y1 - y0, 1), max(x1 - x0, 1)
    level = p.level
    if p.flicker_hz > 0 and p.flicker_depth > 0:
        level *= 1.0 - p.flicker_depth * 0.5 * (1.0 + math.sin(2 * math.pi * p.flicker_hz * t))
    col = np.asarray(p.color, np.float32) / 255.0
    if p.content_hz <= 0:
        return np.broadcast_to(col * level, (h, w, 3)).astype(np.float32)
    tick = int(t * p.content_hz)
    rng = np.random.default_rng((p.seed, tick))
    blocks = rng.uniform(0.2, 1.0, size=(4, 6, 3)).astype(np.float32)
    img = cv2.resize(blocks, (w, h), interpolation=cv2.INTER_NEAREST)
    return img * level


def render_scene(schedule: LedSchedule, scene: LightScene,
                 seed: int = 0) -> Iterator[tuple[int, float, np.ndarray]]:
    """Yield ``(index, t, frame)`` of a camera watching ``schedule`` (played from
    ``scene.pad``) on the LED of ``scene``. The frame buffer is reused: copy to keep one."""
    w, h = scene.size
    if w < 8 or h < 8 or scene.fps <= 0:
        raise LightSceneError(f"need a frame of at least 8 x 8 and fps > 0, got {scene.size}")
    rng = np.random.default_rng(seed)
    ts = frame_times(schedule.duration + 2 * scene.pad, scene.fps, jitter=scene.jitter,
                     drop_prob=scene.drop_prob, rng=rng)
    exp = 0.5 / scene.fps if scene.exposure is None else float(scene.exposure)
    levels = schedule.on_fraction(ts - exp - scene.pad, ts - scene.pad)
    base = make_background((w, h), 1.0, rng).astype(np.float32)
    look = scene.look
    radius = look.radius * (1.0 + 1.5 * look.diffuser)
    bloom = look.bloom * (1.0 + look.diffuser)
    drive = 600.0 * (1.0 - 0.75 * look.diffuser)
    canvas = np.empty((h, w, 3), np.float32)
    frame = np.empty((h, w, 3), np.uint8)
    # sensor noise from a bank of 8 seeded fields, each frame one of them rolled by a random
    # offset (drawing a fresh 640 x 480 x 3 field per frame was most of a clip's cost)
    bank = (rng.standard_normal((8, h, w, 3), dtype=np.float32) * float(scene.noise)
            if scene.noise > 0 else None)
    gain = 1.0
    ae = scene.auto_exposure
    prev_t: float | None = None
    for i, (t, level) in enumerate(zip(ts.tolist(), levels.tolist(), strict=True)):
        room = scene.brightness
        for t_step, factor in scene.room_steps:
            if t >= t_step:
                room = scene.brightness * factor
        np.multiply(base, room, out=canvas)
        for p in scene.panels:
            x0, y0, x1, y1 = p.box
            canvas[y0:y1, x0:x1] += _panel_image(p, t)[: max(min(y1, h) - y0, 0),
                                                       : max(min(x1, w) - x0, 0)]
        for b in scene.lights:
            _add_light(canvas, b.center, b.gain * b.on_fraction(t - exp, t), b.color,
                       b.radius, b.bloom, b.drive)
        # the LED at the middle of the exposure (its motion within one is a pixel or two)
        x, y, off, visible = scene.path.at(t - scene.pad - 0.5 * exp)
        if visible and level > 0:
            beam = math.cos(math.radians(min(off, 89.0))) ** look.beam_exp
            _add_light(canvas, (x, y), level * look.gain * beam, look.bgr, radius, bloom,
                       drive)
        if ae is not None:
            canvas *= gain
        if bank is not None:
            field = bank[int(rng.integers(8))]
            dy, dx = int(rng.integers(h)), int(rng.integers(w))
            canvas[:h - dy, :w - dx] += field[dy:, dx:]
            canvas[h - dy:, :w - dx] += field[:dy, dx:]
            canvas[:h - dy, w - dx:] += field[dy:, :dx]
            canvas[h - dy:, w - dx:] += field[:dy, :dx]
        np.clip(canvas, 0, 255, out=canvas)
        frame[...] = canvas
        if ae is not None:
            # the exposure answers what it just saw (a grid is enough for a mean)
            mean = float(frame[::8, ::8].mean())
            want = min(ae.hi, max(ae.lo, gain * ae.target / max(mean, 1.0)))
            dt = 1.0 / scene.fps if prev_t is None else t - prev_t
            gain += (1.0 - math.exp(-dt / ae.tau)) * (want - gain)
        prev_t = t
        yield i, float(t), frame


# -- the distribution ------------------------------------------------------------------------

#: Colours the scenes draw for the sender's LED (and the second LED's).
COLORS = ("red", "green", "blue", "orange", "yellow", "magenta")

#: Blink patterns of other devices' LEDs (on, off, ...) s: none is LBC-like (no TC: no two
#: lit runs of 0.35 s or more separated by less than 0.25 s of dark).
BLINK_PATTERNS: tuple[tuple[float, ...], ...] = (
    (0.5, 0.5),  # 1 Hz
    (0.25, 0.25),  # 2 Hz
    (0.1, 0.9),  # a short flash a second
    (0.1, 0.1, 0.1, 0.7),  # a heartbeat double flash
    (0.05, 0.05),  # fast, 10 Hz
    (1.0, 1.0),  # slow
    (0.2, 0.3, 0.2, 1.3),  # two flashes, a pause
    (0.15, 0.15, 0.15, 0.15, 0.15, 1.0),  # a triple
)


def px_per_m(distance: float, width: int = 640, hfov_deg: float = 60.0) -> float:
    """Pixels per metre at ``distance`` for a pinhole camera of ``width`` px and that field."""
    return 0.5 * width / math.tan(math.radians(0.5 * hfov_deg)) / float(distance)


def sample_scene(rng: np.random.Generator, *, distance: float, lighting: str = "nominal",
                 moving: bool = False, others: bool = True, duration: float = 10.0,
                 size: tuple[int, int] = (640, 480), sender: bool = True) -> LightScene:
    """One scene of the distribution at ``distance`` m in ``lighting`` (``nominal`` / ``dim``),
    the LED still or on the moving arm (0.15 m/s on a 10 cm circle, and approach moves).

    ``others``: other lights in view (1-4 of: a second LED blinking elsewhere, lamps, glints,
    a window, a screen); ``duration``: the clip's length (for the occlusions and the room's
    light switched on or off); ``sender`` False: no LED look is drawn at all (scenes with
    other lights and no sender).
    """
    if lighting not in ("nominal", "dim"):
        raise LightSceneError(f"unknown lighting {lighting!r} (nominal, dim)")
    if distance <= 0:
        raise LightSceneError(f"distance must be > 0, got {distance}")
    w, h = size
    ppm = px_per_m(distance, w)
    dim = lighting == "dim"
    color = str(rng.choice(COLORS)) if rng.random() < 0.5 else "red"
    diffuser = float(rng.choice((0.0, 0.0, 0.3, 0.7, 1.0)))
    look = LedLook(color=color, radius=max(0.7, float(rng.uniform(0.0025, 0.005)) * ppm),
                   gain=float(rng.uniform(0.7, 1.0)) * (0.6 if dim else 1.0),
                   diffuser=diffuser, beam_exp=float(rng.choice((1.0, 4.0, 12.0))))
    margin = 0.15 * min(w, h)
    center = (float(rng.uniform(0.3 * w, 0.7 * w)), float(rng.uniform(0.3 * h, 0.7 * h)))
    # the LED faces the camera within its beam: at most as far off its axis as leaves it
    # 0.35 of its on-axis emission (cos^n >= 0.35: 69 deg Lambertian, 24 deg for n = 12)
    reach_deg = math.degrees(math.acos(0.35 ** (1.0 / look.beam_exp)))
    path = LedPath(center=center, tilt_deg=float(rng.uniform(0.0, 0.5 * reach_deg)))
    if moving:
        approach = []
        t = float(rng.uniform(0.0, 1.0))
        while t < duration:
            t1 = t + float(rng.uniform(0.8, 2.0))
            step = 0.15 * (t1 - t) * ppm * 0.5  # a straight move, mean speed under 0.15 m/s
            a = float(rng.uniform(0, 2 * math.pi))
            approach.append((t, t1, step * math.cos(a), step * math.sin(a)))
            t = t1 + float(rng.uniform(1.0, 3.0))
        # the moves drift: pull them back towards the centre of the frame
        dx = sum(a[2] for a in approach)
        dy = sum(a[3] for a in approach)
        approach = [(a[0], a[1], a[2] - dx / len(approach), a[3] - dy / len(approach))
                    for a in approach] if approach else []
        occl = []
        if rng.random() < 0.5:
            t0 = float(rng.uniform(1.0, max(duration - 1.0, 1.5)))
            occl.append((t0, t0 + float(rng.uniform(0.03, 0.1))))  # the arm passes in front
        path = replace(path, circle_px=0.05 * ppm, speed_px=0.15 * ppm,
                       phase=float(rng.uniform(0, 2 * math.pi)), approach=tuple(approach),
                       swing_deg=float(rng.uniform(0.0, 0.5 * reach_deg)),
                       occlusions=tuple(occl))
    lights: list[Blinker] = []
    panels: list[Panel] = []
    if others:
        def spot() -> tuple[float, float]:
            # away from the LED's path (a light on top of it is another problem: occlusion)
            while True:
                p = (float(rng.uniform(margin, w - margin)), float(rng.uniform(margin, h - margin)))
                if math.hypot(p[0] - center[0], p[1] - center[1]) > 0.25 * ppm + 40:
                    return p

        kinds = rng.choice(("led", "lamp", "glint", "window", "screen"),
                           size=int(rng.integers(1, 5)), replace=True)
        for kind in kinds:
            if kind == "led":
                other = str(rng.choice(COLORS)) if rng.random() < 0.5 else color
                pattern = BLINK_PATTERNS[int(rng.integers(len(BLINK_PATTERNS)))]
                lights.append(Blinker(spot(), NAMED_BGR[other], radius=look.radius,
                                      gain=look.gain, pattern=pattern,
                                      phase=float(rng.uniform(0, 3))))
            elif kind == "lamp":
                warm = (float(rng.uniform(150, 230)), float(rng.uniform(200, 240)), 255.0)
                lights.append(Blinker(spot(), tuple(int(c) for c in warm),
                                      radius=float(rng.uniform(6, 16)), bloom=2.0,
                                      gain=float(rng.uniform(0.6, 1.0)) * (0.6 if dim else 1)))
            elif kind == "glint":  # a specular highlight: white, small, steady
                lights.append(Blinker(spot(), (255, 255, 255), radius=float(rng.uniform(1, 3)),
                                      bloom=1.0, gain=float(rng.uniform(0.3, 0.8))))
            else:
                bw, bh = int(rng.uniform(0.15, 0.3) * w), int(rng.uniform(0.15, 0.3) * h)
                x0 = int(rng.choice((rng.uniform(0, 0.2 * w), rng.uniform(0.6 * w, w - bw))))
                y0 = int(rng.uniform(0, h - bh))
                box = (x0, y0, x0 + bw, y0 + bh)
                if kind == "window":
                    panels.append(Panel(box, level=float(rng.uniform(90, 160)) * (0.7 if dim
                                                                                  else 1.0)))
                else:
                    panels.append(Panel(box, color=(255, 255, 255),
                                        level=float(rng.uniform(60, 140)),
                                        content_hz=float(rng.uniform(0.5, 4.0)),
                                        flicker_hz=float(rng.uniform(5.0, 14.0)),
                                        flicker_depth=float(rng.uniform(0.1, 0.5)),
                                        seed=int(rng.integers(1 << 30))))
    if not sender:
        look = replace(look, gain=0.0)
    ae = AutoExposure() if rng.random() < 0.5 else None
    steps: tuple[tuple[float, float], ...] = ()
    if rng.random() < 0.3:
        steps = ((float(rng.uniform(0.3, 0.8)) * duration, float(rng.choice((0.5, 1.6)))),)
    return LightScene(look=look, path=path, lights=tuple(lights), panels=tuple(panels),
                      size=size, brightness=0.3 if dim else 1.0, noise=6.0 if dim else 2.5,
                      jitter=0.002 if rng.random() < 0.3 else 0.0,
                      drop_prob=0.02 if rng.random() < 0.2 else 0.0,
                      auto_exposure=ae, room_steps=steps)


def scene_options(scene: LightScene) -> dict[str, Any]:
    """The decoder options a user would set for this scene: only the LED's colour."""
    return {"color": scene.look.color}
