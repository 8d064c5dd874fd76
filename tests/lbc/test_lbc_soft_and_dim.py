"""Issue 29: dim light with the decoder's defaults, and no message the LED never sent.

* The simulator's dim preset scales the whole image, the LED included, so the LED's centre
  tops out near 155-180 grey levels and never reaches the classic core threshold (230): the
  decoder must find its levels in the video (``vbc_lbc.levels``), not from a hand-set
  ``core_v``.
* A pulse the camera lost (on a moving arm, the LED's bloom too pale for its colour test)
  turned a 2 into a 1 after a too-long dark; the 1 measured below 1 was trusted and, with the
  next two 1s, read as ``Atomic -> Halt``, a message never sent.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from vbc_hybrid.simulate import iter_hybrid_frames
from vbc_lbc.decoder import make_decoder
from vbc_lbc.encoder import LedSchedule, encode
from vbc_lbc.levels import LedLevels, LevelError, SceneLevel
from vbc_lbc.render import render_clip

from vbc_core.grammar import encode_session, lvus_of, parse_session
from vbc_core.grammar.parser import read_messages
from vbc_core.lvu import Symbol

HALT = "Atomic -> Halt"
MINUS_137 = "Movement -> TCPMovement -> Self -> Integer -> -137"


def _lvus(g, text: str) -> list[int]:
    return lvus_of(encode_session(g, parse_session(g, text)))


def _read(g, frames) -> list[str]:
    decoder = make_decoder(fps=30.0)  # the CLI's defaults: no threshold set by hand
    events = []
    for i, t, f in frames:
        events += decoder.process(f, t, i)
    events += decoder.finish()
    return [m.text for m in read_messages(g, events, channel="lbc")]


@pytest.mark.parametrize("distance", [2.0, 5.0])
def test_led_alone_in_dim_light_with_the_default_settings(default_grammar, distance) -> None:
    g = default_grammar
    frames = iter_hybrid_frames(encode(_lvus(g, HALT)), distance=distance, lighting="dim",
                                seed=2001)
    assert _read(g, frames) == [HALT]


def _as_seen_on_the_arm(schedule: LedSchedule) -> LedSchedule:
    """The schedule as the camera saw it on the hybrid clip of issue 29: the first symbol's
    first pulse lost, and only the last 40 ms of its second pulse seen."""
    # transitions: 0 dark, TC on/off/on/off (1-4), then the first symbol's pulses (5-8)
    t = schedule.t.copy()
    t[7] = t[8] - 0.04
    keep = np.ones(len(t), bool)
    keep[[5, 6]] = False
    return LedSchedule(t[keep], schedule.on[keep], schedule.duration, schedule.lvus,
                       schedule.params)


def test_a_lost_pulse_is_never_read_as_another_message(default_grammar) -> None:
    g = default_grammar
    lvus = _lvus(g, MINUS_137)
    assert lvus[:3] == [2, 1, 1]  # read without its first pulse: 1, 1, 1 = Atomic -> Halt
    clip = render_clip(_as_seen_on_the_arm(encode(lvus)), size=(160, 120),
                       led_center=(80.0, 60.0), noise=3.0)
    decoder = make_decoder()
    events = []
    for i, t, f in clip:
        events += decoder.process(f, t, i)
    events += decoder.finish()
    first = next(e for e in events if isinstance(e, Symbol))
    assert first.lvu == 1 and first.confidence < 0.5 and first.raw > 1.5  # points at the 2
    assert [m.text for m in read_messages(g, events, channel="lbc")] == [MINUS_137]


# -- the level state machines ------------------------------------------------------------

levels = st.floats(0, 255, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(st.lists(levels, min_size=1, max_size=60), st.floats(0, 40), st.floats(0.01, 1.0))
def test_scene_threshold_stays_between_floor_and_ceiling(brights, margin, alpha) -> None:
    scene = SceneLevel(floor=100.0, ceiling=230.0, margin=margin, alpha=alpha)
    assert scene.threshold == 230.0  # nothing seen yet: the classic blown-out core
    for b in brights:
        thr = scene.update(b)
        assert 100.0 <= thr <= 230.0
        assert scene.level is not None
        assert min(brights) - 1e-9 <= scene.level <= max(brights) + 1e-9  # an average


@settings(max_examples=200, deadline=None)
@given(st.floats(120, 255), st.floats(0, 200), st.floats(100, 230),
       st.lists(st.booleans(), min_size=1, max_size=80))
def test_led_threshold_lies_between_its_levels(on, off, scene, pattern) -> None:
    led = LedLevels(floor=100.0, ceiling=230.0, min_contrast=16.0)
    for lit in pattern:
        led.seen(lit, on if lit else off)
    thr = led.threshold(scene)
    assert 100.0 <= thr <= 230.0
    if not led.calibrated:  # one level unseen, or too close: the scene's threshold
        assert thr == max(100.0, min(scene, 230.0))
    else:  # halfway between its levels, as floor and ceiling allow; a saturating LED's
        # from halfway over a dark background up to 3/4 over a bright one
        assert on - off >= 16.0
        half = min(230.0, max(100.0, 0.5 * (on + off)))
        if on < 230.0 or off <= 0.35 * 230.0:
            assert thr == pytest.approx(half)
        else:
            assert half - 1e-9 <= thr <= min(230.0, max(100.0, off + 0.75 * (on - off))) + 1e-9
        assert thr < on


@settings(max_examples=100, deadline=None)
@given(st.floats(150, 200), st.floats(60, 130), st.floats(0.05, 0.5))
def test_led_levels_follow_a_light_that_dims(on, off, alpha) -> None:
    led = LedLevels(floor=50.0, ceiling=255.0, min_contrast=16.0, alpha=alpha)
    for _ in range(5):
        led.seen(True, 250.0)
        led.seen(False, off)
    for _ in range(200):  # the LED moved away: its core now peaks at ``on``
        led.seen(True, on)
        led.seen(False, off)
    assert led.threshold(0.0) == pytest.approx(0.5 * (on + off), abs=0.5)


def test_bad_level_settings() -> None:
    with pytest.raises(LevelError):
        SceneLevel(floor=200.0, ceiling=100.0)
    with pytest.raises(LevelError):
        LedLevels(floor=0.0, ceiling=255.0, alpha=0.0)
