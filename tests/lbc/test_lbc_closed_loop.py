"""Closed loop encode -> render -> decode on short clips: conditions the decoder must survive."""

from __future__ import annotations

import numpy as np
import pytest
from vbc_lbc.decoder import LbcDecoder
from vbc_lbc.encoder import LedSchedule, encode
from vbc_lbc.params import LedParams
from vbc_lbc.render import Distractor, draw_led, frame_times, make_background

from vbc_core.interfaces import Decoder
from vbc_core.lvu import Symbol

RED = (30, 30, 255)


def test_is_a_decoder() -> None:
    decoder = LbcDecoder()
    assert isinstance(decoder, Decoder) and decoder.channel == "lbc"


def test_nominal_closed_loop(decode, kinds) -> None:
    schedule = encode([2, 1, 3])
    events = decode(schedule)
    assert kinds(events) == ["Toggle", 2, 1, 3, "Toggle"]
    assert all(e.confidence == 1.0 and e.raw == pytest.approx(e.lvu, abs=0.2)
               for e in events if isinstance(e, Symbol))
    cx, cy = events[0].info["center"]
    assert abs(cx - 80) < 1.5 and abs(cy - 60) < 1.5
    # the first symbol's first pulse starts when the schedule says (render pad 0.5 s)
    first_pulse = schedule.t[schedule.on == 1][2] + 0.5
    assert abs(events[1].t_start - first_pulse) <= 1 / 30
    assert all(e.channel == "lbc" for e in events)


@pytest.mark.parametrize(
    "scene",
    [
        {"noise": 10.0, "brightness": 0.25},  # dim, noisy scene
        {"gain": 0.45, "radius": 2.0, "noise": 5.0},  # dim, small LED
        {"jitter": 0.006, "drop_prob": 0.15},  # jittered timestamps, dropped frames
        {"fps_wobble": 0.4},  # variable frame rate
        {"fps": 15.0},  # pulses of 1.5 frame periods
        {"fps": 60.0},
        {"exposure": 1 / 30},  # exposure over the whole frame period
    ],
    ids=["dim_scene", "dim_led", "jitter_drops", "variable_fps", "fps15", "fps60", "exposure"],
)
def test_closed_loop_conditions(scene: dict, decode, kinds) -> None:
    assert kinds(decode(encode([3, 1, 2]), seed=7, **scene)) == ["Toggle", 3, 1, 2, "Toggle"]


def test_other_lights_in_view_are_ignored(decode, kinds) -> None:
    distractors = [
        Distractor((20.0, 20.0), radius=5.0),  # steady white lamp
        Distractor((140.0, 20.0), color=RED),  # steady red lamp
        Distractor((140.0, 100.0), color=RED, period=0.2),  # red, blinking in the pulse rhythm
        Distractor((20.0, 100.0), color=RED, period=1.2, duty=0.5),  # red, 600 ms on/off
    ]
    events = decode(encode([2, 2, 1]), distractors=distractors)
    assert kinds(events) == ["Toggle", 2, 2, 1, "Toggle"]


def test_a_blinking_neighbour_whose_bloom_touches_the_led(decode, kinds) -> None:
    # 16 px away, same colour, bigger, blinking at another rhythm: blooms merge when both lit
    neighbour = Distractor((64.0, 56.0), color=RED, radius=4.0, period=0.35, duty=0.3)
    events = decode(encode([3, 1, 2]), distractors=[neighbour])
    assert kinds(events) == ["Toggle", 3, 1, 2, "Toggle"]


def test_pulses_near_the_frame_period(decode, kinds) -> None:
    # pulses and gaps of 1.35 frame periods at 30 FPS, with a short (sharp) exposure
    fast = LedParams(pulse=0.045, gap=0.045, ipi=0.2, tc_pulse=0.25, lead_in=0.2, tail=0.2)
    events = decode(encode([3, 2, 4], fast), fast, exposure=0.004)
    assert kinds(events) == ["Toggle", 3, 2, 4, "Toggle"]


