"""The window stage against the simulator's ground truth: the tool point, its moves."""

from __future__ import annotations

import numpy as np
from vbc_mbc.params import MotionParams
from vbc_mbc.stages.config import WindowConfig
from vbc_mbc.stages.window import WindowStage, run_window, window_box

MOVES = ("tc_open", "lead_in", "symbol", "lead_out", "tc_close")


def _run(clip, **config):
    gt = clip.truth
    cfg = WindowConfig(**config)
    box = window_box(tuple(gt.roi_centre_px), gt.d_px, 4.0, (gt.height, gt.width), cfg,
                     MotionParams())
    stage = WindowStage(box, gt.d_px, tuple(clip.tcp[0]), cfg)
    return stage, run_window(stage, clip.grey) + stage.flush()


def test_every_move_is_one_stroke_cut_at_its_rests(session_clip):
    _, strokes = _run(session_clip)
    moves = [s for s in session_clip.truth.segments if s["kind"] in MOVES]
    assert len(strokes) == len(moves)
    for s, m in zip(strokes, moves, strict=True):
        # the stroke runs from the rest before the move to its end, give or take the
        # frames the tool is too slow to tell from still
        assert abs(s.frame_start - m["frame_start"]) <= 2, (s.frame_start, m)
        assert abs(s.frame_end - m["frame_end"]) <= 2, (s.frame_end, m)
        assert s.end == "rest"


def test_the_tool_point_is_sub_pixel(session_clip):
    _, strokes = _run(session_clip)
    tcp = session_clip.tcp
    err = np.concatenate([np.hypot(*(s.points - tcp[s.frame_start:s.frame_end + 1]).T)
                          for s in strokes])
    assert err.mean() < 1.0 and err.max() < 2.0, (err.mean(), err.max())
    cross = strokes[:7]
    d = session_clip.truth.d_px
    assert all(abs(s.chord / d - 1.0) < 0.1 for s in cross), [s.chord for s in cross]


def test_the_dense_flow_is_a_second_measurement_of_each_move(session_clip):
    _, strokes = _run(session_clip, flow_always=True)
    for s in strokes:
        assert np.isfinite(s.flow_length)
        assert abs(s.flow_length / s.path_length - 1.0) < 0.35, (s.flow_length, s.path_length)
    _, cheaper = _run(session_clip)  # the flow only where the corners fail: the same moves
    assert [s.frame_end for s in cheaper] == [s.frame_end for s in strokes]


def test_dense_flow_alone_still_follows_the_tool(session_clip):
    _, strokes = _run(session_clip, corners=False)
    moves = [s for s in session_clip.truth.segments if s["kind"] in MOVES]
    assert len(strokes) == len(moves)
    d = session_clip.truth.d_px  # coarser than the corners (a working scale of ~10 px)
    assert all(abs(s.chord / d - 1.0) < 0.4 for s in strokes[:7]), [s.chord for s in strokes]


def test_a_still_window_cuts_no_stroke(session_clip):
    gt = session_clip.truth
    stage = WindowStage((0, 0, 60, 60), gt.d_px, (30.0, 30.0))  # a corner with no sender
    assert run_window(stage, session_clip.grey[:120]) + stage.flush() == []


def test_a_frame_already_measured_is_not_measured_again(session_clip):
    """A look-back runs the window up to the newest frame and the coordinator then feeds
    that frame live: the second look is ignored (it would be a frame of no motion inside
    a move, and a second row for one frame)."""
    stage, strokes = _run(session_clip)
    gt = session_clip.truth
    cfg = WindowConfig()
    box = window_box(tuple(gt.roi_centre_px), gt.d_px, 4.0, (gt.height, gt.width), cfg,
                     MotionParams())
    twice = WindowStage(box, gt.d_px, tuple(session_clip.tcp[0]), cfg)
    again = []
    for i, t, g in session_clip.grey:
        again += twice.update(twice.crop(g), t, i)
        if i % 5 == 0:
            assert twice.update(twice.crop(g), t, i) == []
    again += twice.flush()
    assert twice.frames == stage.frames == len(session_clip.grey)
    assert [(s.frame_start, s.frame_end) for s in again] == \
        [(s.frame_start, s.frame_end) for s in strokes]
    for s, r in zip(again, strokes, strict=True):
        assert len(s.times) == s.frame_end - s.frame_start + 1
        np.testing.assert_allclose(s.points, r.points)
