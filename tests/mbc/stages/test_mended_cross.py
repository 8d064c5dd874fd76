"""A mended opening cross: one middle stroke spoiled, or two run together (synthetic strokes).

A passer-by right behind the sender spoils one of the cross's middle strokes (measured 1.6
d long on a dev clip at 5 m) or hides one, so that the window cuts two strokes as one move.
The look-back then takes the cross without that stroke, and the calibration leaves it out;
sequences of moves that are no cross must still be refused.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from vbc_mbc.params import MotionParams
from vbc_mbc.stages.calibration import calibrate_cross
from vbc_mbc.stages.config import StagedConfig
from vbc_mbc.stages.lookback import (
    LookBack,
    as_stroke,
    end_offset_frames,
    find_cross,
    match_mended,
    replay_params,
)
from vbc_mbc.stages.synthetic import View, cross_candidate, session_strokes
from vbc_mbc.stages.types import CrossCandidate, ToolStroke
from vbc_mbc.stages.window import WindowStage


def _session(distance: float, seed: int = 5) -> list[ToolStroke]:
    cross, rest = session_strokes([2, 1], view=View(distance=distance), seed=seed)
    return cross + rest


def _stretched(s: ToolStroke, factor: float) -> ToolStroke:
    """``s`` measured ``factor`` times as long, from its end backwards (its start moved)."""
    rel = s.points - s.points[-1]
    return dataclasses.replace(s, points=s.points[-1] + factor * rel)


def _joined(a: ToolStroke, b: ToolStroke) -> ToolStroke:
    """``a`` and ``b`` cut as one move (the rest between them not seen), frame by frame."""
    frames = np.arange(a.frame_start, b.frame_end + 1)
    known = np.r_[np.arange(a.frame_start, a.frame_end + 1),
                  np.arange(b.frame_start, b.frame_end + 1)]
    pts = np.vstack([a.points, b.points])
    times = np.vstack([a.times[:, None], b.times[:, None]])[:, 0]
    keep = np.r_[True, np.diff(known) > 0]
    known, pts, times = known[keep], pts[keep], times[keep]
    return ToolStroke(int(frames[0]), int(frames[-1]), np.interp(frames, known, times),
                      np.column_stack([np.interp(frames, known, pts[:, k]) for k in (0, 1)]),
                      np.ones(len(frames), bool), end=b.end)


def _find(strokes: list[ToolStroke], cand: CrossCandidate
          ) -> tuple[list[ToolStroke], int | None, int]:
    return find_cross(strokes, cand, replay_params(StagedConfig()),
                      end_offset_frames(StagedConfig(), 1.0 / 30.0))


@pytest.mark.parametrize("distance", [1.0, 3.0])
@pytest.mark.parametrize("which", [1, 2, 4])
def test_a_spoiled_middle_stroke_is_left_out_of_the_calibration(distance, which):
    strokes = _session(distance)
    d = float(np.median([s.chord for s in strokes[:7]]))
    spoiled = [*strokes[:which], _stretched(strokes[which], 1.8), *strokes[which + 1:]]
    cut, at, n = _find(spoiled, cross_candidate(strokes))
    assert (at, n) == (0, 7)
    lb = LookBack(cut, at, WindowStage((0, 0, 64, 64), d, (32.0, 32.0)), n)
    cross = lb.cross
    assert cross is not None
    assert [s.info["cross_spoiled"] for s in cross] == [k == which for k in range(7)]
    assert lb.after == spoiled[7:]
    cal = calibrate_cross(cross, MotionParams())
    whole = calibrate_cross(strokes[:7], MotionParams())
    assert cal is not None and whole is not None
    assert np.hypot(*np.subtract(cal.centre, whole.centre)) < 0.1 * d
    assert np.abs(cal.axes - whole.axes).max() < 0.1 * np.abs(whole.axes).max()
    # with the spoiled stroke's ends the fit is worse
    bare = calibrate_cross([dataclasses.replace(s, info={}) for s in cross], MotionParams())
    assert bare is None or bare.residual > 2.0 * cal.residual


@pytest.mark.parametrize("distance", [1.0, 3.0, 5.0])
@pytest.mark.parametrize("which", [1, 3])
def test_two_strokes_run_together_are_one_move_of_the_cross(distance, which):
    strokes = _session(distance)
    d = float(np.median([s.chord for s in strokes[:7]]))
    joined = [*strokes[:which], _joined(strokes[which], strokes[which + 1]),
              *strokes[which + 2:]]
    cut, at, n = _find(joined, cross_candidate(strokes))
    assert (at, n) == (0, 6)
    tips = [s.info["cross_tips"] for s in cut[:6]]
    assert tips[which] == (which, which + 2)
    cal = calibrate_cross(cut[:6], MotionParams())
    whole = calibrate_cross(strokes[:7], MotionParams())
    assert cal is not None and whole is not None
    assert np.hypot(*np.subtract(cal.centre, whole.centre)) < 0.1 * d


def test_a_cross_with_two_strokes_spoiled_or_out_of_rhythm_is_refused():
    strokes = _session(3.0)
    cand = cross_candidate(strokes)
    two = [strokes[0], _stretched(strokes[1], 1.8), strokes[2], _stretched(strokes[3], 1.8),
           *strokes[4:]]
    assert _find(two, cand)[1] is None
    # one spoiled, and one good stroke late by half the cross's period
    period = strokes[1].t_start - strokes[0].t_start
    late = dataclasses.replace(strokes[4], times=strokes[4].times + 0.5 * period)
    assert _find([*strokes[:2], _stretched(strokes[2], 1.8), strokes[3], late,
                  *strokes[5:]], cand)[1] is None
    # a single spoiled stroke that runs the other way
    back = dataclasses.replace(strokes[2], points=strokes[2].points[::-1].copy())
    assert _find([*strokes[:2], _stretched(back, 1.8), *strokes[3:]], cand)[1] is None


def _merged_opening(first: ToolStroke, second: ToolStroke, lead_s: float,
                    drift: np.ndarray) -> ToolStroke:
    """The cross's first two strokes as one move, begun ``lead_s`` earlier and pulled by
    ``drift`` px (a passer-by merged with the tool as the cross began)."""
    joined = _joined(first, second)
    n0 = int(round(lead_s * 30.0))
    frames = np.arange(joined.frame_start - n0, joined.frame_end + 1)
    u = np.linspace(0.0, 1.0, len(frames))[:, None]
    pts = np.vstack([np.repeat(joined.points[:1], n0, axis=0), joined.points])
    pts = pts + drift * np.sin(np.pi * u) + drift * u
    times = joined.t_start + (frames - joined.frame_start) / 30.0
    return ToolStroke(int(frames[0]), int(frames[-1]), times, pts, np.ones(len(frames), bool))


@pytest.mark.parametrize("distance", [1.0, 5.0])
def test_a_first_move_a_passer_by_ran_into_leaves_the_last_five_strokes(distance):
    """At 1 m a passer-by merged with the tool as the cross began: the window cut the
    first two strokes as one long move that began before the cross (5 d, traced on a dev
    clip); the five strokes after it, in the cross's rhythm, carry it and calibrate it."""
    strokes = _session(distance)
    d = float(np.median([s.chord for s in strokes[:7]]))
    merged = _merged_opening(strokes[0], strokes[1], 0.3, np.array([-3.0 * d, 1.5 * d]))
    assert merged.chord > 3.0 * d
    moves = [merged, *strokes[2:]]
    cut, at, n = _find(moves, cross_candidate(strokes))
    assert (at, n) == (0, 6)
    assert cut[0].info["cross_spoiled"] and cut[0].info["cross_tips"] == (0, 2)
    cal = calibrate_cross(cut[:6], MotionParams())
    whole = calibrate_cross(strokes[:7], MotionParams())
    assert cal is not None and whole is not None
    assert np.hypot(*np.subtract(cal.centre, whole.centre)) < 0.1 * d
    # a first move that runs on into the third stroke's time is no such cross
    period = strokes[2].t_start - strokes[1].t_start
    late = dataclasses.replace(merged, times=merged.times + period)
    params = replay_params(StagedConfig())
    assert match_mended([as_stroke(s) for s in moves[:6]], params) is not None
    assert match_mended([as_stroke(s) for s in [late, *strokes[2:7]]], params) is None


