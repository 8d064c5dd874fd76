"""The MBC encoder's path follows the protocol geometry and a real arm's kinematic limits."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from vbc_mbc.encoder import (
    EncodeError,
    Trajectory,
    WaypointsError,
    encode,
    encode_options,
    polyline,
    read_waypoints_csv,
)
from vbc_mbc.params import MotionParams, MotionParamsError

from vbc_core.lvu import Symbol

P = MotionParams()
#: Corners fall between samples: a sample is at most 0.5 * accel * dt^2 (2.4 um) off a corner.
TOL = 1e-5


def _samples(tr: Trajectory, seg) -> np.ndarray:
    m = (tr.t >= seg.t0 - 1e-9) & (tr.t <= seg.t1 + 1e-9)
    return tr.xy[m]


def _speed(tr: Trajectory) -> np.ndarray:
    return np.linalg.norm(np.diff(tr.xy, axis=0), axis=1) / np.diff(tr.t)


def test_params_defaults_and_validation() -> None:
    assert P.d == pytest.approx(0.1 / 3)
    assert P.lvu_per_d == pytest.approx(1.5)
    assert P.replace(speed=0.2).speed == 0.2
    assert MotionParams.from_mapping({"dwell": 0.2}).dwell == 0.2
    with pytest.raises(MotionParamsError, match="speed"):
        MotionParams(speed=0.3)
    with pytest.raises(MotionParamsError, match="unknown"):
        MotionParams.from_mapping({"sped": 0.1})
    with pytest.raises(MotionParamsError):
        MotionParams(alpha=1.5)
    with pytest.raises(ValueError):
        MotionParams(accel=float("nan"))


def test_cross_strokes() -> None:
    tr = encode([2])
    for kind in ("tc_open", "tc_close"):
        strokes = [s for s in tr.segments if s.kind == kind]
        assert [s.stroke for s in strokes] == list(range(7))
        assert strokes[0].start == pytest.approx((0.0, P.d))
        assert strokes[-1].end == pytest.approx((0.0, 0.0))
        for s in strokes:
            assert s.length == pytest.approx(P.d)
            pts = _samples(tr, s)
            assert math.dist(pts[0], pts[-1]) == pytest.approx(P.d, abs=TOL)
            # straight: every sample on the segment's line
            a, b = np.array(s.start), np.array(s.end)
            u = (b - a) / np.linalg.norm(b - a)
            rel = pts - a
            assert np.abs(rel[:, 0] * u[1] - rel[:, 1] * u[0]).max() < 1e-9
    assert tr.xy[-1] == pytest.approx((0.0, 0.0))
    assert tr.xy[0] == pytest.approx((0.0, P.d))


def test_lead_in_lead_out_and_arcs() -> None:
    lvus = [3, 1, 4, 1, 5]
    tr = encode(lvus)
    lead_in = next(s for s in tr.segments if s.kind == "lead_in")
    assert lead_in.start == pytest.approx((0.0, 0.0)) and lead_in.end == pytest.approx((P.r_c, 0))
    arcs = tr.symbol_segments()
    assert [a.lvu for a in arcs] == lvus
    assert [a.direction for a in arcs] == ["ccw", "cw", "ccw", "cw", "ccw"]
    assert arcs[0].start == pytest.approx((P.r_c, 0.0))
    for i, arc in enumerate(arcs):
        pts = _samples(tr, arc)
        assert np.abs(np.hypot(pts[:, 0], pts[:, 1]) - P.r_c).max() < 1e-9
        ang = np.unwrap(np.arctan2(pts[:, 1], pts[:, 0]))
        swept = ang[-1] - ang[0]
        assert abs(swept) * P.r_c == pytest.approx(arc.lvu * P.lvu_length, abs=TOL)
        assert (swept > 0) == (arc.direction == "ccw")
        if i:
            assert arc.start == pytest.approx(arcs[i - 1].end)
    lead_out = next(s for s in tr.segments if s.kind == "lead_out")
    assert lead_out.start == pytest.approx(arcs[-1].end)
    assert lead_out.end == pytest.approx((0.0, P.d))


def test_arcs_longer_than_circumference_keep_going() -> None:
    k = 15  # 0.75 m > 2*pi*0.1
    tr = encode([k])
    arc = tr.symbol_segments()[0]
    pts = _samples(tr, arc)
    swept = np.unwrap(np.arctan2(pts[:, 1], pts[:, 0]))
    assert (swept[-1] - swept[0]) * P.r_c == pytest.approx(k * P.lvu_length, abs=TOL)


def test_kinematic_limits_and_rest_at_corners() -> None:
    tr = encode([2, 6, 1])
    v = _speed(tr)
    assert v.max() <= P.speed * (1 + 1e-6)
    assert v.max() == pytest.approx(P.speed, rel=1e-3)  # long moves reach cruise
    dt = 1.0 / P.sample_rate
    vel = np.diff(tr.xy, axis=0) / dt
    acc = np.linalg.norm(np.diff(vel, axis=0), axis=1) / dt
    centripetal = P.speed**2 / P.r_c
    assert acc.max() <= math.hypot(P.accel, centripetal) * 1.01
    # Tangential acceleration (change of speed) never exceeds the limit.
    assert np.abs(np.diff(v)).max() / dt <= P.accel * 1.01
    kinds = [s.kind for s in tr.segments]
    assert kinds.count("dwell") == len(kinds) // 2
    for seg in tr.segments:
        if seg.kind == "dwell":
            assert seg.duration == pytest.approx(P.dwell)
            pts = _samples(tr, seg)
            assert np.ptp(pts, axis=0).max() == 0.0  # at rest, exactly
        else:
            # arrives at rest: the last sample step before the corner is nearly still
            i = int(np.searchsorted(tr.t, seg.t1)) - 1
            assert v[i - 1] < 0.05 * P.speed
    # segments tile time without gaps
    for a, b in zip(tr.segments, tr.segments[1:], strict=False):
        assert b.t0 == pytest.approx(a.t1)
    assert tr.segments[-1].t1 == pytest.approx(tr.duration, abs=1.0 / P.sample_rate)


def test_short_move_is_triangular() -> None:
    p = P.replace(alpha=0.1)  # d = 1 cm, shorter than the 1.9 cm needed to reach cruise
    tr = encode([1], p)
    stroke = tr.segments[0]
    assert stroke.duration == pytest.approx(2 * math.sqrt(p.d / p.accel), rel=1e-9)
    m = (tr.t >= stroke.t0) & (tr.t <= stroke.t1)
    assert _speed(tr)[m[:-1]].max() < p.speed


def test_sampling_and_summary() -> None:
    tr = encode([3, 2], P.replace(sample_rate=250))
    assert np.allclose(np.diff(tr.t), 1 / 250)
    s = tr.summary()
    assert s["symbols"] == 2 and s["total_lvu"] == 5
    assert s["peak_speed_m_s"] <= P.speed * (1 + 1e-6)
    assert 0 < s["lvu_per_second"] < P.speed / P.lvu_length


def test_accepts_symbols_and_rejects_bad_lvus() -> None:
    a = encode([Symbol(2), Symbol(1)])
    b = encode([2, 1])
    assert np.array_equal(a.xy, b.xy)
    for bad in ([0], [1, -2], [1.5], [True]):
        with pytest.raises(EncodeError):
            encode(bad)


def test_csv_round_trip(tmp_path) -> None:
    tr = encode([2, 1])
    path = tr.write_csv(tmp_path / "w.csv")
    assert path.read_text().splitlines()[0] == "t,x,y"
    back = read_waypoints_csv(path)
    assert back.t.shape == tr.t.shape
    assert np.abs(back.xy - tr.xy).max() < 1e-6
    assert np.abs(back.t - tr.t).max() < 1e-6


@pytest.mark.parametrize(
    "text, match",
    [
        ("time,x,y\n0,0,0\n", "header"),
        ("t,x,y\n0,0,0\n0.1,0,0\n0.1,1,1\n", "increasing"),
        ("t,x,y\n0,0,zero\n", "non-numeric"),
        ("t,x,y\n", "rows"),
        ("t,x,y\n0,0\n", "rows|non-numeric"),
    ],
)
def test_csv_errors(tmp_path, text: str, match: str) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(WaypointsError, match=match):
        read_waypoints_csv(path)


def test_missing_csv(tmp_path) -> None:
    with pytest.raises(WaypointsError, match="cannot read"):
        read_waypoints_csv(tmp_path / "nope.csv")


@settings(max_examples=15, deadline=None)
@given(st.lists(st.integers(min_value=1, max_value=8), min_size=0, max_size=6))
def test_any_session_ends_at_the_cross_centre(lvus: list[int]) -> None:
    tr = encode(lvus, P.replace(sample_rate=100))
    assert tr.xy[-1] == pytest.approx((0.0, 0.0), abs=1e-12)
    arcs = tr.symbol_segments()
    assert [a.lvu for a in arcs] == lvus
    assert sum(a.length for a in arcs) == pytest.approx(P.lvu_length * sum(lvus))


@settings(max_examples=12, deadline=None)
@given(
    speed=st.floats(0.05, 0.25),
    accel=st.floats(0.3, 3.0),
    alpha=st.floats(0.1, 0.9),
    r_c=st.floats(0.03, 0.3),
    lvus=st.lists(st.integers(1, 5), min_size=1, max_size=3),
)
def test_limits_hold_for_any_params(speed, accel, alpha, r_c, lvus) -> None:
    p = MotionParams(speed=speed, accel=accel, alpha=alpha, r_c=r_c, sample_rate=400)
    tr = encode(lvus, p)
    v = _speed(tr)
    assert v.max() <= speed * (1 + 1e-6)
    assert np.abs(np.diff(v)).max() * p.sample_rate <= accel * 1.01
    for seg in tr.segments:
        if seg.kind == "symbol":
            pts = _samples(tr, seg)
            assert np.abs(np.hypot(pts[:, 0], pts[:, 1]) - r_c).max() < 1e-9


def test_polyline_stops_at_every_corner() -> None:
    pts = [(0.0, 0.0), (0.2, 0.0), (0.2, 0.1), (-0.1, 0.1)]
    tr = polyline(pts, P, dwells=[0.1, 0.3, 0.0])
    moves = [s for s in tr.segments if s.kind == "move"]
    assert [m.end for m in moves] == pts[1:]
    assert [round(s.duration, 9) for s in tr.segments if s.kind == "dwell"] == [0.1, 0.3]
    assert _speed(tr).max() <= P.speed * (1 + 1e-6)
    assert tr.xy[-1] == pytest.approx(pts[-1])
    with pytest.raises(EncodeError):
        polyline([(0.0, 0.0)])
    with pytest.raises(EncodeError, match="dwells"):
        polyline(pts, dwells=[0.1])


def test_encode_options_adapter() -> None:
    assert encode_options([1], speed=0.2).params.speed == 0.2
    assert encode_options([1], params={"dwell": 0.3}).params.dwell == 0.3
    with pytest.raises(ValueError, match="unknown"):
        encode_options([1], sped=0.2)
