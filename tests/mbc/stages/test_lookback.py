"""The look-back: a candidate's cross re-measured from the buffer in a fresh window stage."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from vbc_mbc.params import MotionParams
from vbc_mbc.stages.calibration import calibrate_cross
from vbc_mbc.stages.config import StagedConfig
from vbc_mbc.stages.frames import FrameBuffer
from vbc_mbc.stages.lookback import (
    LookBack,
    end_offset_frames,
    find_cross,
    look_back,
    look_back_start,
    replay_params,
    split_tool_stroke,
)
from vbc_mbc.stages.search import SearchStage
from vbc_mbc.stages.synthetic import View, cross_candidate, session_strokes
from vbc_mbc.stages.types import ToolStroke
from vbc_mbc.stages.window import WindowStage


@pytest.fixture(scope="module")
def found(session_clip):
    buf = FrameBuffer(400)
    stage = SearchStage()
    for i, t, g in session_clip.grey:
        buf.push(i, t, g)
        cand = stage.update(g, t, i)
        if cand is not None:
            return cand, buf
    pytest.fail("the search proposed no cross")


def test_the_seven_cross_strokes_are_re_measured_at_full_resolution(session_clip, found):
    cand, buf = found
    lb = look_back(cand, buf.since(0), buf.shape)
    cross = lb.cross
    assert cross is not None and len(cross) == 7
    truth = session_clip.segments("tc_open")
    for s, m in zip(cross, truth, strict=True):
        assert abs(s.frame_start - m["frame_start"]) <= 2
        assert abs(s.frame_end - m["frame_end"]) <= 2
    d = session_clip.truth.d_px
    assert all(abs(s.chord / d - 1.0) < 0.15 for s in cross), [s.chord / d for s in cross]
    # the strokes' shape is the cross's, wherever the start point was put
    ends = np.array([s.points[-1] - cross[0].points[0] for s in cross]) / d
    want = np.array([(0, 1), (-1, 1), (0, 1), (0, 2), (0, 1), (1, 1), (0, 1)], float)
    assert np.abs(ends - want).max() < 0.15
    # it read the buffer from just before the cross to the newest frame
    first = look_back_start(cand, StagedConfig(), 1.0 / 30.0)
    assert lb.window.frames == sum(1 for i, _, _ in buf.since(first))
    assert first < cross[0].frame_start


def test_it_is_pure_the_same_frames_give_the_same_strokes(found):
    cand, buf = found
    before = [(i, g.copy()) for i, _, g in buf.since(0)]
    a = look_back(cand, buf.since(0), buf.shape)
    b = look_back(cand, buf.since(0), buf.shape)
    assert a.window is not b.window
    assert a.cross_at == b.cross_at
    assert [(s.frame_start, s.frame_end) for s in a.strokes] == \
        [(s.frame_start, s.frame_end) for s in b.strokes]
    assert all(np.array_equal(p.points, q.points) for p, q in zip(a.strokes, b.strokes,
                                                                  strict=True))
    assert all(i == j and np.array_equal(g, h)
               for (i, g), (j, _, h) in zip(before, buf.since(0), strict=True))


def test_no_cross_in_frames_without_one(found, session_clip):
    cand, _ = found
    still = [(i, i / 30.0, session_clip.grey[0][2]) for i in range(cand.frame_end + 5)]
    lb = look_back(cand, still, still[0][2].shape)
    assert lb.cross is None and lb.after == [] and lb.strokes == []


def _stroke(points):
    pts = np.asarray(points, float)
    n = len(pts)
    return ToolStroke(frame_start=10, frame_end=10 + n - 1, times=np.arange(n) / 30.0,
                      points=pts, measured=np.ones(n, bool))


def test_a_rounded_cross_corner_is_cut_in_two():
    right = [(x, 0.0) for x in np.linspace(0, 10, 8)]
    down = [(10.0, y) for y in np.linspace(0, 10, 8)[1:]]
    a, b = split_tool_stroke(_stroke(right + down))
    assert (a.frame_start, a.frame_end, b.frame_start, b.frame_end) == (10, 17, 17, 24)
    assert a.points[-1].tolist() == [10.0, 0.0] == b.points[0].tolist()
    straight = _stroke([(x, 0.0) for x in np.linspace(0, 10, 12)])
    assert split_tool_stroke(straight) == [straight]


# -- which moves are the cross: seven, or the last six (synthetic strokes) ---------------

def _session(distance: float = 3.0, seed: int = 5) -> list[ToolStroke]:
    cross, rest = session_strokes([2, 1], view=View(distance=distance), seed=seed)
    return cross + rest


def _spoiled(s: ToolStroke, by: tuple[float, float]) -> ToolStroke:
    """``s`` with its end moved by ``by`` px (as a window spoiled by a passer-by reads it)."""
    pts = s.points + np.linspace(0.0, 1.0, len(s.points))[:, None] * np.asarray(by)
    return dataclasses.replace(s, points=pts)


def _offset() -> int:
    return end_offset_frames(StagedConfig(), 1.0 / 30.0)


def test_a_whole_cross_is_found_with_all_seven_strokes():
    strokes = _session()
    cut, at, n = find_cross(strokes, cross_candidate(strokes), replay_params(StagedConfig()),
                            _offset())
    assert (at, n) == (0, 7)
    lb = LookBack(cut, at, WindowStage((0, 0, 64, 64), 6.0, (32.0, 32.0)), n)
    assert lb.cross == cut[:7] and lb.after == cut[7:]


@pytest.mark.parametrize("distance", [1.0, 3.0, 5.0])
def test_a_spoiled_first_stroke_leaves_the_cross_s_last_six(distance):
    """The first (down) stroke measured as (-12, 11) px off, as session 29 traced a dim clip
    at 3 m: the last six strokes are the cross, calibrate_cross takes them, and the moves
    after them (the lead-in first) go to the reader."""
    strokes = _session(distance)
    d = float(np.median([s.chord for s in strokes[:7]]))
    spoiled = [_spoiled(strokes[0], (-12.0 * d / 6.6, 11.0 * d / 6.6)), *strokes[1:]]
    cand = cross_candidate(strokes)
    cut, at, n = find_cross(spoiled, cand, replay_params(StagedConfig()), _offset())
    assert (at, n) == (1, 6)
    lb = LookBack(cut, at, WindowStage((0, 0, 64, 64), d, (32.0, 32.0)), n)
    assert lb.cross == spoiled[1:7] and lb.after == spoiled[7:]
    cal = calibrate_cross(lb.cross, MotionParams())
    assert cal is not None and cal.strokes == 6
    # the centre is where the whole cross's calibration puts it
    whole = calibrate_cross(strokes[:7], MotionParams())
    assert whole is not None
    assert np.hypot(*(np.subtract(cal.centre, whole.centre))) < 0.15 * d
    # a missed first stroke is the same
    cut, at, n = find_cross(strokes[1:], cand, replay_params(StagedConfig()), _offset())
    assert (at, n) == (0, 6)


def test_six_strokes_that_are_not_the_cross_s_last_six_are_no_cross():
    """Looser acceptance is only the first stroke: the six must run the cross's way, be of
    one length, and end where its template does."""
    strokes = _session()
    cand = cross_candidate(strokes)
    params = replay_params(StagedConfig())
    six = strokes[1:7]
    d = float(np.median([s.chord for s in six]))
    # one of them turned through a right angle (a passer-by's piece in its place)
    rel = six[3].points - six[3].points[0]
    turned = [*six[:3], dataclasses.replace(six[3], points=six[3].points[0] + rel[:, ::-1]),
              *six[4:]]
    # one of them twice as long
    long = [*six[:2], _spoiled(six[2], tuple(six[2].points[-1] - six[2].points[0])),
            *six[3:]]
    # one of them ending a stroke's length off the template's tip
    off_tip = [*six[:4], _spoiled(six[4], (0.0, d)), *six[5:]]
    for bad in (turned, long, off_tip, six[1:], list(reversed(six))):
        assert find_cross(bad + strokes[7:], cand, params, _offset())[1] is None


def test_a_probe_s_measurement_is_continued_not_measured_again():
    """A candidate that carries its probe's window stage and moves: the look-back hands on
    that stage (fed no frame twice) with the cross among its moves; one whose moves hold
    no cross is measured afresh."""
    strokes = _session()
    cand = cross_candidate(strokes)
    stage = WindowStage((0, 0, 64, 64), cand.d, (32.0, 32.0))
    lb = look_back(dataclasses.replace(cand, measured=(stage, strokes)), [], (480, 640))
    assert lb.window is stage and lb.window.frames == 0
    assert (lb.cross_at, lb.cross_len) == (0, 7) and lb.after == strokes[7:]
    # the session's window takes a sender's speed again, not the probe's tighter cap
    assert stage.cfg.max_speed == StagedConfig().window.max_speed
    other = look_back(dataclasses.replace(cand, measured=(stage, strokes[7:])), [], (480, 640))
    assert other.window is not stage and other.cross is None
