"""The sim actuator: same pre-flight as the arm, a servo-tracking motion model."""

import numpy as np
import pytest
from vbc_ur.preflight import PreflightError
from vbc_ur.session_log import LOG_HEADER, read_log_csv
from vbc_ur.sim_actuator import SimArmActuator, track


def square(speed=0.2, side=0.06, accel=1.2):
    """A square stroked with a trapezoidal speed profile, stopping at every corner."""
    corners = np.array([[0, 0], [side, 0], [side, side], [0, side], [0, 0]], float)
    t_acc = speed / accel
    d_acc = 0.5 * accel * t_acc**2
    dur = 2 * t_acc + (side - 2 * d_acc) / speed
    tau = np.arange(0.0, dur, 0.002)
    s = np.where(
        tau < t_acc,
        0.5 * accel * tau**2,
        np.where(
            tau < dur - t_acc, d_acc + speed * (tau - t_acc), side - 0.5 * accel * (dur - tau) ** 2
        ),
    )
    parts = [
        a + (b - a) * (s / side)[:, None] for a, b in zip(corners[:-1], corners[1:], strict=True)
    ]
    xy = np.concatenate(parts + [corners[-1:]])
    return np.arange(len(xy)) * 0.002, xy


def test_executed_path_respects_speed_and_acceleration():
    t, xy = square()
    act = SimArmActuator(limits=None)
    res = act.execute(t, xy)
    assert res.completed
    v = np.linalg.norm(np.diff(res.xy, axis=0), axis=1) / 0.002
    a = np.linalg.norm(np.diff(res.xy, n=2, axis=0), axis=1) / 0.002**2
    assert v.max() <= act.limits.max_tcp_speed + 1e-9
    assert a.max() <= act.limits.max_tcp_acceleration * 1.001
    # The follower lags a little behind the command and ends at rest on the last target.
    err = np.abs(res.xy[: len(xy)] - res.commanded_xy).max()
    assert 1e-5 < err < 0.01
    assert np.allclose(res.xy[-1], xy[-1], atol=2e-4)
    assert np.all(np.diff(res.t) > 0)


def test_smooth_path_is_tracked_closely():
    t = np.arange(0, 2, 0.002)
    xy = np.stack([0.05 * (1 - np.cos(t * 2.0)), 0.05 * (1 - np.cos(t * 2.0))], 1)
    res = SimArmActuator().execute(t, xy)
    assert res.info["max_tracking_error_m"] < 1e-3


def test_refuses_like_the_arm():
    t, xy = square(speed=0.4)
    with pytest.raises(PreflightError, match="tcp_speed"):
        SimArmActuator().execute(t, xy)


def test_log_csv(tmp_path):
    t, xy = square()
    out = tmp_path / "log.csv"
    res = SimArmActuator(log_path=out).execute(t, xy)
    rows = read_log_csv(out)
    assert rows.shape == (len(res.t), len(LOG_HEADER))
    assert np.allclose(
        rows[:, 2:5],
        SimArmActuator().window.poses(
            np.concatenate(
                [res.commanded_xy, np.repeat(res.commanded_xy[-1:], len(res.t) - len(t), 0)]
            )
        )[:, :3],
        atol=1e-6,
    )


def test_track_holds_still_target():
    out = track(np.zeros((100, 2)), 0.002, 0.1, 0.25, 2.5)
    assert np.all(out == 0.0)


def test_send_returns_trajectory_like_copy():
    from dataclasses import dataclass

    @dataclass
    class Traj:
        t: np.ndarray
        xy: np.ndarray
        lvus: tuple = (1, 2)

    t, xy = square()
    got = SimArmActuator().send(Traj(t, xy))
    assert isinstance(got, Traj) and got.lvus == (1, 2) and len(got.t) >= len(t)
    calls = []
    got = SimArmActuator(render=lambda tr, out, **kw: calls.append((tr, out, kw)) or "gt").send(
        Traj(t, xy), out="x.mp4", meta={"text": "hi"}
    )
    assert got == "gt" and calls[0][1] == "x.mp4" and calls[0][2] == {"meta": {"text": "hi"}}
    assert len(calls[0][0].t) >= len(t)
