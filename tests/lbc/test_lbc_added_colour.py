"""The locked window's added-colour rule, through the decoder's public interface: the light a
pixel adds to its background must carry colour of its own (its brightest less its weakest
channel, at least 24 levels), not only the LED's hue.

The case it was made for (docs/hybrid.md, session 31): a white part of the arm brighter than
a slightly tinted wall adds white less the tint, the tint's complement: the LED's hue at a
high relative saturation but a few levels of colour. Beside a yellow LED on a bluish grey
wall it was taken for the LED lit in its darks ("LED lit steadily"), and the session lost.
"""

from __future__ import annotations

import numpy as np
from vbc_lbc.decoder import make_decoder
from vbc_lbc.encoder import encode
from vbc_lbc.params import LedParams
from vbc_lbc.render import draw_led

from vbc_core.lvu import SignalLost, Symbol

FPS = 30.0
WALL = (90.0, 90.0, 90.0)
#: a bluish grey surface beside the LED and, on it, a white bar a little brighter
TINTED = (150.0, 140.0, 135.0)
#: what the bar adds to the surface: hue 26 (yellow), relative saturation 0.35 (HSV S 89,
#: over the locked window's floor of 50), 46 levels of brightness, but 16 of colour
BAR_EXCESS = (30.0, 44.0, 46.0)


def _scene() -> np.ndarray:
    img = np.empty((150, 200, 3), np.float32)
    img[:] = WALL
    img[40:80, 110:160] = TINTED
    img[58:62, 132:140] = np.add(TINTED, BAR_EXCESS)  # 46 px from the LED, in its window
    return img


def _decode(lvus: list[int]) -> list:
    p = LedParams(color="yellow")
    schedule = encode(lvus, p)
    base = _scene()
    rng = np.random.default_rng(3)
    # the hybrid decoder's settings for an LED on the arm (its window reaches the bar)
    decoder = make_decoder(fps=FPS, color="yellow", track_radius=48.0, window=64)
    events: list = []
    for i in range(int((schedule.duration + 0.5) * FPS)):
        t = i / FPS
        level = float(schedule.on_fraction(np.array([t - 0.5 / FPS]), np.array([t]))[0])
        frame = np.clip(base + rng.normal(0.0, 2.0, base.shape), 0, 255).astype(np.uint8)
        draw_led(frame, (90.0, 60.0), level, color=p.bgr, radius=3.0)
        events += decoder.process(frame, t, i)
    return events + decoder.finish()


def test_a_white_bar_on_a_tinted_wall_beside_the_led_is_not_the_led() -> None:
    # without the colour floor the bar passes as the yellow LED lit while it is dark: the
    # session is lost ("LED lit steadily") and a second one opens at the closing TC
    events = _decode([2, 1, 3])
    assert not [e for e in events if isinstance(e, SignalLost)], events
    assert [e.lvu for e in events if isinstance(e, Symbol)] == [2, 1, 3]
