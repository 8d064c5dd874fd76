"""The look-back: a candidate's cross re-measured from the buffer in a fresh window stage."""

from __future__ import annotations

import numpy as np
import pytest
from vbc_mbc.stages.config import StagedConfig
from vbc_mbc.stages.frames import FrameBuffer
from vbc_mbc.stages.lookback import look_back, look_back_start, split_tool_stroke
from vbc_mbc.stages.search import SearchStage
from vbc_mbc.stages.types import ToolStroke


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
