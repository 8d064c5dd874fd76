"""The LBC decoder's edge cases: signal loss, soft information, the locked window, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from vbc_lbc.decoder import LbcDecodeError, LbcDecoder
from vbc_lbc.encoder import LedSchedule, encode
from vbc_lbc.params import LedParams
from vbc_lbc.render import frame_times, render_clip

from vbc_core.lvu import SignalLost, Toggle


def test_led_vanishing_mid_session_is_signal_lost(decode, kinds) -> None:
    full = encode([2, 1, 3])
    cut = full.t[full.on == 1][4] + 0.15  # just after the second symbol's pulse
    keep = full.t < cut
    truncated = LedSchedule(full.t[keep], full.on[keep], float(cut))
    events = decode(truncated, pad=1.5)
    assert kinds(events)[:3] == ["Toggle", 2, 1]
    assert isinstance(events[-1], SignalLost) and "dark" in events[-1].reason


def test_camera_dropout_is_signal_lost(decode, kinds) -> None:
    schedule = encode([2, 1, 3])
    times = frame_times(schedule.duration + 1.0, 30.0)
    hole = (times > 3.0) & (times < 4.5)  # the session opened at about 2.5 s
    events = decode(schedule, times=times[~hole])
    lost = [e for e in events if isinstance(e, SignalLost)]
    assert lost and "no frames" in lost[0].reason
    assert kinds(events)[0] == "Toggle"


def _hand_schedule(widths: list[tuple[int, float]]) -> LedSchedule:
    edges = np.concatenate(([0.0], np.cumsum([w for _, w in widths])))
    return LedSchedule(edges[:-1], np.array([v for v, _ in widths]), float(edges[-1]))


def _session_with(burst: list[tuple[int, float]]) -> LedSchedule:
    tc = [(1, 0.6), (0, 0.1), (1, 0.6), (0, 0.4)]
    return _hand_schedule([(0, 0.4), *tc, *burst, (0, 0.4), *tc])


def test_ambiguous_timing_gets_low_confidence(decode, kinds) -> None:
    clean = decode(_session_with([(1, 0.1), (0, 0.1), (1, 0.1)]), exposure=0.004)
    gap = decode(_session_with([(1, 0.1), (0, 0.22), (1, 0.1)]), exposure=0.004)
    merged = decode(_session_with([(1, 0.28)]), exposure=0.004)
    assert kinds(clean) == kinds(gap) == ["Toggle", 2, "Toggle"]
    assert clean[1].confidence == 1.0
    assert gap[1].confidence < 0.6
    assert gap[1].raw > 2.3  # the long gap stretched the burst: more than 2 LVU of time
    assert kinds(merged)[1] == 2 and merged[1].confidence <= 0.3
    assert merged[1].alternatives()[0] == 1


def test_only_a_window_is_processed_once_locked(kinds) -> None:
    decoder = LbcDecoder()
    shapes: list[tuple[int, int]] = []
    real = decoder._detect

    def spy(img, *args):
        shapes.append(img.shape[:2])
        return real(img, *args)

    decoder._detect = spy  # type: ignore[method-assign]
    events: list = []
    calls: list[int] = []  # events emitted before each detect call
    clip = render_clip(encode([1, 1]), size=(200, 150), led_center=(100.0, 75.0), noise=2.0)
    for index, t, frame in clip:
        calls.append(len(events))
        events.extend(decoder.process(frame, t, index))
    assert kinds(events) == ["Toggle", 1, 1, "Toggle"]
    half = events[0].info["window"]
    inside = [shape for shape, n in zip(shapes, calls, strict=True) if 1 <= n < 4]
    outside = [shape for shape, n in zip(shapes, calls, strict=True) if n == 0 or n == 4]
    assert inside and all(h <= 2 * half + 1 and w <= 2 * half + 1 for h, w in inside)
    assert outside and all(shape == (150, 200) for shape in outside)


def test_bad_input_raises() -> None:
    decoder = LbcDecoder()
    with pytest.raises(LbcDecodeError):
        decoder.process(np.zeros((10, 10), np.uint8), 0.0, 0)
    with pytest.raises(LbcDecodeError):
        decoder.process(np.zeros((10, 10, 3), np.float32), 0.0, 0)
    decoder.process(np.zeros((10, 10, 3), np.uint8), 1.0, 0)
    with pytest.raises(LbcDecodeError, match="increase"):
        decoder.process(np.zeros((10, 10, 3), np.uint8), 1.0, 1)
    with pytest.raises(LbcDecodeError):
        LbcDecoder(LedParams(), pulse=0.2)


def test_end_of_stream_inside_a_session(decode, kinds) -> None:
    full = encode([2, 1])
    cut = full.t[full.on == 1][3] + 0.3
    keep = full.t < cut
    events = decode(LedSchedule(full.t[keep], full.on[keep], float(cut)), pad=0.1)
    assert kinds(events)[0] == "Toggle"
    assert isinstance(events[-1], SignalLost) and "ended" in events[-1].reason
    assert not any(isinstance(e, Toggle) for e in events[1:])
