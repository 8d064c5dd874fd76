"""A far LED turned away from the camera, through the decoder's public interface: once
locked on an LED whose own core is a few pixels, a core of one pixel at the LED's own
threshold (not saturated) is its light.

The case it was made for (docs/protocol-lbc.md, session 34): a red LED at 5 m in dim light on
the moving arm, its beam falling off at 60 degrees and more off its axis, kept a single core
pixel at 218-224 in some pulses; a one-pixel core then had to be saturated (250), and two of
its 1s were lost. Here a still LED signals its TC and first symbol with a full core of a
few saturated pixels, then sends the rest turned away: one core pixel at 224 in its bloom.
It moves on a small circle, as on the arm, so its track is no still one (a still LED's
track is lit by any core pixel within 2 px of it).
"""

from __future__ import annotations

import numpy as np
from vbc_lbc.decoder import make_decoder
from vbc_lbc.encoder import encode
from vbc_lbc.params import LedParams
from vbc_lbc.render import draw_led

from vbc_core.lvu import SignalLost, Symbol, Toggle

FPS = 30.0
#: a dim room (the simulator's dim preset scales the whole image)
WALL = 40.0
CENTRE = (80.0, 60.0)
#: its circle: radius (px) and speed (px/s): 12 px in an IPI
CIRCLE = (12.0, 30.0)
#: the turned-away LED: one core pixel (BGR) and its red bloom, the 8 pixels around it
TURNED_CORE = (150, 150, 224)
TURNED_BLOOM = (20, 20, 120)


def _decode(lvus: list[int], full_until: float) -> list:
    """The events of a session sending ``lvus``: the LED fully lit in the frames before
    ``full_until`` (s), turned away after it."""
    p = LedParams(color="red")
    schedule = encode(lvus, p)
    t = np.arange(int((schedule.duration + 0.5) * FPS)) / FPS
    levels = schedule.on_fraction(t - 0.5 / FPS, t).tolist()
    rng = np.random.default_rng(5)
    decoder = make_decoder(fps=FPS, color="red")
    events: list = []
    for i, level in enumerate(levels):
        frame = np.clip(WALL + rng.normal(0.0, 2.0, (120, 160, 3)), 0, 255).astype(np.uint8)
        angle = CIRCLE[1] / CIRCLE[0] * i / FPS
        led = (CENTRE[0] + CIRCLE[0] * np.cos(angle), CENTRE[1] + CIRCLE[0] * np.sin(angle))
        if i / FPS < full_until:
            draw_led(frame, led, level, color=p.bgr, radius=0.7, gain=0.5)
        elif level >= 0.5:
            x, y = int(round(led[0])), int(round(led[1]))
            frame[y - 1:y + 2, x - 1:x + 2] = TURNED_BLOOM
            frame[y, x] = TURNED_CORE
        events += decoder.process(frame, i / FPS, i)
    return events + decoder.finish()


def test_a_far_led_turned_away_keeps_its_one_pixel_core() -> None:
    lvus = [2, 1, 3]
    p = LedParams()
    # fully lit through the TC and the first symbol (the track learns its few-pixel core)
    full_until = p.lead_in + p.tc_pulses * p.tc_pulse + p.gap + p.ipi + 2 * p.pulse + p.gap + 0.2
    events = _decode(lvus, full_until)
    assert not [e for e in events if isinstance(e, SignalLost)], events
    assert [e.lvu for e in events if isinstance(e, Symbol)] == lvus
    assert sum(isinstance(e, Toggle) for e in events) == 2, events
