"""The staged decoder's stroke reader and calibration on synthetic strokes of real sessions.

The strokes come from the real encoder and sender timing (``vbc_mbc.stages.synthetic``): a
pinhole camera at 1-5 m, azimuth up to 40 deg, elevation up to 20 deg, a small roll, pixel
noise, speed scaled 0.6-1.25x, re-timed controllers, servo lag, blended reversals and extra
rests inside arcs. Everything goes through the public ``calibrate_cross`` / ``StrokeReader``.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from vbc_mbc.params import MotionParams
from vbc_mbc.stages.calibration import CalibrationConfig, calibrate_cross
from vbc_mbc.stages.reader import ReaderConfig, ReaderConfigError, StrokeReader
from vbc_mbc.stages.synthetic import (
    Sender,
    View,
    opening_cross,
    session_path,
    session_strokes,
    strokes_of,
)
from vbc_mbc.stages.types import ToolStroke
from vbc_mbc.timing import SenderTiming

from vbc_core.lvu import Gap, Symbol, Toggle
from vbc_core.params import ParamError, ranges_of

P = MotionParams()


def read(lvus, sender=None, view=None, seed=0, occlude=()):
    cross, rest = session_strokes(lvus, sender, view, seed, occlude)
    cal = calibrate_cross(cross, P)
    assert cal is not None
    reader = StrokeReader(cal, P)
    events = []
    for s in rest:
        events += reader.update(s)
    events += reader.finish()
    return reader, events


def symbols(events):
    return [e.lvu for e in events if isinstance(e, Symbol)]


def test_nominal_session_reads_exactly_and_closes():
    reader, events = read([3, 1, 4, 2])
    assert symbols(events) == [3, 1, 4, 2]
    assert reader.closed
    assert isinstance(events[-1], Toggle)
    assert not any(isinstance(e, Gap) for e in events)
    assert all(e.confidence > 0.9 for e in events if isinstance(e, Symbol))


def test_calibration_recovers_the_rotated_plane():
    view = View(distance=3.0, azimuth_deg=40, elevation_deg=20, roll_deg=5)
    cross, _ = session_strokes([2], view=view, seed=3)
    cal = calibrate_cross(cross, P)
    assert cal is not None
    # The plane's x axis is foreshortened by cos(40 deg) against its y axis.
    nx, ny = np.hypot(*cal.axes[:, 0]), np.hypot(*cal.axes[:, 1])
    assert nx / ny == pytest.approx(math.cos(math.radians(40)) / math.cos(math.radians(20)),
                                    rel=0.12)
    assert cal.centre == pytest.approx(view.at, abs=1.0)
    assert 0.85 < cal.clock.pace < 1.2


def test_strokes_that_are_no_cross_are_refused():
    _, rest = session_strokes([3, 1, 4, 2, 2, 5, 1], seed=1)
    why: list[str] = []
    assert calibrate_cross(rest[1:8], P, why=why) is None
    assert why


@pytest.mark.parametrize("sender", [
    Sender(SenderTiming(0.6, True, 3), lag=0.2),
    Sender(SenderTiming(1.25, True, 4), lag=0.15, blend=True, rest_in=(1,)),
    Sender(SenderTiming(1.0), blend=True, rest_in=(0, 2)),
], ids=["slow-retimed-lag", "fast-blended-lag-rest", "blended-rests"])
def test_timing_variants_read_exactly(sender):
    lvus = [3, 1, 4, 2, 8, 1, 5]
    view = View(distance=5.0, azimuth_deg=40, elevation_deg=20, roll_deg=5, noise_px=0.3)
    reader, events = read(lvus, sender, view, seed=1)
    assert symbols(events) == lvus
    assert reader.closed


def test_out_of_range_pace_is_a_gap_never_a_symbol():
    reader, events = read([3, 1, 4], Sender(SenderTiming(4.0)))
    assert not symbols(events)
    gaps = [e for e in events if isinstance(e, Gap)]
    assert gaps and "too fast" in gaps[0].reason
    assert reader.refused == "too fast"


def test_reader_config_is_validated():
    with pytest.raises(ReaderConfigError):
        ReaderConfig(reversal_lvu=5.0)
    with pytest.raises(ReaderConfigError):
        ReaderConfig(circle_lo=0.9, extreme_lo=0.8)


# derandomized, as the project's other decode round trips: CI draws the same examples on every
# run. A random draw found a cross the calibration refused: the lag had rounded a corner without
# a rest, and the first seven strokes were no cross (docs/decoder-staged.md, session 34).
@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@example(lvus=[1], scale=1.2421875, retime=True, seed=1103, distance=1.0, azimuth=0.0,
         elevation=0.0, roll=0.0, lag=0.2, blend=False)
@given(lvus=st.lists(st.integers(1, 9), min_size=1, max_size=5),
       scale=st.floats(0.6, 1.25), retime=st.booleans(), seed=st.integers(0, 10_000),
       distance=st.floats(1.0, 5.0), azimuth=st.floats(-40, 40), elevation=st.floats(-20, 20),
       roll=st.floats(-5, 5), lag=st.sampled_from([0.0, 0.1, 0.2]), blend=st.booleans())
def test_property_exact_symbols(lvus, scale, retime, seed, distance, azimuth, elevation, roll,
                                lag, blend):
    # A servo that lags belongs to a controller that rests at its corners (re-timed) here:
    # with the protocol's 0.12 s dwell alone the lag joins the cross's strokes at its
    # corners, which at 5 m the look-back cannot always cut apart (the test below).
    sender = Sender(SenderTiming(scale, retime or lag > 0, seed), lag=lag, blend=blend)
    view = View(distance, azimuth, elevation, roll, noise_px=0.2)
    reader, events = read(lvus, sender, view, seed)
    got = [e for e in events if isinstance(e, Symbol | Gap)]
    # Never a wrong symbol: every Symbol read is the one sent, in order, Gaps aside.
    if not any(isinstance(e, Gap) for e in got):
        assert symbols(events) == lvus
    else:
        assert set(symbols(events)) <= set(lvus)
    assert reader.closed


# Swept by examples/timing_sweep.py (docs/decoder-staged.md, session 34): the protocol's dwell
# alone and a servo lag of 0.15-0.2 s round the cross's right-angle corners without a rest, so
# two of its strokes come as one; the calibration once got the first seven strokes, the lead-in
# among them, and refused them. Cut at the corners (or, at 5 m, where a corner of a few px does
# not cut, handed over as a mended cross) as the pipeline's look-back does, they read exactly.
@pytest.mark.parametrize("scale, lag, blend, distance, noise, angles, seed, lvus", [
    (0.8, 0.2, False, 1.0, 0.2, (37.2, -13.5, -2.4), 7126, [7, 5, 7, 5, 2]),
    (1.25, 0.2, True, 1.0, 0.2, (37.5, -8.6, 3.8), 7345, [3, 5, 3, 5, 3]),
    (1.0, 0.15, True, 1.0, 0.2, (31.6, 13.0, 3.8), 7183, [9, 8]),
    (1.0, 0.15, False, 5.0, 0.2, (-27.4, -0.1, 3.2), 7181, [5]),
    (1.1, 0.2, False, 5.0, 0.4, (17.6, 14.0, 1.2), 7272, [2, 8, 1, 5]),
], ids=["1m-0.8x", "1m-1.25x-blend", "1m-1.0x-blend", "5m-mended", "5m-1.1x-noisy"])
def test_a_cross_whose_corners_the_lag_rounded_reads_exactly(scale, lag, blend, distance, noise,
                                                             angles, seed, lvus):
    path = session_path(lvus, Sender(SenderTiming(scale), lag=lag, blend=blend))
    strokes = strokes_of(path, View(distance, *angles, noise_px=noise), seed)
    t_cross = max(s.t1 for s in path.segments if s.kind == "tc_open")
    assert sum(1 for s in strokes if s.t_start < t_cross) < 7  # corners rounded without a rest
    assert calibrate_cross(strokes[:7], P) is None  # the first seven are no cross
    cross, rest = opening_cross(strokes, path)
    cal = calibrate_cross(cross, P)
    assert cal is not None
    reader = StrokeReader(cal, P)
    events = [e for s in rest for e in reader.update(s)] + reader.finish()
    assert symbols(events) == lvus
    assert not any(isinstance(e, Gap) for e in events)
    assert reader.closed


def _subsequence(read, sent):
    it = iter(sent)
    return all(any(k == s for s in it) for k in read)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
# Found by this test: an occlusion over the cross's strokes 5-6 bent the calibration (read
# [1, 2] for [1, 3]); one over a whole arc once left a symbol missing without a Gap.
@example(lvus=[1, 3], seed=0, start=0.0, length=1.0, distance=1.0, scale=1.0)
@example(lvus=[1, 5, 1], seed=0, start=0.0, length=1.0, distance=3.0, scale=1.140625)
@given(lvus=st.lists(st.integers(1, 8), min_size=2, max_size=5), seed=st.integers(0, 10_000),
       start=st.floats(0.0, 1.0), length=st.floats(0.1, 1.2), distance=st.floats(1.0, 5.0),
       scale=st.floats(0.6, 1.25))
def test_property_occlusion_is_a_gap_never_a_wrong_symbol(lvus, seed, start, length, distance,
                                                          scale):
    sender = Sender(SenderTiming(scale, True, seed))
    path = session_path(lvus, sender)
    # An occlusion somewhere in the symbols (the cross and the lead-in take ~4.3 s / scale).
    t0 = 4.5 / scale + start * max(path.duration - 9.0 / scale, 0.1)
    strokes = strokes_of(path, View(distance, 20.0, 10.0, noise_px=0.2), seed,
                         occlude=[(t0, t0 + length)])
    cal = calibrate_cross(strokes[:7], P)
    if cal is None:  # the cross was hidden: no session, nothing read
        return
    reader = StrokeReader(cal, P)
    events = [e for s in strokes[7:] for e in reader.update(s)] + reader.finish()
    read = symbols(events)
    assert _subsequence(read, lvus)
    if read != lvus:
        assert any(isinstance(e, Gap) for e in events)


def test_a_sender_too_slow_is_refused_with_a_gap():
    # Strokes cut at a very low rest speed keep their whole duration: the pace is measured.
    strokes = strokes_of(session_path([3, 1, 4, 2], Sender(SenderTiming(0.15))), View(2.0), 1,
                         rest_speed=0.002)
    cal = calibrate_cross(strokes[:7], P)
    assert cal is not None and cal.clock.pace < 0.25
    reader = StrokeReader(cal, P)
    events = [e for s in strokes[7:] for e in reader.update(s)]
    assert not symbols(events)
    assert reader.refused == "too slow"
    assert "too slow" in next(e for e in events if isinstance(e, Gap)).reason
    assert reader.closed  # the session still ends where the sender ends it


def test_an_empty_session_closes_with_no_symbol():
    reader, events = read([])
    assert reader.closed and events and isinstance(events[-1], Toggle)
    assert not symbols(events) and not any(isinstance(e, Gap) for e in events)


def test_a_stream_cut_inside_an_arc_is_a_gap_and_reset_starts_over():
    cross, rest = session_strokes([3, 4, 2], seed=2)
    cal = calibrate_cross(cross, P)
    reader = StrokeReader(cal, P)
    # The stream ends in the middle of the 4: the 3 is confirmed by its reversal, the 4 not.
    arc, n = rest[2], len(rest[2].times) // 2
    half = ToolStroke(arc.frame_start, arc.frame_start + n - 1, arc.times[:n], arc.points[:n],
                      arc.measured[:n], end="flush")
    events = [e for s in rest[:2] + [half] for e in reader.update(s)] + reader.finish()
    assert symbols(events) == [3]
    assert isinstance(events[-1], Gap) and "inside an arc" in events[-1].reason
    reader.reset()
    events = [e for s in rest for e in reader.update(s)] + reader.finish()
    assert symbols(events) == [3, 4, 2] and reader.closed


def test_a_stroke_lost_and_found_elsewhere_is_a_gap():
    cross, rest = session_strokes([3, 1, 4, 2], seed=4)
    cal = calibrate_cross(cross, P)
    reader = StrokeReader(cal, P)
    # The 1 and the 4 vanish: the window lost the tool after the 3 and found it again later.
    lost = [replace(rest[1], end="lost")] + rest[4:]
    events = [e for s in rest[:1] + lost for e in reader.update(s)] + reader.finish()
    assert _subsequence(symbols(events), [3, 1, 4, 2])
    assert any(isinstance(e, Gap) for e in events)


def test_the_cross_without_its_first_stroke_calibrates_alike():
    cross, _ = session_strokes([2], view=View(2.0, 30.0, 10.0), seed=5)
    whole, last6 = calibrate_cross(cross, P), calibrate_cross(cross[1:], P)
    assert whole is not None and last6 is not None and last6.strokes == 6
    assert last6.centre == pytest.approx(whole.centre, abs=0.5)
    assert np.allclose(last6.axes, whole.axes, rtol=0.05, atol=5.0)


@pytest.mark.parametrize("cls", [ReaderConfig, CalibrationConfig])
def test_every_declared_range_is_accepted_at_its_ends_and_refused_beyond(cls):
    for name, rng in ranges_of(cls).items():
        if rng.kind not in (int, float):
            continue
        for end in (rng.lo, rng.hi):
            try:
                cls.from_mapping({name: end})
            except ParamError as exc:  # only the reader's cross-field rule may object
                assert exc.key == "circle_lo"
        with pytest.raises(ParamError) as info:
            cls.from_mapping({name: rng.hi * 2 + 1})
        assert info.value.key == name


def test_reader_config_reads_a_nested_calibration_table():
    cfg = ReaderConfig.from_mapping({"reversal_lvu": 0.4, "calibration": {"min_ends": 12}})
    assert cfg.reversal_lvu == 0.4 and cfg.calibration.min_ends == 12
    with pytest.raises(ParamError, match="bogus"):
        ReaderConfig.from_mapping({"calibration": {"bogus": 1}})


def _lead_in_short(rest, cal, seen=0.42, drop=0):
    """The strokes after the cross as a window reports them when it missed part of the
    lead-in (a passer-by in front of the tool: its frames read as still): the lead-in ends
    ``seen`` r_c out on the plane's +x axis; the ``drop`` strokes after it are not reported
    at all, and the next one starts where the lead-in ended (every point shifted alike)."""
    lead = rest[0]
    end = cal.to_px(np.array([[seen * cal.r_c, 0.0]]))[0]
    frac = (lead.points - lead.points[0]) / (lead.points[-1] - lead.points[0] + 1e-12)
    short = replace(lead, points=lead.points[0] + frac * (end - lead.points[0]))
    shift = end - rest[1 + drop].points[0]
    return [short] + [replace(s, points=s.points + shift) for s in rest[1 + drop:]]


@pytest.mark.parametrize("view", [View(3.0, 20.0, 5.0), View(1.0), View(5.0, -30.0, 10.0)])
def test_a_lead_in_seen_short_is_re_anchored_by_the_first_arc(view):
    # Traced on dev 10000:k18 (3 m): the window integrated 0.42 r_c of the lead-in, read the
    # first arc from 88 deg (a Gap) and the rest shifted.
    lvus = [3, 1, 2, 4]
    cross, rest = session_strokes(lvus, Sender(SenderTiming(0.88)), view, seed=5)
    cal = calibrate_cross(cross, P)
    assert cal is not None
    reader = StrokeReader(cal, P)
    events = [e for s in _lead_in_short(rest, cal) for e in reader.update(s)] + reader.finish()
    assert symbols(events) == lvus
    assert not any(isinstance(e, Gap) for e in events)
    assert reader.closed


def test_an_arc_after_lost_arcs_is_not_taken_for_the_first():
    # The lead-in seen short and the first two arcs not reported at all: the third leaves
    # the lead-in's end of the plane along +y, as a first arc does (1 ccw then 1 cw came
    # back), but later than the first arc is due, so it re-anchors nothing: a Gap comes
    # before anything read (the parser reads nothing after a Gap).
    lvus = [1, 1, 2, 3]
    cross, rest = session_strokes(lvus, view=View(3.0), seed=5)
    cal = calibrate_cross(cross, P)
    reader = StrokeReader(cal, P)
    events = [e for s in _lead_in_short(rest, cal, drop=2) for e in reader.update(s)]
    events += reader.finish()
    assert events and isinstance(events[0], Gap)
    # What the timing guards: allowed 2 s, the third arc is taken for the first and read
    # as the message's start.
    loose = StrokeReader(cal, P, ReaderConfig(first_arc_slack=2.0))
    events = [e for s in _lead_in_short(rest, cal, drop=2) for e in loose.update(s)]
    assert isinstance(events[0], Symbol) and symbols(events)[:2] == [2, 3]
