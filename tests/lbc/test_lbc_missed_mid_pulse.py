"""A frame inside a pulse in which the locked LED is missed is no dark frame, through the
decoder's public interface: the lights seen then are not remembered as another light's
beyond the next dark frame.

The case it was made for (docs/protocol-lbc.md, session 34): on the moving arm at 1 m the
room's light was switched on in the middle of a pulse; in that frame the LED's core merged
with the brightened wall into one blob 22 px off, out of the track's reach, so the LED read
dark. The decoder took the frame for one in which the protocol says the LED is dark (it came
within a gap of its last lit frame), kept the blob as another light for 2.5 s, and barred
the LED's own light beside it from the rest of the session: lost after 9 of 16 symbols.
Here an LED circling as on the arm meets, in one frame in the middle of a pulse, a bright
patch whose blob takes in its core.
"""

from __future__ import annotations

import numpy as np
from vbc_lbc.decoder import make_decoder
from vbc_lbc.encoder import encode
from vbc_lbc.params import LedParams
from vbc_lbc.render import draw_led

from vbc_core.lvu import SignalLost, Symbol, Toggle

FPS = 30.0
WALL = 90.0
CENTRE = (80.0, 60.0)
#: the LED's circle: radius (px) and speed (px/s), about the arm's at 1 m
CIRCLE = (20.0, 60.0)
#: the patch: half-size (px), how far its centre lies from the LED (px, outward from the
#: circle's centre), and its colour (BGR, the wall lit white with the LED's red glow on it)
PATCH = (12, 16.0, (235, 235, 255))


def _decode(lvus: list[int], patch_frame: int) -> list:
    """The events of a session sending ``lvus``; the patch shows in frame ``patch_frame``."""
    p = LedParams(color="red")
    schedule = encode(lvus, p)
    t = np.arange(int((schedule.duration + 0.5) * FPS)) / FPS
    levels = schedule.on_fraction(t - 0.5 / FPS, t).tolist()
    rng = np.random.default_rng(7)
    decoder = make_decoder(fps=FPS, color="red")
    events: list = []
    for i, level in enumerate(levels):
        frame = np.clip(WALL + rng.normal(0.0, 2.0, (120, 160, 3)), 0, 255).astype(np.uint8)
        angle = CIRCLE[1] / CIRCLE[0] * i / FPS
        c, s = np.cos(angle), np.sin(angle)
        led = (CENTRE[0] + CIRCLE[0] * c, CENTRE[1] + CIRCLE[0] * s)
        draw_led(frame, led, level, color=p.bgr, radius=3.0)
        if i == patch_frame:
            half, off, colour = PATCH
            x, y = int(round(led[0] + off * c)), int(round(led[1] + off * s))
            frame[y - half:y + half, x - half:x + half] = colour
        events += decoder.process(frame, i / FPS, i)
    return events + decoder.finish()


def _mid_pulse(lvus: list[int], symbol: int) -> int:
    """The frame in the middle of the first pulse of symbol number ``symbol`` (0-based)."""
    p = LedParams()
    start = p.lead_in + p.tc_pulses * p.tc_pulse + (p.tc_pulses - 1) * p.gap + p.ipi
    for k in lvus[:symbol]:
        start += k * p.pulse + (k - 1) * p.gap + p.ipi
    return int(round((start + 0.5 * p.pulse) * FPS))


def test_a_led_missed_in_the_middle_of_a_pulse_is_not_barred_afterwards() -> None:
    lvus = [2, 1, 2, 2]
    events = _decode(lvus, _mid_pulse(lvus, 1))
    assert not [e for e in events if isinstance(e, SignalLost)], events
    assert [e.lvu for e in events if isinstance(e, Symbol)] == lvus
    assert sum(isinstance(e, Toggle) for e in events) == 2, events
