"""The search's hysteresis, through the decoder's public interface: a light already followed
stays lit through a frame in which it sinks to the search's threshold.

The case it was made for (docs/hybrid.md, session 32): a dim LED at 3 m on the moving arm
peaked 0-12 levels over the search's threshold, and one frame at it cut the first TC pulse
in two, so no session opened.
"""

from __future__ import annotations

import numpy as np
from vbc_lbc.decoder import make_decoder
from vbc_lbc.encoder import encode
from vbc_lbc.params import LedParams
from vbc_lbc.render import draw_led

from vbc_core.lvu import SignalLost, Symbol, Toggle

FPS = 30.0


def _decode(lvus: list[int]) -> list:
    p = LedParams(color="red")
    schedule = encode(lvus, p)
    # a dark room with a pale patch that sets the search's threshold at ~166
    base = np.full((120, 160, 3), 60.0, np.float32)
    base[5:35, 5:35] = 150.0
    # one frame 0.3 s into each TC pulse at 92 % of the LED's light: its core peaks at
    # 166-167 there, 173-178 in the pulses' other frames
    dips = {round((p.lead_in + 0.3) * FPS), round((p.lead_in + p.tc_pulse + p.gap + 0.3) * FPS)}
    rng = np.random.default_rng(5)
    decoder = make_decoder(fps=FPS, color="red")
    events: list = []
    for i in range(int((schedule.duration + 0.5) * FPS)):
        t = i / FPS
        level = float(schedule.on_fraction(np.array([t - 0.5 / FPS]), np.array([t]))[0])
        frame = np.clip(base + rng.normal(0.0, 2.0, base.shape), 0, 255).astype(np.uint8)
        # (off the 1-in-16 grid the scene's level is sampled on)
        draw_led(frame, (104.0, 72.0), level, color=p.bgr, radius=2.5,
                 gain=0.13 * (0.92 if i in dips else 1.0))
        events += decoder.process(frame, t, i)
    return events + decoder.finish()


def test_a_dim_led_dipping_to_the_threshold_in_its_tc_opens_the_session() -> None:
    # without the hysteresis the opening TC is two short pulses each time: no session
    # opens on it (the closing TC opens one, lost at the end of the stream)
    events = _decode([2, 1])
    kinds = [e.lvu if isinstance(e, Symbol) else type(e).__name__
             for e in events if isinstance(e, Toggle | Symbol | SignalLost)]
    assert kinds == ["Toggle", 2, 1, "Toggle"], kinds
