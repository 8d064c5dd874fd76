"""Pre-flight refuses what the arm must not do, each with its reason."""

import numpy as np
import pytest
from vbc_ur import kinematics as kin
from vbc_ur.preflight import Limits, PathError, run_preflight
from vbc_ur.window import DEFAULT_WINDOW_POSE, Window, matrix_to_pose


def circle(speed=0.2, r=0.05, duration=2.0):
    t = np.arange(0.0, duration, 0.002)
    om = speed / r
    return t, np.stack([r * np.cos(om * t) - r, r * np.sin(om * t)], axis=1)


def check(report, name):
    return next(c for c in report.checks if c.name == name)


def test_nominal_circle_passes():
    t, xy = circle()
    rep = run_preflight(t, xy, Window.from_pose(DEFAULT_WINDOW_POSE))
    assert rep.ok, rep.format()
    assert rep.branch is not None and np.all(np.isfinite(rep.q))
    assert "all checks passed" in rep.format()


def test_too_fast_path_refused():
    t, xy = circle(speed=0.4)
    rep = run_preflight(t, xy, Window.from_pose(DEFAULT_WINDOW_POSE))
    c = check(rep, "tcp_speed")
    assert not rep.ok and not c.passed
    assert c.value == pytest.approx(0.4, rel=0.01) and "0.250" in c.reason


def test_acceleration_limit():
    t, xy = circle(speed=0.2, r=0.01)  # centripetal 4 m/s^2
    rep = run_preflight(t, xy, Window.from_pose(DEFAULT_WINDOW_POSE))
    assert not check(rep, "tcp_acceleration").passed
    assert check(rep, "tcp_speed").passed


def test_unreachable_window_refused():
    t, xy = circle()
    rep = run_preflight(
        t,
        xy,
        Window.from_pose((0.0, -1.1, 0.45, np.pi / 2, 0, 0)),
        Limits(box_min=(-2, -2, -2), box_max=(2, 2, 2)),
    )
    c = check(rep, "reachable")
    assert not c.passed and "no inverse-kinematics solution" in c.reason


def test_window_outside_safety_box_refused():
    t, xy = circle()
    rep = run_preflight(
        t,
        xy,
        Window.from_pose(DEFAULT_WINDOW_POSE),
        Limits(box_min=(-0.5, -0.5, 0.5), box_max=(0.5, 0.5, 1.0)),
    )
    c = check(rep, "safety_box")
    assert not c.passed and "outside the box" in c.reason


def test_singular_wrist_refused():
    # A window placed where wrist 2 is at 3 degrees: every branch is close to singular.
    q = np.radians([0.0, -100.0, 100.0, -90.0, 3.0, 0.0])
    pose = matrix_to_pose(kin.forward(q))
    t, xy = circle(speed=0.05, r=0.01, duration=0.5)
    rep = run_preflight(t, xy, Window.from_pose(pose), q_start=q)
    c = check(rep, "wrist_singularity")
    assert not c.passed and "sin q5" in c.reason
    assert not rep.ok


def test_q_start_selects_the_robots_branch():
    t, xy = circle()
    win = Window.from_pose(DEFAULT_WINDOW_POSE)
    sols = kin.inverse(win.matrix)
    for k in (0, 1):
        rep = run_preflight(t, xy, win, q_start=sols[k])
        assert np.allclose(rep.q[0], sols[k], atol=1e-6)


def test_bad_paths_raise():
    with pytest.raises(PathError):
        run_preflight(np.array([0.0, 0.0]), np.zeros((2, 2)), Window.from_pose(DEFAULT_WINDOW_POSE))
    with pytest.raises(PathError):
        run_preflight(np.arange(3.0), np.zeros((3, 3)), Window.from_pose(DEFAULT_WINDOW_POSE))