def test_dropped_frames_inside_a_gap(decode, kinds) -> None:
    schedule = encode([2, 1])
    times = frame_times(schedule.duration + 1.0, 30.0)
    # the first symbol's gap (0.5 s render pad): its 3 frames at 30 FPS
    gap_start = schedule.t[schedule.on == 1][2] + 0.5 + 0.1
    in_gap = np.flatnonzero((times > gap_start) & (times < gap_start + 0.1))
    assert len(in_gap) == 3
    two = decode(schedule, times=np.delete(times, in_gap[:2]), exposure=0.004)
    assert kinds(two) == ["Toggle", 2, 1, "Toggle"]
    assert two[1].confidence > 0.9  # one frame of the gap still seen: timing is still clear
    # all of the gap lost: one long pulse; read as two pulses run together, flagged unsure
    three = decode(schedule, times=np.delete(times, in_gap), exposure=0.004)
    assert kinds(three) == ["Toggle", 2, 1, "Toggle"]
    assert three[1].confidence <= 0.3 and three[2].confidence == 1.0


def test_pulse_lost_to_dropped_frames_inside_a_burst(decode, kinds) -> None:
    schedule = encode([3])
    times = frame_times(schedule.duration + 1.0, 30.0)
    middle = schedule.t[schedule.on == 1][3] + 0.5  # the symbol's second pulse
    lost = np.flatnonzero((times > middle - 0.01) & (times < middle + 0.11))
    events = decode(schedule, times=np.delete(times, lost), exposure=0.004)
    # a 300 ms dark is surely longer than the 250 ms threshold: the burst splits, but the
    # part before the too-short IPI is flagged unsure, and a Gap says a symbol may be split
    # there (gap + lost pulse + gap is nearer 300 ms than an IPI's 400): no message is read
    # from the pieces
    assert kinds(events) == ["Toggle", 1, "Gap", 1, "Toggle"]
    assert events[1].confidence <= 0.2 and events[3].confidence == 1.0


def test_pulse_lost_next_to_an_ipi_is_flagged(decode, kinds) -> None:
    schedule = encode([2, 2])
    times = frame_times(schedule.duration + 1.0, 30.0)
    first = schedule.t[schedule.on == 1][4] + 0.5  # the second symbol's first pulse
    lost = np.flatnonzero((times > first - 0.01) & (times < first + 0.11))
    events = decode(schedule, times=np.delete(times, lost), exposure=0.004)
    # nothing can tell which burst the pulse belonged to: both neighbours of the long dark
    # are marked unsure, so the grammar parser may correct either
    assert kinds(events) == ["Toggle", 2, 1, "Toggle"]
    assert events[1].confidence < 0.5 and events[2].confidence < 0.5


def test_irregular_frame_timing_from_timestamps(decode, kinds) -> None:
    rng = np.random.default_rng(3)
    times = np.cumsum(rng.uniform(1 / 45, 1 / 22, size=400))
    schedule = encode([1, 4, 2])
    events = decode(schedule, times=times[times < schedule.duration + 1.0])
    assert kinds(events) == ["Toggle", 1, 4, 2, "Toggle"]


def test_two_sessions_in_one_stream(decode, kinds) -> None:
    a, b = encode([2]), encode([1, 3])
    t = np.concatenate((a.t, b.t + a.duration))
    on = np.concatenate((a.on, b.on))
    both = LedSchedule(t, on, a.duration + b.duration)
    assert kinds(decode(both)) == ["Toggle", 2, "Toggle", "Toggle", 1, 3, "Toggle"]




def test_other_colours(decode, kinds) -> None:
    green = LedParams(color="green")
    events = decode(encode([1, 2], green), green, color=green.bgr)
    assert kinds(events) == ["Toggle", 1, 2, "Toggle"]
    # a red LED is invisible to a decoder looking for green
    assert decode(encode([1, 2]), green) == []


def test_led_moving_between_pulses(kinds) -> None:
    """An LED on a moving arm: drifting 40 px during the session is followed."""
    schedule = encode([2, 3])
    background = make_background((160, 120))
    decoder = LbcDecoder()
    events = []
    for index, t in enumerate(frame_times(schedule.duration, 30.0)):
        frame = background.copy()
        x = 60.0 + 40.0 * min(1.0, max(0.0, (t - 2.0) / 3.0))
        level = schedule.on_fraction(t - 1 / 60, t)[0]
        draw_led(frame, (x, 60.0), level, color=RED)
        events.extend(decoder.process(frame, t, index))
    events += decoder.finish()
    assert kinds(events) == ["Toggle", 2, 3, "Toggle"]
    assert events[-1].info["center"][0] > 90  # the lock followed the LED
