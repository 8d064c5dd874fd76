"""Issue 29: the moving LED, sub-frame edges, merged pulses, other lights, dim light.

Every clip comes from the widened light simulator (:mod:`vbc_lbc.lightscene`) and goes
through the decoder's public factory with the CLI's defaults (only the LED's colour is set,
as a user would).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from vbc_hybrid.fuse import Fuser
from vbc_lbc.decoder import make_decoder
from vbc_lbc.encoder import LedSchedule, encode
from vbc_lbc.lightscene import (
    BLINK_PATTERNS,
    AutoExposure,
    Blinker,
    LedLook,
    LedPath,
    LightScene,
    Panel,
    render_scene,
    sample_scene,
)
from vbc_lbc.params import NAMED_BGR

from vbc_core.lvu import SignalLost, Symbol, Toggle

SMALL = (320, 240)


def _decode(schedule: LedSchedule, scene: LightScene, seed: int = 0) -> list:
    decoder = make_decoder(fps=scene.fps, color=scene.look.color)
    events: list = []
    for i, t, frame in render_scene(schedule, scene, seed=seed):
        events += decoder.process(frame, t, i)
    return events + decoder.finish()


def _kinds(events: list) -> list:
    return ["T" if isinstance(e, Toggle) else e.lvu if isinstance(e, Symbol) else "lost"
            for e in events if isinstance(e, Toggle | Symbol | SignalLost)]


def test_a_led_on_the_moving_arm_is_followed_through_the_session() -> None:
    # 1 m: 0.15 m/s on a 10 cm circle is 83 px/s on a 28 px circle (640 px, 60 deg), plus a
    # straight approach move of 40 px; the LED's axis swings as it goes round
    path = LedPath(center=(160.0, 120.0), circle_px=28.0, speed_px=83.0,
                   approach=((1.0, 2.5, 40.0, -20.0),), tilt_deg=10.0, swing_deg=15.0)
    scene = LightScene(look=LedLook(radius=2.8, beam_exp=4.0), path=path, size=SMALL)
    lvus = [3, 1, 2, 1]
    assert _kinds(_decode(encode(lvus), scene)) == ["T", *lvus, "T"]


def test_a_short_occlusion_does_not_lose_the_moving_led() -> None:
    path = LedPath(center=(160.0, 120.0), circle_px=14.0, speed_px=42.0,
                   occlusions=((2.65, 2.72),))  # the arm in front, in the IPI after the TC
    scene = LightScene(look=LedLook(radius=1.4), path=path, size=SMALL)
    assert _kinds(_decode(encode([2, 2]), scene)) == ["T", 2, 2, "T"]


def test_a_second_led_lit_as_the_next_pulse_is_due_is_not_taken_for_the_moving_led() -> None:
    # a second LED of the sender's colour (0.5 s on, 0.5 s off) 35 px beside the arm's path:
    # it lights one frame before the first pulse of the 1, inside the reach the LED's speed
    # grew over the IPI, and was dark in the LED's last dark frame; it was lit in earlier
    # darks of the LED, so it is another light (remembered, not one frame only)
    path = LedPath(center=(10.0, 120.0), approach=((0.0, 6.0, 300.0, 0.0),))
    other = Blinker((130.0, 140.0), NAMED_BGR["red"], radius=1.4, pattern=(0.5, 0.5),
                    phase=0.63)
    scene = LightScene(look=LedLook(radius=1.4), path=path, lights=(other,), size=SMALL)
    assert _kinds(_decode(encode([2, 1, 2]), scene)) == ["T", 2, 1, 2, "T"]


def _with_flash(schedule: LedSchedule, at: float, width: float) -> LedSchedule:
    t = np.concatenate((schedule.t, [at, at + width]))
    on = np.concatenate((schedule.on, [1, 0]))
    order = np.argsort(t)
    return LedSchedule(t[order], on[order], schedule.duration, schedule.lvus, schedule.params)


def test_a_dim_frame_in_the_ipi_does_not_merge_two_ones() -> None:
    # A 12 ms light in the middle of the IPI between two 1s (a reflection, crosstalk) lights
    # a third of one frame's exposure at 4 m: its core still passes the threshold, and read
    # as lit it split the IPI into two gaps, the two 1s one burst: a 3 of raw 3.42 (the
    # evaluation's "3.5"). Its lit fraction says it was mostly dark.
    base = encode([1, 1])
    p = base.params
    assert p is not None
    first = p.lead_in + 2 * p.tc_pulse + p.gap + p.ipi  # the first 1 rises here
    flashed = _with_flash(base, first + p.pulse + 0.5 * p.ipi, 0.012)
    scene = LightScene(look=LedLook(radius=0.9, gain=0.5), path=LedPath(center=(160.0, 120.0)),
                       size=SMALL, exposure=1 / 30, noise=3.0)
    events = _decode(flashed, scene)
    assert _kinds(events) == ["T", 1, 1, "T"]


# derandomized: a rendered round trip must draw the same scenes on every run (CI)
@settings(max_examples=4, deadline=None, derandomize=True)
@given(st.floats(0.0, 1.0 / 30), st.integers(0, 1000))
def test_edges_within_the_frame_measure_pulses_to_a_tenth_of_an_lvu(shift: float,
                                                                     seed: int) -> None:
    # a full-period exposure: the frames straddling each edge say where in the frame it was,
    # so the measured count is within 0.1 LVU of the sent one wherever the edges fall
    scene = LightScene(look=LedLook(radius=2.0), path=LedPath(center=(160.0, 120.0)),
                       size=SMALL, exposure=1 / 30, pad=0.6 + shift)
    lvus = [1, 3, 2]
    events = _decode(encode(lvus), scene, seed)
    syms = [e for e in events if isinstance(e, Symbol)]
    assert [s.lvu for s in syms] == lvus
    assert all(abs(s.raw - s.lvu) <= 0.1 for s in syms), [s.raw for s in syms]


def test_other_lights_and_a_second_blinking_led_open_no_session() -> None:
    # no sender: a second red LED for every blink pattern of the distribution, a lamp, a
    # glint, a window and a flickering screen, the room's light switched, auto-exposure
    red = NAMED_BGR["red"]
    lights = tuple(Blinker((30.0 + 36.0 * k, 40.0 + 20.0 * (k % 2)), red, radius=2.0,
                           pattern=pat, phase=0.3 * k) for k, pat in enumerate(BLINK_PATTERNS))
    lights += (Blinker((60.0, 200.0), (180, 220, 255), radius=10.0, bloom=2.0),
               Blinker((250.0, 190.0), (255, 255, 255), radius=1.5, bloom=1.0, gain=0.6))
    panels = (Panel((120, 150, 200, 230), level=140.0),
              Panel((220, 100, 310, 160), color=(255, 255, 255), level=120.0, content_hz=3.0,
                    flicker_hz=9.0, flicker_depth=0.4, seed=3))
    scene = LightScene(look=LedLook(gain=0.0), lights=lights, panels=panels, size=SMALL,
                       auto_exposure=AutoExposure(), room_steps=((6.0, 0.5),))
    quiet = LedSchedule(np.zeros(1), np.zeros(1, np.uint8), 14.0)
    assert not [e for e in _decode(quiet, scene) if isinstance(e, Toggle | Symbol)]


def test_a_diffused_led_in_a_dim_room_needs_no_hand_set_threshold() -> None:
    # diffused: its core is driven a quarter as hard and never saturates; dim room, dimmer
    # LED, auto-exposure raising the gain: the levels come from the session's own TC
    scene = LightScene(look=LedLook(color="green", radius=1.5, gain=0.5, diffuser=1.0),
                       path=LedPath(center=(160.0, 120.0)), size=SMALL, brightness=0.3,
                       noise=6.0, auto_exposure=AutoExposure())
    lvus = [2, 4, 1]
    assert _kinds(_decode(encode(lvus), scene)) == ["T", *lvus, "T"]


def test_a_far_led_whose_core_is_one_saturated_pixel_is_found_beside_a_screen() -> None:
    # a dim room with a screen: the screen sets the search's core threshold, and the far LED's
    # core above it is one saturated pixel (its colour around it), found all the same
    panels = (Panel((10, 150, 110, 230), color=(255, 255, 255), level=110.0, content_hz=2.0,
                    flicker_hz=9.0, flicker_depth=0.3, seed=5),)
    scene = LightScene(look=LedLook(radius=0.6, gain=0.45), path=LedPath(center=(200.0, 110.0)),
                       panels=panels, size=SMALL, brightness=0.3, noise=6.0)
    assert _kinds(_decode(encode([2, 1, 3]), scene, seed=4)) == ["T", 2, 1, 3, "T"]


def test_the_distribution_draws_a_scene_per_seed_and_keeps_the_led_in_its_beam() -> None:
    a = sample_scene(np.random.default_rng(5), distance=2.0, moving=True)
    b = sample_scene(np.random.default_rng(5), distance=2.0, moving=True)
    assert a == b and a.path.moving
    for s in range(20):
        sc = sample_scene(np.random.default_rng(s), distance=3.0, moving=True)
        worst = sc.path.tilt_deg + sc.path.swing_deg
        assert np.cos(np.radians(worst)) ** sc.look.beam_exp >= 0.35 - 1e-9
    quiet = sample_scene(np.random.default_rng(1), distance=1.0, sender=False)
    assert quiet.look.gain == 0.0 and replace(quiet.look, gain=1.0).gain == 1.0


def _session(channel: str, lvus: list[int]) -> list:
    out: list = [Toggle(t=0.0, frame=0, channel=channel)]
    for k, v in enumerate(lvus):
        out.append(Symbol(lvu=v, raw=float(v), confidence=0.9, t_start=1.0 + k,
                          t_end=1.5 + k, frame_start=30 * k, frame_end=30 * k + 10,
                          channel=channel))
    out.append(Toggle(t=2.0 + len(lvus), frame=90, channel=channel))
    return out


def test_auto_mode_passes_a_lone_light_session_to_the_fused_channel() -> None:
    fuser = Fuser("auto", wait_s=1.0)
    out: list = []
    for e in _session("lbc", [2, 1, 3]):
        out += fuser.feed(e, e.t_end if isinstance(e, Symbol) else e.t)
    out += fuser.finish(100.0)
    assert [e.lvu for e in out if isinstance(e, Symbol)] == [2, 1, 3]
    assert all(e.channel == "hybrid" for e in out)
    assert out[0].info["cross_check"]["missing"] == "mbc"
