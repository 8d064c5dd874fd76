"""Shift detection on synthetic per-frame motion (pure numbers, no video)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from vbc_mbc.shifts import (
    ShiftDetector,
    ShiftParams,
    join_collinear,
    path_length,
    split_corner,
    stroke_from_points,
)


def _feed(det: ShiftDetector, velocities: list[tuple[float, float]]) -> list:
    pos = np.zeros(2)
    out = []
    for i, (vx, vy) in enumerate(velocities):
        pos += (vx, vy)
        s = det.update(vx, vy, pos[0], pos[1], i / 30.0, i)
        if s is not None:
            out.append(s)
    s = det.flush()
    if s is not None:
        out.append(s)
    return out


def _move(direction_deg: float, speed: float, frames: int) -> list[tuple[float, float]]:
    a = math.radians(direction_deg)
    return [(speed * math.cos(a), speed * math.sin(a))] * frames


def test_stops_cut_strokes_and_rho_is_the_path_length() -> None:
    still = [(0.0, 0.0)] * 4
    v = _move(90, 1.0, 10) + still + _move(180, 1.0, 6) + still
    strokes = _feed(ShiftDetector(), v)
    assert len(strokes) == 2
    assert strokes[0].rho == pytest.approx(10.0)
    assert strokes[0].angle == pytest.approx(math.pi / 2)
    assert strokes[1].rho == pytest.approx(6.0)
    assert strokes[1].end == "stop"
    assert strokes[0].straightness == pytest.approx(1.0)


def test_reversal_without_a_dwell_is_a_shift() -> None:
    strokes = _feed(ShiftDetector(), _move(0, 1.0, 8) + _move(180, 1.0, 8))
    assert [s.end for s in strokes] == ["shift", "flush"]
    assert strokes[0].rho == pytest.approx(8.0)


def test_an_arc_is_one_stroke_and_its_rho_is_the_arc_length() -> None:
    r, n = 40.0, 60
    th = np.linspace(0.0, 2.0, n + 1)
    pts = np.stack([r * np.cos(th), r * np.sin(th)], 1)
    v = [tuple(d) for d in np.diff(pts, axis=0)]
    strokes = _feed(ShiftDetector(), v + [(0.0, 0.0)] * 3)
    assert len(strokes) == 1
    assert strokes[0].rho == pytest.approx(2.0 * r, rel=0.01)
    assert strokes[0].straightness < 0.9


def test_noise_speed_bias_does_not_inflate_rho() -> None:
    rng = np.random.default_rng(1)
    v = [(0.5 + rng.normal(0, 0.15), rng.normal(0, 0.15)) for _ in range(40)]
    s = _feed(ShiftDetector(), v)
    naive = sum(math.hypot(*x) for x in v)
    true = 40 * 0.5
    assert len(s) == 1
    assert abs(s[0].rho - true) < abs(naive - true)


def test_single_noisy_frame_in_a_dwell_does_not_prevent_the_stop() -> None:
    v = _move(0, 1.0, 10) + [(0.0, 0.0), (0.0, 0.5), (0.0, 0.0), (0.0, 0.0)] + _move(90, 1.0, 10)
    strokes = _feed(ShiftDetector(), v)
    assert len(strokes) == 2
    assert strokes[0].rho == pytest.approx(10.0)


def test_tiny_strokes_are_dropped() -> None:
    assert _feed(ShiftDetector(ShiftParams(min_rho=2.0)), _move(0, 0.5, 3)) == []


def test_bad_parameters() -> None:
    with pytest.raises(ValueError):
        ShiftDetector(ShiftParams(stop_frames=0))


def test_reversal_through_one_still_frame_is_still_a_shift() -> None:
    v = _move(180, 1.0, 8) + [(0.0, 0.0)] + _move(0, 1.0, 8)
    strokes = _feed(ShiftDetector(), v)
    assert len(strokes) == 2
    assert strokes[0].rho == pytest.approx(8.0) and strokes[1].rho == pytest.approx(8.0)


def test_a_false_stop_mid_stroke_is_joined_but_a_turn_is_not() -> None:
    # The blob dropped out for 3 frames in the middle of one 12 px stroke to the left.
    still = [(0.0, 0.0)] * 3
    a, b = _feed(ShiftDetector(), _move(180, 1.0, 5) + still + _move(180, 1.0, 7))
    joined = join_collinear(a, b)
    assert joined is not None
    assert joined.rho == pytest.approx(12.0)
    assert (joined.dx, joined.dy) == pytest.approx((-12.0, 0.0))
    assert (joined.frame_start, joined.frame_end) == (a.frame_start, b.frame_end)
    # Left then right (a cross's centre reversal), or left then down: two strokes.
    left, right = _feed(ShiftDetector(), _move(180, 1.0, 5) + still + _move(0, 1.0, 5))
    assert join_collinear(left, right) is None
    left, down = _feed(ShiftDetector(), _move(180, 1.0, 5) + still + _move(90, 1.0, 5))
    assert join_collinear(left, down) is None


def test_peek_shows_the_stroke_in_progress_without_ending_it() -> None:
    det = ShiftDetector()
    assert det.peek() is None
    pos = np.zeros(2)
    for i, (vx, vy) in enumerate(_move(0, 1.0, 6)):
        pos += (vx, vy)
        det.update(vx, vy, pos[0], pos[1], i / 30.0, i)
    seen = det.peek()
    assert seen is not None and seen.end == "peek"
    assert seen.rho == pytest.approx(6.0) and (seen.frame_start, seen.frame_end) == (0, 5)
    # Peeking changed nothing: the stroke goes on and ends as if never looked at.
    rest = _feed(det, _move(0, 1.0, 4))
    assert len(rest) == 1 and rest[0].rho == pytest.approx(10.0)


def _polyline(*corners: tuple[float, float], per_leg: int = 8):
    pts = [np.asarray(corners[0], float)]
    for a, b in zip(corners[:-1], corners[1:], strict=True):
        pts += list(np.linspace(a, b, per_leg + 1)[1:])
    pts = np.array(pts)
    return stroke_from_points(pts, 0, len(pts) - 2, 0.0, (len(pts) - 2) / 30.0,
                              path_length(pts, 1), "stop")


def test_a_corner_without_a_stop_is_split_into_its_two_strokes() -> None:
    # Up then right, no stop between (measured at 2 m with the LED masked: straightness 0.73).
    s = _polyline((0.0, 0.0), (0.0, -9.0), (9.0, -9.0))
    assert s.straightness < 0.75
    up, right = split_corner(s, 1)
    assert (up.dx, up.dy) == pytest.approx((0.0, -9.0), abs=0.6)
    assert (right.dx, right.dy) == pytest.approx((9.0, 0.0), abs=0.6)
    assert up.frame_end < right.frame_start
    assert up.rho + right.rho == pytest.approx(s.rho, rel=0.01)


#: M02's closing up and right strokes at 5 m in dim light, as the window measured them (px,
#: from the stroke's start): up 3 px, six still frames of noise at the corner, right 3.5 px.
_UP_DWELL_RIGHT = [
    (0.0, 0.0), (0.04, -0.18), (0.26, -0.48), (0.17, -0.72), (0.26, -1.23), (0.3, -1.61),
    (0.06, -2.31), (0.13, -2.82), (0.27, -3.0), (0.13, -3.19), (0.19, -2.89), (0.1, -3.09),
    (0.23, -2.88), (0.29, -3.09), (0.58, -3.08), (1.0, -3.03), (1.48, -3.15), (2.25, -2.85),
    (2.65, -2.92), (3.05, -2.85), (3.55, -2.77), (3.61, -3.32), (3.68, -3.07), (3.73, -2.92)]


def test_a_noisy_dwell_at_the_corner_still_splits() -> None:
    pts = np.array(_UP_DWELL_RIGHT)
    s = stroke_from_points(pts, 703, 727, 23.43, 24.23, path_length(pts, 3), "stop")
    up, right = split_corner(s, 3)
    assert up.dy < -2.5 and abs(up.dx) < 0.5
    assert right.dx > 3.0 and abs(right.dy) < 0.5
    # The noise took the second piece below the 0.9 once required.
    assert right.straightness < 0.9
    assert split_corner(s, 3, min_piece_straightness=0.9) == [s]


def test_straight_strokes_arcs_and_reversals_are_not_split() -> None:
    line = _polyline((0.0, 0.0), (12.0, 0.0))
    assert split_corner(line, 1) == [line]
    a = np.linspace(0.0, 2.0, 25)
    arc = stroke_from_points(np.stack([20 * np.cos(a), 20 * np.sin(a)], 1), 0, 23, 0.0, 0.8,
                             path_length(np.stack([20 * np.cos(a), 20 * np.sin(a)], 1), 1),
                             "stop")
    assert split_corner(arc, 1) == [arc]  # curved all along: no straight pieces
    back = _polyline((0.0, 0.0), (10.0, 0.0), (2.0, 1.0))
    assert split_corner(back, 1) == [back]  # a reversal is not a cross corner


def _jittered_arc(seed: int, sd: float, frames: int = 150) -> list[tuple[float, float]]:
    """A long arc as a 5 m sender shows it: 0.66 px/frame on an 11 px circle, its per-frame
    flow direction jittered by ``sd`` rad and its speed by 20 %."""
    rng = np.random.default_rng(seed)
    th = np.linspace(0.0, 0.06 * frames, frames + 1)
    v = np.diff(np.stack([11.0 * np.cos(th), 11.0 * np.sin(th)], 1), axis=0)
    a = np.arctan2(v[:, 1], v[:, 0]) + rng.normal(0.0, sd, frames)
    sp = np.hypot(v[:, 0], v[:, 1]) * (1.0 + rng.normal(0.0, 0.2, frames))
    return list(zip(sp * np.cos(a), sp * np.sin(a), strict=True)) + [(0.0, 0.0)] * 3


def test_a_windowed_angle_does_not_split_a_jittery_arc() -> None:
    # Measured in the hybrid benchmark's frames at 5 m: the sender's flow direction jitters
    # ~30 degrees a frame, and three frames' angle sum crosses T_theta inside long arcs.
    seeds = range(40)
    per_frame = [len(_feed(ShiftDetector(ShiftParams(v_stop=0.12)), _jittered_arc(s, 0.4)))
                 for s in seeds]
    windowed = [len(_feed(ShiftDetector(ShiftParams(v_stop=0.12, angle_window=3)),
                          _jittered_arc(s, 0.4))) for s in seeds]
    assert sum(n > 1 for n in per_frame) >= 20
    assert sum(n > 1 for n in windowed) <= 1
    assert min(windowed) == 1


def test_a_windowed_angle_cuts_a_reversal_at_its_turning_point() -> None:
    # No dwell at the reversal: the arm brakes to 0.3 px/frame and comes straight back. Its
    # slowest frames are too slow for their angle to be trusted, so the turn is seen a frame
    # or more late; the cut is still where the motion turned.
    fwd = [1.0, 1.0, 1.0, 1.0, 0.8, 0.6, 0.4, 0.3]
    v = [(s, 0.0) for s in fwd] + [(-s, 0.0) for s in reversed(fwd)]
    for w in (3, 4):
        strokes = _feed(ShiftDetector(ShiftParams(angle_window=w)), v)
        assert [s.end for s in strokes] == ["shift", "flush"], w
        first, second = strokes
        assert first.frame_end == len(fwd) - 1, w
        assert second.frame_start == len(fwd), w
        assert first.rho == pytest.approx(sum(fwd)), w
        assert second.rho == pytest.approx(sum(fwd)), w
        assert first.dx == pytest.approx(sum(fwd)) and second.dx == pytest.approx(-sum(fwd))


def test_a_windowed_angle_still_sees_a_sharp_turn() -> None:
    strokes = _feed(ShiftDetector(ShiftParams(angle_window=3)),
                    _move(0, 1.0, 10) + _move(135, 1.0, 10))
    assert [s.end for s in strokes] == ["shift", "flush"]
    assert strokes[0].chord == pytest.approx(10.0, abs=0.5)
    assert strokes[1].chord == pytest.approx(10.0, abs=0.5)
    assert strokes[1].frame_start == 10


def test_angle_window_must_be_positive() -> None:
    with pytest.raises(ValueError, match="angle_window"):
        ShiftDetector(ShiftParams(angle_window=0))
