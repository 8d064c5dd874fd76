"""The light decoder on issue 29's remaining DEV failures, through its public interface: a
symbol split by a pulse lost on the moving arm gives a Gap, never two symbols read as a
message; a small LED beside a lamp in a dim room is found; noise specks do not push the
LED out of the tracks.
"""

from __future__ import annotations

import numpy as np
from vbc_lbc.decoder import make_decoder
from vbc_lbc.encoder import LedSchedule, encode
from vbc_lbc.lightscene import Blinker, LedLook, LedPath, LightScene, render_scene
from vbc_lbc.params import LedParams

from vbc_core.lvu import Gap, SignalLost, Symbol, Toggle

SMALL = (320, 240)


def _decode(schedule: LedSchedule, scene: LightScene, seed: int = 0, **options) -> list:
    decoder = make_decoder(fps=scene.fps, color=scene.look.color, **options)
    events: list = []
    for i, t, frame in render_scene(schedule, scene, seed=seed):
        events += decoder.process(frame, t, i)
    return events + decoder.finish()


def _kinds(events: list) -> list:
    return ["T" if isinstance(e, Toggle) else "lost" if isinstance(e, SignalLost)
            else "Gap" if isinstance(e, Gap) else e.lvu
            for e in events if isinstance(e, Toggle | Symbol | SignalLost | Gap)]


def _first_symbol_start(p: LedParams) -> float:
    return p.lead_in + 2 * p.tc_pulse + p.gap + p.ipi


def test_a_pulse_lost_with_the_edges_beside_it_gives_a_gap() -> None:
    # a 3 whose middle pulse is hidden together with the end of the first pulse and the
    # start of the third: the dark between the pieces measures an IPI (400 ms), so its
    # length alone cannot tell; less the 50 ms each piece fell short it is a lost pulse's
    # 300 ms, and the decoder must say so (widened DEV, 5 m on the moving arm: 1, 1 read)
    p = LedParams()
    s0 = _first_symbol_start(p) + 2 * p.pulse + p.gap + p.ipi  # the 3 after a 2
    hide = (s0 + 0.05, s0 + 2 * (p.pulse + p.gap) + 0.05)
    scene = LightScene(look=LedLook(radius=1.5), size=SMALL,
                       path=LedPath(center=(160.0, 120.0), occlusions=(hide,)))
    kinds = _kinds(_decode(encode([2, 3, 1]), scene))
    assert kinds[:2] == ["T", 2] and kinds[-1] == "T", kinds
    body = kinds[2:-1]
    # the pieces of the 3 and the 1 after them: a Gap before the second piece at the latest
    # (a lone short pulse's loss may lie on either side of it; the parser reads nothing
    # across a Gap), never 1, 1 read on
    assert [k for k in body if k != "Gap"] == [1, 1, 1], kinds
    assert "Gap" in body[:2], kinds


def test_an_ipi_next_to_a_pulse_the_arm_half_hid_is_no_split() -> None:
    # the arm hides the first two frames of a 2's second pulse: that pulse measures one
    # frame, but its loss shows in the gap before it, not in the IPI after it: no Gap
    p = LedParams()
    s0 = _first_symbol_start(p)
    second = s0 + p.pulse + p.gap
    scene = LightScene(look=LedLook(radius=1.5), size=SMALL,
                       path=LedPath(center=(160.0, 120.0),
                                    occlusions=((second - 0.01, second + 0.06),)))
    assert _kinds(_decode(encode([2, 1, 2]), scene)) == ["T", 2, 1, 2, "T"]


def test_a_small_led_beside_a_lamp_in_a_dim_room_is_found() -> None:
    # a 0.7 px clear LED (2-3 m) in a dim room with a lamp: counted in, the lamp put the
    # scene's level at 255 and the core threshold at its ceiling, and the LED kept one core
    # pixel (no session); the level leaves blown-out lights and their glow out
    lamp = Blinker((60.0, 60.0), (224, 222, 255), radius=12.0, bloom=2.0, gain=0.6)
    scene = LightScene(look=LedLook(radius=0.7, gain=0.5), size=SMALL, brightness=0.3,
                       noise=6.0, lights=(lamp,), path=LedPath(center=(200.0, 150.0)))
    lvus = [3, 1, 2]
    assert _kinds(_decode(encode(lvus), scene)) == ["T", *lvus, "T"]


def test_noise_specks_do_not_push_the_led_out_of_the_tracks() -> None:
    # with room for few tracks, lights of the LED's colour that flash for one frame each
    # (specks) must not take the place of the LED while it is dark in its TC's gap
    specks = tuple(Blinker((30.0 + 40.0 * k, 30.0 + 35.0 * (k % 3)), (30, 30, 255),
                           radius=1.2, pattern=(0.03, 0.07 + 0.01 * k), phase=0.013 * k)
                   for k in range(6))
    scene = LightScene(look=LedLook(radius=1.5), size=SMALL, lights=specks,
                       path=LedPath(center=(200.0, 180.0)))
    lvus = [2, 1]
    assert _kinds(_decode(encode(lvus), scene, max_tracks=4)) == ["T", *lvus, "T"]


def test_a_one_frame_dip_between_two_long_lights_is_no_tc() -> None:
    # a light of the LED's colour lit for 0.6 s twice with a dip of one frame between (a
    # screen's brightness beat): no session; the protocol's TC gap is 100 ms, 2-3 frames
    dip = Blinker((160.0, 120.0), (30, 30, 255), radius=1.5, pattern=(0.6, 0.045, 0.6, 1.2))
    scene = LightScene(look=LedLook(gain=0.0), size=SMALL, lights=(dip,))
    quiet = LedSchedule(np.zeros(1), np.zeros(1, np.uint8), 8.0)
    assert not [e for e in _decode(quiet, scene) if isinstance(e, Toggle | Symbol)]
