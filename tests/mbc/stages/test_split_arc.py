"""The stroke reader on an arc cut in two by an occluder (synthetic strokes of real sessions).

The sender reverses at every symbol, so two pieces running the same way round the circle are
one arc: joined when the stretch between them is short and seen to be continuous, else a
Gap, never two symbols. Found by session 30's validation run, where an arc cut by a passer-by
gave a piece read 0.586, a 1 the parser never doubts, that completed a wrong message (legacy
decoder; ``tests/mbc/test_split_arc.py``).
"""

from __future__ import annotations

import numpy as np
import pytest
from vbc_mbc.params import MotionParams
from vbc_mbc.stages.calibration import calibrate_cross
from vbc_mbc.stages.reader import StrokeReader
from vbc_mbc.stages.synthetic import View, session_strokes
from vbc_mbc.stages.types import ToolStroke

from vbc_core.lvu import Gap, Symbol

P = MotionParams()
LVUS = [3, 1, 1, 1, 2, 2, 2, 2]  # the validation run's message; its last arc is cut


def rows(s: ToolStroke, lo: int, hi: int, points: np.ndarray | None = None,
         end: str = "rest") -> ToolStroke:
    return ToolStroke(s.frame_start + lo, s.frame_start + hi - 1, s.times[lo:hi],
                      s.points[lo:hi] if points is None else points, s.measured[lo:hi], end=end)


def read(strokes: list[ToolStroke], cal) -> list:
    reader = StrokeReader(cal, P)
    return [e for s in strokes for e in reader.update(s)] + reader.finish()


def before_first_gap(events: list) -> list[int]:
    out = []
    for e in events:
        if isinstance(e, Gap):
            return out
        if isinstance(e, Symbol):
            out.append(e.lvu)
    return out


@pytest.mark.parametrize("distance", [1.0, 3.0])
@pytest.mark.parametrize("hidden, joined", [(0, True), (2, True), (4, False), (15, False)])
def test_an_arc_split_by_unseen_frames_is_joined_or_a_gap(distance, hidden, joined):
    cross, rest = session_strokes(LVUS, view=View(distance), seed=3)
    cal = calibrate_cross(cross, P)
    arc = rest[8]  # rest[0] is the lead-in
    n = len(arc.times)
    k = n // 3
    # The window saw the tool stop (an occluder in front), then ``hidden`` frames later
    # move on from further round: two strokes running the same way.
    pieces = [rows(arc, 0, k), rows(arc, k + hidden, n, end=arc.end)]
    events = read(rest[:8] + pieces + rest[9:], cal)
    read_ = [e.lvu for e in events if isinstance(e, Symbol)]
    if joined:
        assert read_ == LVUS
    else:
        assert read_ == LVUS[:-1]
        assert "not seen" in next(e for e in events if isinstance(e, Gap)).reason


@pytest.mark.parametrize("distance", [1.0, 3.0])
@pytest.mark.parametrize("back", [0.4, 0.6, 0.9])
def test_an_arc_whose_tracked_point_an_occluder_drags_back_is_a_gap(distance, back):
    cross, rest = session_strokes(LVUS, view=View(distance), seed=3)
    cal = calibrate_cross(cross, P)
    arc = rest[8]
    n, k, m = len(arc.times), len(arc.times) // 2, 4
    # Half-way round, the tracked point is dragged ``back`` LVU back along the circle over
    # four frames (seen: the tracker followed the occluder's edge), then the tool is found
    # again where it really is and the arc goes on.
    c = np.asarray(cal.centre)
    rel = arc.points[k - 1] - c
    was = arc.points[k - 2] - c
    sense = np.sign(was[0] * rel[1] - was[1] * rel[0])
    angle = np.arctan2(rel[1], rel[0]) - sense * back * P.lvu_length / P.r_c \
        * np.linspace(0.25, 1.0, m)
    dragged = c + np.hypot(*rel) * np.column_stack([np.cos(angle), np.sin(angle)])
    strokes = rest[:8] + [rows(arc, 0, k), rows(arc, k, k + m, dragged),
                          rows(arc, k + m, n, end=arc.end)] + rest[9:]
    events = read(strokes, cal)
    # The piece before the drag is never a symbol (on main: a 1 before the Gap, or, dragged
    # 0.9 LVU, the 2 read 1, 1, 2 with no Gap at all).
    assert before_first_gap(events) == LVUS[:-1]
    assert any(isinstance(e, Gap) and "swung back" in e.reason for e in events)
