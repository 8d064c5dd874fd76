"""A locked LED on the moving arm kept through what the camera does to it, through the
decoder's public interface (the cases: docs/protocol-lbc.md, session 34). Both LEDs circle as
on the arm, so their tracks are no still ones (a still LED's track is lit by any core pixel
within 2 px of it).

* A far LED turned away from the camera: once locked on an LED whose own core is a few
  pixels, a core of one pixel at the LED's own threshold (not saturated) is its light. On the
  DEV scenes a red LED at 5 m in dim light, its beam falling off at 60 degrees and more off
  its axis, kept a single core pixel at 218-224 in some pulses; a one-pixel core then had to
  be saturated (250), and two of its 1s were lost. Here the LED signals its TC and first
  symbol with a core of a few saturated pixels, then sends the rest turned away: one core
  pixel at 224 in its bloom.
* A frame inside a pulse in which the locked LED is missed is no dark frame: the lights seen
  then are not remembered as another light's beyond the next dark frame. On the DEV scenes
  the room's light was switched on in the middle of a pulse at 1 m; in that frame the LED's
  core merged with the brightened wall into one blob 22 px off, out of the track's reach, so
  the LED read dark; the frame came within a gap of its last lit frame and was taken for one
  the protocol says is dark, the blob was kept as another light for 2.5 s, and it barred the
  LED's own light beside it: lost after 9 of 16 symbols. Here a bright patch whose blob
  takes in the LED's core shows in one frame in the middle of a pulse.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from vbc_lbc.decoder import make_decoder
from vbc_lbc.encoder import encode
from vbc_lbc.params import LedParams
from vbc_lbc.render import draw_led

from vbc_core.lvu import SignalLost, Symbol, Toggle

FPS = 30.0
CENTRE = (80.0, 60.0)
P = LedParams(color="red")
#: a dim room (the simulator's dim preset scales the whole image) and the far LED's circle,
#: radius (px) and speed (px/s): 12 px in an IPI
DIM_WALL, FAR_CIRCLE = 40.0, (12.0, 30.0)
#: the turned-away LED: one core pixel (BGR) and its red bloom, the 8 pixels around it
TURNED_CORE, TURNED_BLOOM = (150, 150, 224), (20, 20, 120)
#: a lit room and the near LED's circle (about the arm's at 1 m)
WALL, NEAR_CIRCLE = 90.0, (20.0, 60.0)
#: the patch: half-size (px), how far its centre lies from the LED (px, outward from the
#: circle's centre), and its colour (BGR, the wall lit white with the LED's red glow on it)
PATCH = (12, 16.0, (235, 235, 255))

#: draw(frame, frame index, the LED's lit fraction, its position, the circle's direction)
Draw = Callable[[np.ndarray, int, float, tuple[float, float], tuple[float, float]], None]


def _session(lvus: list[int], wall: float, circle: tuple[float, float], draw: Draw) -> list:
    """The events of a session sending ``lvus`` from an LED circling on ``wall``, each
    frame drawn by ``draw``."""
    schedule = encode(lvus, P)
    t = np.arange(int((schedule.duration + 0.5) * FPS)) / FPS
    levels = schedule.on_fraction(t - 0.5 / FPS, t).tolist()
    rng = np.random.default_rng(7)
    decoder = make_decoder(fps=FPS, color="red")
    events: list = []
    for i, level in enumerate(levels):
        frame = np.clip(wall + rng.normal(0.0, 2.0, (120, 160, 3)), 0, 255).astype(np.uint8)
        angle = circle[1] / circle[0] * i / FPS
        c, s = float(np.cos(angle)), float(np.sin(angle))
        draw(frame, i, level, (CENTRE[0] + circle[0] * c, CENTRE[1] + circle[0] * s), (c, s))
        events += decoder.process(frame, i / FPS, i)
    return events + decoder.finish()


def _read(events: list, lvus: list[int]) -> None:
    assert not [e for e in events if isinstance(e, SignalLost)], events
    assert [e.lvu for e in events if isinstance(e, Symbol)] == lvus
    assert sum(isinstance(e, Toggle) for e in events) == 2, events


def _symbol_start(lvus: list[int], symbol: int) -> float:
    """When symbol number ``symbol`` (0-based) of a session sending ``lvus`` begins (s)."""
    start = P.lead_in + P.tc_pulses * P.tc_pulse + (P.tc_pulses - 1) * P.gap + P.ipi
    for k in lvus[:symbol]:
        start += k * P.pulse + (k - 1) * P.gap + P.ipi
    return start


def test_a_far_led_turned_away_keeps_its_one_pixel_core() -> None:
    lvus = [2, 1, 3]
    # fully lit through the TC and the first symbol (its track learns its few-pixel core)
    full_until = _symbol_start(lvus, 1) - 0.2

    def draw(frame: np.ndarray, i: int, level: float, led: tuple[float, float],
             _d: tuple[float, float]) -> None:
        if i / FPS < full_until:
            draw_led(frame, led, level, color=P.bgr, radius=0.7, gain=0.5)
        elif level >= 0.5:
            x, y = int(round(led[0])), int(round(led[1]))
            frame[y - 1:y + 2, x - 1:x + 2] = TURNED_BLOOM
            frame[y, x] = TURNED_CORE

    _read(_session(lvus, DIM_WALL, FAR_CIRCLE, draw), lvus)


def test_a_led_missed_in_the_middle_of_a_pulse_is_not_barred_afterwards() -> None:
    lvus = [2, 1, 2, 2]
    patch_frame = int(round((_symbol_start(lvus, 1) + 0.5 * P.pulse) * FPS))

    def draw(frame: np.ndarray, i: int, level: float, led: tuple[float, float],
             d: tuple[float, float]) -> None:
        draw_led(frame, led, level, color=P.bgr, radius=3.0)
        if i == patch_frame:
            half, off, colour = PATCH
            x, y = int(round(led[0] + off * d[0])), int(round(led[1] + off * d[1]))
            frame[y - half:y + half, x - half:x + half] = colour

    _read(_session(lvus, WALL, NEAR_CIRCLE, draw), lvus)