def _move(start: np.ndarray, angle: float, length: float, t0: float, frames: int,
          fps: float = 30.0) -> ToolStroke:
    f0 = int(round(t0 * fps))
    u = np.linspace(0.0, 1.0, frames)
    pts = start + np.outer(u, [length * math.cos(angle), length * math.sin(angle)])
    return ToolStroke(f0, f0 + frames - 1, (f0 + np.arange(frames)) / fps, pts,
                      np.ones(frames, bool))


@settings(max_examples=100, derandomize=True, deadline=None)
@given(n=st.sampled_from([6, 7]),
       angles=st.lists(st.floats(-math.pi, math.pi), min_size=7, max_size=7),
       lengths=st.lists(st.floats(3.0, 12.0), min_size=7, max_size=7),
       pauses=st.lists(st.floats(0.05, 0.4), min_size=7, max_size=7))
def test_moves_in_random_directions_are_no_mended_cross(n, angles, lengths, pauses):
    """Moves of a cross's size and rhythm, chained end to end, in random directions (as a
    passer-by's pieces or a waving arm make them): no mended cross, unless at least five
    of them happen to point within 20 degrees of a cross's (then it is skipped)."""
    start, t = np.array([320.0, 240.0]), 1.0
    moves = []
    for k in range(n):
        s = _move(start, angles[k], lengths[k], t, 10)
        moves.append(s)
        start, t = s.points[-1], s.t_end + pauses[k]
    conv = [as_stroke(s) for s in moves]
    if _near_cross(conv):
        return
    assert match_mended(conv, replay_params(StagedConfig())) is None


def _near_cross(conv) -> bool:
    """Whether all but one of ``conv`` point within 20 deg of some cross layout's."""
    from vbc_mbc.toggle import CROSS_DIRECTIONS
    cos = math.cos(math.radians(20.0))
    ok = [[s.chord > 0 and (s.dx * e[0] + s.dy * e[1]) / s.chord >= cos
           for e in CROSS_DIRECTIONS] for s in conv]
    layouts = ([[k for k in range(7)]] if len(conv) == 7 else
               [[k if k <= j else k + 1 for k in range(6)] for j in range(1, 5)])
    return any(sum(ok[k][slot] for k, slot in enumerate(lay)) >= len(conv) - 1
               for lay in layouts)
