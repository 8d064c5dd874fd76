"""The locked LED's colour signature, through the decoder's public interface: once locked, a
light whose ring (2-3 px outside its core) keeps too little of the saturation learnt around
the LED's own core is another light, however near, bright and LED-sized it is.

The case it was made for (docs/hybrid.md, session 33): on the arm at 1 m, white specks and
highlights lit in the LED's dark intervals passed the window's colour tests (their boxes
reached coloured parts of the arm) and were followed as the LED: a pulse too many, a misread
symbol, or "LED lit steadily" and the session lost. Here the other light is a white
highlight of the LED's size, faintly tinted by the LED's colour, beside a still LED: the
light it adds to the wall is red enough for the window's added-colour test, but the pixels
around its core are near grey, where the LED's bloom is red.
"""

from __future__ import annotations

import numpy as np
from vbc_lbc.decoder import make_decoder
from vbc_lbc.encoder import encode
from vbc_lbc.params import LedParams
from vbc_lbc.render import draw_led

from vbc_core.lvu import SignalLost, Symbol, Toggle

FPS = 30.0
WALL = (90.0, 90.0, 90.0)
LED = (60.0, 60.0)
#: the highlight: 15 px from the LED (inside the reach of a locked LED on the arm), drawn as
#: a light of the LED's size whose glow is white with a faint red tint (BGR)
HIGHLIGHT = (75.0, 60.0)
TINTED_WHITE = (210, 210, 255)
#: a frame is in the middle of a dark interval when the LED is dark in it and in the frames
#: this many either side (a gap within a burst is 3 frames, an IPI 12)
MIDDLE = 2


def _levels(lvus: list[int], p: LedParams) -> list[float]:
    """The LED's lit fraction in each frame's exposure (half a frame period before it)."""
    schedule = encode(lvus, p)
    t = np.arange(int((schedule.duration + 0.5) * FPS)) / FPS
    return schedule.on_fraction(t - 0.5 / FPS, t).tolist()


def _highlight_frames(levels: list[float]) -> set[int]:
    """The frames the highlight is lit in: the middle of every dark interval between two
    symbols (not the lead-in, the IPI after the opening TC, the one before the closing TC or
    the tail), so the LED has learnt its signature before the highlight first shows."""
    dark = [i for i in range(len(levels))
            if not any(levels[max(i - MIDDLE, 0):i + MIDDLE + 1])]
    stretches: list[list[int]] = []
    for i in dark:
        if stretches and stretches[-1][-1] == i - 1:
            stretches[-1].append(i)
        else:
            stretches.append([i])
    return {i for s in stretches[2:-2] for i in s}


def _decode(lvus: list[int]) -> tuple[list, int, int]:
    """The events of a session sending ``lvus``, the number of frames the highlight is lit
    in, and in how many of them the locked window saw it as a light (so it is the signature,
    not a colour test, that refuses it)."""
    p = LedParams(color="red")
    levels = _levels(lvus, p)
    lit_highlight = _highlight_frames(levels)
    base = np.empty((120, 160, 3), np.float32)
    base[:] = WALL
    rng = np.random.default_rng(3)
    # the hybrid decoder's settings for an LED on the arm (its reach takes in the highlight)
    decoder = make_decoder(fps=FPS, color="red", track_radius=48.0, window=64)
    events: list = []
    seen = 0
    for i, level in enumerate(levels):
        frame = np.clip(base + rng.normal(0.0, 2.0, base.shape), 0, 255).astype(np.uint8)
        if i in lit_highlight:
            draw_led(frame, HIGHLIGHT, 1.0, color=TINTED_WHITE, radius=3.0)
        draw_led(frame, LED, level, color=p.bgr, radius=3.0)
        events += decoder.process(frame, i / FPS, i)
        if i in lit_highlight and decoder.locked:
            seen += any(np.hypot(x - HIGHLIGHT[0], y - HIGHLIGHT[1]) < 2.0
                        for x, y, _ in decoder.lights)
    return events + decoder.finish(), len(lit_highlight), seen


def test_a_tinted_white_highlight_in_the_leds_darks_is_not_the_led() -> None:
    # without the signature the highlight is taken for the LED lit in the three IPIs between
    # the symbols: the four symbols run together into one burst (read 12)
    lvus = [2, 1, 3, 2]
    events, shown, seen = _decode(lvus)
    assert shown and seen == shown, (shown, seen)  # a light to the window, colour and all
    assert not [e for e in events if isinstance(e, SignalLost)], events
    assert [e.lvu for e in events if isinstance(e, Symbol)] == lvus
    assert sum(isinstance(e, Toggle) for e in events) == 2, events
