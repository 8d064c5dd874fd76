"""A small camera model for LED clips: what a webcam sees of a blinking LED.

Used by the LBC tests and benchmarks (and reusable by the camera simulator through
:func:`draw_led`). It models what makes LED decoding hard in practice: the exposure integrates
the LED over part of the frame period (edge frames come out half-lit), the core saturates to
white while the bloom keeps the LED's colour, sensor noise, dim scenes, other bright lights
(steady lamps, lights blinking at other rhythms), jittered or variable frame timing and
dropped frames.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from .encoder import LedSchedule


class RenderError(ValueError):
    """Impossible rendering options (non-positive fps, empty frame...)."""


@lru_cache(maxsize=64)
def _led_profile(radius: float, bloom: float) -> tuple[np.ndarray, np.ndarray, int]:
    """Core (0..1, saturating) and halo (0..1, coloured) profiles on a square patch."""
    half = int(np.ceil(radius * (1.0 + 3.0 * bloom))) + 1
    yy, xx = np.mgrid[-half : half + 1, -half : half + 1].astype(np.float32)
    r = np.sqrt(xx * xx + yy * yy)
    core = np.clip(radius + 0.5 - r, 0.0, 1.0)
    sigma = max(radius * bloom, 0.5)
    halo = np.exp(-0.5 * (r / sigma) ** 2)
    return core.astype(np.float32), halo.astype(np.float32), half


def led_patch(center: tuple[float, float], radius: float, bloom: float, shape: tuple[int, ...]
              ) -> tuple[tuple[slice, slice], np.ndarray, np.ndarray] | None:
    """Where an LED's profile lands on a frame of ``shape``: the frame's (rows, cols) slices
    and the core and halo profiles cropped to them; None when the LED is wholly outside."""
    core, halo, half = _led_profile(float(radius), float(bloom))
    h, w = shape[:2]
    cx, cy = int(round(center[0])), int(round(center[1]))
    x0, x1 = max(cx - half, 0), min(cx + half + 1, w)
    y0, y1 = max(cy - half, 0), min(cy + half + 1, h)
    if x0 >= x1 or y0 >= y1:
        return None
    px0, py0 = x0 - (cx - half), y0 - (cy - half)
    crop = (slice(py0, py0 + (y1 - y0)), slice(px0, px0 + (x1 - x0)))
    return (slice(y0, y1), slice(x0, x1)), core[crop], halo[crop]


def draw_led(
    frame: np.ndarray,
    center: tuple[float, float],
    level: float,
    *,
    color: tuple[int, int, int] = (30, 30, 255),
    radius: float = 3.0,
    bloom: float = 1.5,
    gain: float = 1.0,
) -> None:
    """Add an LED glowing at ``level`` (0..1, the exposure's lit fraction) to ``frame`` in place.

    ``frame`` is BGR uint8. The core is driven far past saturation (white, as on a real sensor)
    and the halo carries ``color``; ``gain`` scales both (distance, dimmer LEDs).
    """
    if level <= 0.0 or gain <= 0.0:
        return
    placed = led_patch(center, radius, bloom, frame.shape)
    if placed is None:
        return
    where, c, g = placed
    strength = float(level) * float(gain)
    col = np.asarray(color, dtype=np.float32)
    # core: colour scaled so its weakest channel still clips (white); halo: pure colour
    add = strength * (c[..., None] * 600.0 + g[..., None] * col * 1.1)
    patch = frame[where].astype(np.float32)
    np.add(patch, add, out=patch)
    np.clip(patch, 0, 255, out=patch)
    frame[where] = patch.astype(np.uint8)


@dataclass(frozen=True)
class Distractor:
    """Another light in view: steady (``period == 0``) or a square wave of ``period`` s."""

    center: tuple[float, float]
    color: tuple[int, int, int] = (255, 255, 255)
    radius: float = 4.0
    bloom: float = 1.5
    gain: float = 1.0
    period: float = 0.0
    duty: float = 0.5
    phase: float = 0.0

    def on_fraction(self, t0: float, t1: float) -> float:
        """Lit fraction of ``[t0, t1]`` (sampled; exact enough for drawing)."""
        if self.period <= 0.0:
            return 1.0
        ts = np.linspace(t0, t1, 9)
        return float(np.mean(((ts + self.phase) % self.period) < self.duty * self.period))


def frame_times(
    duration: float,
    fps: float = 30.0,
    *,
    jitter: float = 0.0,
    drop_prob: float = 0.0,
    fps_wobble: float = 0.0,
    wobble_period: float = 3.0,
    start: float = 0.0,
    rng: np.random.Generator | None = None,
) -> np.ndarray:
    """Frame timestamps over ``[start, start + duration)``.

    ``jitter`` is the std (s) of each timestamp's random offset; ``drop_prob`` the chance a
    frame is lost; ``fps_wobble`` a fractional sinusoidal variation of the frame rate
    (variable-frame-rate webcams), with period ``wobble_period`` s.
    """
    if fps <= 0 or duration <= 0:
        raise RenderError(f"need fps > 0 and duration > 0, got fps={fps}, duration={duration}")
    if not 0.0 <= drop_prob < 1.0 or not 0.0 <= fps_wobble < 1.0:
        raise RenderError("drop_prob and fps_wobble must be in [0, 1)")
    gen = rng if rng is not None else np.random.default_rng(0)
    n = int(np.ceil(duration * fps * (1.0 + fps_wobble))) + 2
    k = np.arange(n, dtype=np.float64)
    periods = 1.0 / (fps * (1.0 + fps_wobble * np.sin(2 * np.pi * k / (fps * wobble_period))))
    t = start + np.concatenate(([0.0], np.cumsum(periods[:-1])))
    if jitter > 0:
        t = t + gen.normal(0.0, jitter, size=n)
        t = np.maximum.accumulate(t)
    t = t[t < start + duration]
    if drop_prob > 0:
        keep = gen.random(t.size) >= drop_prob
        keep[0] = True
        t = t[keep]
    # strictly increasing (jitter may collide neighbours)
    return t[np.concatenate(([True], np.diff(t) > 1e-6))]


def make_background(
    size: tuple[int, int], brightness: float = 1.0, rng: np.random.Generator | None = None
) -> np.ndarray:
    """A smooth, textured, not-too-colourful scene (BGR uint8) of ``size = (width, height)``."""
    w, h = size
    gen = rng if rng is not None else np.random.default_rng(1)
    coarse = gen.uniform(50, 170, size=(max(h // 40, 2), max(w // 40, 2), 3)).astype(np.float32)
    grey = coarse.mean(axis=2, keepdims=True)
    coarse = 0.8 * grey + 0.2 * coarse  # mostly grey, a little colour
    img = cv2.resize(coarse, (w, h), interpolation=cv2.INTER_CUBIC)
    return np.clip(img * float(brightness), 0, 255).astype(np.uint8)


def render_clip(
    schedule: LedSchedule,
    *,
    fps: float = 30.0,
    size: tuple[int, int] = (320, 240),
    led_center: tuple[float, float] = (160.0, 120.0),
    color: tuple[int, int, int] = (30, 30, 255),
    radius: float = 3.0,
    bloom: float = 1.5,
    gain: float = 1.0,
    brightness: float = 1.0,
    noise: float = 2.0,
    exposure: float | None = None,
    jitter: float = 0.0,
    drop_prob: float = 0.0,
    fps_wobble: float = 0.0,
    times: Sequence[float] | np.ndarray | None = None,
    distractors: Sequence[Distractor] = (),
    pad: float = 0.5,
    seed: int = 0,
) -> Iterator[tuple[int, float, np.ndarray]]:
    """Yield ``(index, t, frame)`` for a camera watching ``schedule`` played from t = ``pad``.

    ``exposure`` (s, default half a frame period) is the window before ``t`` the sensor
    integrates; ``brightness`` scales the scene (dim light), ``noise`` is the sensor noise std
    (grey levels). ``times`` overrides the generated frame timestamps. The frame buffer is
    reused: copy a frame to keep it.
    """
    rng = np.random.default_rng(seed)
    if times is None:
        ts = frame_times(
            schedule.duration + 2 * pad,
            fps,
            jitter=jitter,
            drop_prob=drop_prob,
            fps_wobble=fps_wobble,
            rng=rng,
        )
    else:
        ts = np.asarray(times, dtype=np.float64)
    exp = 0.5 / fps if exposure is None else float(exposure)
    levels = schedule.on_fraction(ts - exp - pad, ts - pad)
    background = make_background(size, brightness, rng)
    w, h = size
    frame = np.empty((h, w, 3), np.uint8)
    noisy = np.empty((h, w, 3), np.float32)
    base = background.astype(np.float32)
    for i, (t, level) in enumerate(zip(ts.tolist(), levels.tolist(), strict=True)):
        if noise > 0:  # numpy's seeded generator, so a clip is reproducible from its seed
            rng.standard_normal(dtype=np.float32, out=noisy)
            noisy *= float(noise)
            noisy += base
            np.clip(noisy, 0, 255, out=noisy)
            frame[...] = noisy
        else:
            frame[...] = background
        for d in distractors:
            lit = d.on_fraction(t - exp, t)
            draw_led(frame, d.center, lit, color=d.color, radius=d.radius, bloom=d.bloom,
                     gain=d.gain)
        draw_led(frame, led_center, level, color=color, radius=radius, bloom=bloom, gain=gain)
        yield i, float(t), frame
