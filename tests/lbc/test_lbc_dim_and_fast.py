"""Issue 29: an LED that saturated in its TC and is dimmer after it, and an LED
on the arm moving faster between two pulses than its last velocity says.

Scenes from the widened light simulator (:mod:`vbc_lbc.lightscene`), decoded through the
public factory with the CLI's defaults (only the LED's colour set, as a user would).
"""

from __future__ import annotations

from vbc_lbc.decoder import make_decoder
from vbc_lbc.encoder import LedSchedule, encode
from vbc_lbc.levels import LedLevels
from vbc_lbc.lightscene import AutoExposure, LedLook, LedPath, LightScene, render_scene

from vbc_core.lvu import SignalLost, Symbol, Toggle


def _kinds(schedule: LedSchedule, scene: LightScene, seed: int = 0) -> list:
    decoder = make_decoder(fps=scene.fps, color=scene.look.color)
    events: list = []
    for i, t, frame in render_scene(schedule, scene, seed=seed):
        events += decoder.process(frame, t, i)
    events += decoder.finish()
    return ["T" if isinstance(e, Toggle) else e.lvu if isinstance(e, Symbol) else "lost"
            for e in events if isinstance(e, Toggle | Symbol | SignalLost)]


def test_a_saturating_leds_threshold_falls_below_the_ceiling_only_in_a_dark_room() -> None:
    # saturated in its TC (255), dark at 45: its symbols peak at 220-240 and must pass
    led = LedLevels(floor=100.0, ceiling=230.0, min_contrast=16.0)
    bright = LedLevels(floor=100.0, ceiling=230.0, min_contrast=16.0)
    for _ in range(20):
        led.seen(True, 255.0)
        led.seen(False, 45.0)
        bright.seen(True, 255.0)  # a bright room: the blown-out-core test stays
        bright.seen(False, 190.0)
    assert led.threshold(180.0) == 150.0  # halfway
    assert bright.threshold(180.0) == 230.0


def test_a_diffused_led_with_a_narrow_beam_at_5_m_in_a_dim_room() -> None:
    # its core just saturates in the TC (peak 231 on average) and peaks under the old
    # blown-out ceiling (230) after it: each pulse was seen in one frame of three
    scene = LightScene(look=LedLook(color="red", radius=0.7, gain=0.5, diffuser=1.0,
                                    beam_exp=12.0),
                       path=LedPath(center=(360.0, 162.0), tilt_deg=8.0),
                       brightness=0.3, noise=6.0)
    lvus = [5, 1, 1, 3]
    assert _kinds(encode(lvus), scene) == ["T", *lvus, "T"]


def test_a_led_speeding_up_in_the_dark_at_1_m_is_followed() -> None:
    # 0.15 m/s on a 10 cm circle at 1 m (83 px/s on 28 px) and straight approach moves:
    # between two pulses the LED went 43 px, farther than the velocity measured across the
    # last dark said (40 px/s measured, 100 px/s moved)
    path = LedPath(center=(378.9, 233.8), circle_px=27.7, speed_px=83.1, phase=6.249,
                   approach=((0.666, 1.825, 25.47, -49.53), (4.52, 5.656, 36.42, -21.83)),
                   tilt_deg=21.0, swing_deg=4.3)
    scene = LightScene(look=LedLook(color="yellow", radius=2.14, gain=0.58, diffuser=0.3),
                       path=path, brightness=0.3, noise=6.0, auto_exposure=AutoExposure())
    lvus = [3, 4, 2, 1, 1, 2]
    assert _kinds(encode(lvus), scene) == ["T", *lvus, "T"]
