"""A session read back from a later cross: the opening cross hidden from the search (at 5 m
a passer-by behind the sender hides it), the closing cross found, the session read whole
from the buffered frames by a window following the tool backwards (``lookback.read_back``)."""

from __future__ import annotations

import math

import numpy as np
from vbc_mbc.params import MotionParams
from vbc_mbc.stages.config import StagedConfig
from vbc_mbc.stages.lookback import look_back, moves_before, read_back
from vbc_mbc.stages.pipeline import StagedDecoder
from vbc_mbc.stages.types import CrossCandidate

from vbc_core.lvu import SignalLost, Symbol, Toggle


def _closing_cross(clip):
    """The closing cross as the look-back re-measures it, from a candidate on the truth."""
    gt = clip.truth
    segs = clip.segments("tc_close")
    strokes = tuple((s["frame_start"], s["frame_end"]) for s in segs)
    centre = clip.tcp[strokes[0][1]]
    cand = CrossCandidate(centre=(float(centre[0]), float(centre[1])), d=float(gt.d_px),
                          strokes=strokes, size=3.0, index=strokes[-1][1])
    upto = [f for f in clip.grey if f[0] <= strokes[-1][1] + 3]
    lb = look_back(cand, upto, upto[0][2].shape)
    assert lb.cross is not None and len(lb.cross) == 7
    return lb, upto


def test_the_moves_before_a_cross_are_measured_backwards_oldest_first(session_clip):
    lb, upto = _closing_cross(session_clip)
    cfg = StagedConfig()
    moves = moves_before(lb.cross, upto, lb.window.box, lb.window.d, cfg, MotionParams(),
                         1.0 / 30.0)
    assert moves and all(a.frame_end <= b.frame_start
                         for a, b in zip(moves, moves[1:], strict=False))
    assert moves[-1].frame_end <= lb.cross[0].frame_start
    assert all(np.all(np.diff(s.times) > 0) for s in moves)
    # the opening cross's seven strokes are among them, where the sender drew them
    opening = session_clip.segments("tc_open")
    starts = [s.frame_start for s in moves]
    for seg in opening:
        assert min(abs(f - seg["frame_start"]) for f in starts) <= 3, (seg, starts)


def test_a_session_is_read_back_from_its_closing_cross(session_clip):
    lb, upto = _closing_cross(session_clip)
    back = read_back(lb.cross, upto, lb.window.box, lb.window.d)
    assert back is not None and back.closed
    truth = session_clip.segments("tc_open")
    assert len(back.cross) == 7
    for s, seg in zip(back.cross, truth, strict=True):
        assert abs(s.frame_start - seg["frame_start"]) <= 3
        assert abs(s.frame_end - seg["frame_end"]) <= 3
    assert back.after[-len(lb.cross):] == list(lb.cross)
    # switched off, or with no frames before the cross, nothing is read back
    off = StagedConfig.from_mapping({"lookback": {"read_back": 0.0}})
    assert read_back(lb.cross, upto, lb.window.box, lb.window.d, off) is None
    later = [f for f in upto if f[0] >= lb.cross[0].frame_start - 2]
    assert read_back(lb.cross, later, lb.window.box, lb.window.d) is None


def test_a_still_scene_before_a_cross_reads_back_nothing(session_clip):
    lb, upto = _closing_cross(session_clip)
    first = lb.cross[0].frame_start
    still = [(i, t, upto[0][2]) for i, t, _ in upto if i < first] + \
        [f for f in upto if f[0] >= first]
    assert read_back(lb.cross, still, lb.window.box, lb.window.d) is None


def test_the_decoder_reads_a_session_whose_opening_cross_the_search_missed(session_clip):
    """The search is kept off the sender (``exclude``) until its first symbol has ended,
    as a passer-by behind it hides its opening cross; the closing cross is found and the session
    before it is read back whole (before, the closing cross only opened a tentative session
    that no lead-in followed: nothing was read)."""
    gt = session_clip.truth
    cx, cy = gt.roi_centre_px
    r = 3.0 * gt.r_c_px
    box = (cx - r, cy - r, cx + r, cy + r)
    hidden = session_clip.segments("symbol")[0]["frame_end"]
    dec = StagedDecoder()
    events = []
    for i, t, f in session_clip.frames:
        events += dec.process(f, t, i, exclude=[box] if i <= hidden else [])
    events += dec.finish()
    opens = [e for e in events if isinstance(e, Toggle) and e.info.get("opens")]
    assert len(opens) == 1 and opens[0].info["d_source"] == "read back"
    assert math.dist(opens[0].info["roi_centre_px"], gt.roi_centre_px) < gt.r_c_px
    assert opens[0].frame <= session_clip.segments("tc_open")[-1]["frame_end"] + 3
    assert [e.lvu for e in events if isinstance(e, Symbol)] == gt.lvus
    assert not [e for e in events if isinstance(e, SignalLost)]
    assert dec.sessions_opened == 1 and not dec.locked
