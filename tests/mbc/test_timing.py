"""The sender timing model (vbc_mbc.timing): speed scaling and a re-timing controller."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from vbc_mbc.encoder import encode
from vbc_mbc.timing import SenderTiming, TimingError, execute


def _moves(traj):
    return [s for s in traj.segments if s.kind != "dwell"]


def test_nominal_timing_is_the_encoded_path() -> None:
    traj = encode([2, 1])
    out, ctl = execute(traj, SenderTiming())
    assert out is traj
    assert ctl.lag == 0.0


@given(f=st.floats(0.3, 2.5), lvus=st.lists(st.integers(1, 6), min_size=1, max_size=4))
@settings(max_examples=25, deadline=None)
def test_speed_scale_divides_every_move_time_and_keeps_the_path(f: float, lvus: list[int]
                                                                 ) -> None:
    traj = encode(lvus)
    out, _ = execute(traj, SenderTiming(speed_scale=f))
    for a, b in zip(_moves(traj), _moves(out), strict=True):
        assert (a.kind, a.lvu, a.start, a.end) == (b.kind, b.lvu, b.start, b.end)
        assert b.duration == pytest.approx(a.duration / f, rel=1e-9)
    dwells = [s.duration for s in out.segments if s.kind == "dwell"]
    assert dwells == pytest.approx([s.duration for s in traj.segments if s.kind == "dwell"])
    # the executed path visits every move's end at the move's end time
    for seg in _moves(out):
        assert np.allclose(out.position(seg.t1), seg.end, atol=1e-3)


def test_retimed_arcs_keep_their_angle_and_take_longer() -> None:
    traj = encode([1, 3, 5])
    for seed in range(5):
        out, ctl = execute(traj, SenderTiming(retime=True, seed=seed))
        assert 0.1 <= ctl.lag <= 0.2 and ctl.profile in ("trapezoid", "scurve")
        assert len(ctl.corner_rest) == len(_moves(traj))
        for a, b in zip(_moves(traj), _moves(out), strict=True):
            assert b.duration > a.duration
            assert b.start == a.start and b.end == a.end
        # after the rest that follows it, the lagging servo has reached each arc's end
        for seg in (s for s in _moves(out) if s.kind == "symbol"):
            assert np.allclose(out.position(seg.t1 + 0.1), seg.end, atol=2e-3)
            r = np.hypot(*out.position(np.linspace(seg.t0, seg.t1, 50)).T)
            assert np.all(np.abs(r - 0.10) < 0.01)  # lag cuts no corner of the circle


def test_retiming_is_seeded() -> None:
    traj = encode([2, 2])
    a, _ = execute(traj, SenderTiming(retime=True, seed=4))
    b, _ = execute(traj, SenderTiming(retime=True, seed=4))
    c, _ = execute(traj, SenderTiming(retime=True, seed=5))
    assert np.array_equal(a.xy, b.xy)
    assert a.duration != c.duration


def test_speed_never_exceeds_the_scaled_cruise_speed() -> None:
    out, ctl = execute(encode([4]), SenderTiming(speed_scale=1.25, retime=True, seed=1))
    v = np.linalg.norm(np.diff(out.xy, axis=0), axis=1) / np.diff(out.t)
    assert v.max() <= 0.15 * 1.25 * ctl.cruise * 1.01


@pytest.mark.parametrize("kw", [{"speed_scale": 0.0}, {"speed_scale": math.nan},
                                {"speed_scale": True}, {"lag": (0.3, 0.1)},
                                {"cruise": (0.0, 1.0)}])
def test_bad_timing_is_refused(kw: dict) -> None:
    with pytest.raises(TimingError):
        SenderTiming(**kw)


def test_a_path_without_segments_cannot_be_retimed() -> None:
    traj = encode([1])
    bare = type(traj)(t=traj.t, xy=traj.xy)
    with pytest.raises(TimingError):
        execute(bare, SenderTiming(speed_scale=0.8))
