"""Painted pixels (``invalid``) and other senders' windows (``exclude``) in the staged
decoder, against the simulator's ground truth."""

from __future__ import annotations

import math

import numpy as np
import pytest
from vbc_mbc.inputs import DecoderInputError
from vbc_mbc.params import MotionParams
from vbc_mbc.stages.config import WindowConfig
from vbc_mbc.stages.painted import PaintedPixels
from vbc_mbc.stages.pipeline import StagedDecoder
from vbc_mbc.stages.window import WindowStage, run_window, window_box

from vbc_core.lvu import Symbol, Toggle

MOVES = ("tc_open", "lead_in", "symbol", "lead_out", "tc_close")


def _painted(clip, offset: tuple[int, int], half: int = 6):
    """The clip's grey frames with a blinking patch (4 frames on, 4 off) painted the way the
    hybrid decoder paints an LED: while lit, its pixels hold what they showed when it lit.
    The patch sits ``offset`` px from the tool. Returns the frames and their masks."""
    frames, masks, held = [], {}, None
    for i, t, g in clip.grey:
        x, y = (int(round(v)) for v in clip.tcp[i])
        x, y = x + offset[0], y + offset[1]
        box = (slice(max(0, y - half), y + half + 1), slice(max(0, x - half), x + half + 1))
        if (i // 4) % 2:
            held = g.copy() if held is None else held
            g = g.copy()
            g[box] = held[box]
            masks[i] = np.zeros_like(g)
            masks[i][box] = 255
        else:
            held = None
        frames.append((i, t, g))
    return frames, masks


def _window(clip, frames, masks=None):
    gt = clip.truth
    cfg = WindowConfig()
    box = window_box(tuple(gt.roi_centre_px), gt.d_px, 4.0, (gt.height, gt.width), cfg,
                     MotionParams())
    stage = WindowStage(box, gt.d_px, tuple(clip.tcp[0]), cfg)
    painted = None
    if masks is not None:
        painted = PaintedPixels(1)
        for i, m in masks.items():
            painted.note(i, m, m.shape)
    return run_window(stage, frames, painted) + stage.flush()


def test_a_painted_led_on_the_tool_is_no_motion_where_it_steps(session_clip):
    frames, masks = _painted(session_clip, (0, 0))
    moves = [s for s in session_clip.truth.segments if s["kind"] in MOVES]
    d = session_clip.truth.d_px
    told = _window(session_clip, frames, masks)
    assert len(told) == len(moves)
    # (a step's frame is bridged: its motion is lost, a stroke may come out short)
    assert all(abs(s.chord / d - 1.0) < 0.2 for s in told[:7]), [s.chord for s in told[:7]]
    # the steps where the painting begins or ends are not seen (bridged), not read as still
    assert not all(s.measured.all() for s in told)
    # not told, the held patch drags the corners: the cross's moves come out wrong
    blind = _window(session_clip, frames)
    assert len(blind) != len(moves) or not all(abs(s.chord / d - 1.0) < 0.2
                                               for s in blind[:7])


def test_painting_away_from_the_tool_changes_nothing(session_clip):
    frames, masks = _painted(session_clip, (40, 40))
    clean = _window(session_clip, session_clip.grey)
    told = _window(session_clip, frames, masks)
    assert [(s.frame_start, s.frame_end) for s in told] == \
        [(s.frame_start, s.frame_end) for s in clean]
    for a, b in zip(told, clean, strict=True):
        np.testing.assert_allclose(a.points, b.points, atol=1e-9)


def test_the_decoder_reads_a_session_painted_over_when_told(session_clip):
    frames, masks = _painted(session_clip, (0, 0))
    dec = StagedDecoder()
    events = []
    for i, t, g in frames:
        events += dec.process(g, t, i, invalid=masks.get(i))
    events += dec.finish()
    assert [e.lvu for e in events if isinstance(e, Symbol)] == session_clip.truth.lvus


def test_an_invalid_mask_must_match_the_frame(session_clip):
    dec = StagedDecoder()
    _, _, g = session_clip.grey[0]
    dec.process(g, 0.0, 0)
    with pytest.raises(DecoderInputError, match="invalid mask"):
        dec.process(g, 1 / 30, 1, invalid=np.zeros((10, 10), np.uint8))
    assert dec.process(g, 2 / 30, 2, invalid=np.zeros(g.shape, bool)) == []


def _opens(clip, exclude):
    """The sessions opened over the clip's frames up to its first symbol's end (the
    session opens after the cross)."""
    last = clip.segments("symbol")[0]["frame_end"]
    dec = StagedDecoder()
    events = []
    for i, t, f in clip.frames[:last + 1]:
        events += dec.process(f, t, i, exclude=exclude)
    return [e for e in events if isinstance(e, Toggle) and e.info.get("opens")], events


def test_a_sender_in_an_excluded_window_is_not_looked_for(session_clip):
    gt = session_clip.truth
    cx, cy = gt.roi_centre_px
    r = 3.0 * gt.r_c_px  # the window and the arm around it (as the coordinator grows it)
    box = (cx - r, cy - r, cx + r, cy + r)
    opens, events = _opens(session_clip, [box])
    # nothing is opened centred in the box: the sender is not read. A cross its arm draws
    # beside the box may open (its window overlapping the box): whose it is, is the
    # coordinator's to judge, which knows both crosses (tests/mbc/test_senders_tentative.py)
    assert not [e for e in opens if box[0] <= e.info["roi_centre_px"][0] < box[2]
                and box[1] <= e.info["roi_centre_px"][1] < box[3]]
    for e in opens:
        x0, y0, x1, y1 = e.info["window_px"]
        assert x0 < box[2] and box[0] < x1 and y0 < box[3] and box[1] < y1
    # a box elsewhere in the frame changes nothing: the session opens on the sender
    opens, events = _opens(session_clip, [(0, 0, 20, 20)])
    assert len(opens) == 1
    assert math.dist(opens[0].info["roi_centre_px"], gt.roi_centre_px) < gt.r_c_px
