"""The LED renderer used by the closed-loop tests (and reusable by the camera simulator)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from vbc_lbc.encoder import encode
from vbc_lbc.render import Distractor, RenderError, draw_led, frame_times, render_clip


def test_draw_led_saturated_core_coloured_bloom() -> None:
    frame = np.full((40, 40, 3), 60, np.uint8)
    draw_led(frame, (20.0, 20.0), 1.0, color=(30, 30, 255), radius=3.0, bloom=1.5)
    assert (frame[20, 20] == 255).all()  # the core clips to white
    hsv = cv2.cvtColor(frame, cv2.COLOR_BGR2HSV)
    ring = hsv[20, 26]  # in the bloom, outside the core
    assert (ring[0] <= 12 or ring[0] >= 168) and ring[1] > 90  # red and saturated
    assert (frame[0, 0] == 60).all()  # far away: untouched
    half = np.full((40, 40, 3), 60, np.uint8)
    draw_led(half, (20.0, 20.0), 0.5, color=(30, 30, 255))
    assert half[20, 26, 2] < frame[20, 26, 2]  # half an exposure lit: dimmer bloom
    edge = np.zeros((10, 10, 3), np.uint8)
    draw_led(edge, (-3.0, 5.0), 1.0)  # partly outside the frame: clipped, no error
    draw_led(edge, (100.0, 100.0), 1.0)


def test_frame_times_drops_jitter_and_wobble() -> None:
    regular = frame_times(2.0, 30.0)
    assert len(regular) == 60 and np.allclose(np.diff(regular), 1 / 30)
    rng = np.random.default_rng(0)
    dropped = frame_times(10.0, 30.0, drop_prob=0.2, rng=rng)
    assert 200 < len(dropped) < 280 and np.all(np.diff(dropped) > 0)
    wobbly = np.diff(frame_times(6.0, 30.0, fps_wobble=0.3))
    assert wobbly.min() < 0.8 / 30 and wobbly.max() > 1.2 / 30
    jittery = frame_times(2.0, 30.0, jitter=0.01, rng=rng)
    assert np.all(np.diff(jittery) > 0)
    with pytest.raises(RenderError):
        frame_times(1.0, 0.0)


def test_clip_follows_the_schedule_and_is_reproducible() -> None:
    schedule = encode([1])
    opts = {"size": (64, 48), "led_center": (32.0, 24.0), "noise": 3.0, "seed": 5,
            "distractors": [Distractor((5.0, 5.0), period=0.5)]}
    lit = {}
    first = []
    for index, t, frame in render_clip(schedule, **opts):
        lit[index] = (t, int(frame[24, 32].min()))
        first.append(frame.copy())
    second = [frame.copy() for _, _, frame in render_clip(schedule, **opts)]
    assert all((a == b).all() for a, b in zip(first, second, strict=True))
    for t, value in lit.values():
        on = schedule.on_fraction(t - 0.5 / 30 - 0.5, t - 0.5)[0]
        if on == 1.0:
            assert value == 255
        elif on == 0.0:
            assert value < 200
