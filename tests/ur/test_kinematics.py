"""UR5e forward/inverse kinematics against the DH table and each other."""

import numpy as np
import pytest
from vbc_ur import kinematics as kin


def test_zero_pose_matches_dh_table():
    # All joints at zero: the arm lies along -x; flange at (a2 + a3, -(d4 + d6), d1 - d5).
    t = kin.forward(np.zeros(6))
    d, a = kin.UR5E_D, kin.UR5E_A
    assert np.allclose(t[:3, 3], [a[1] + a[2], -(d[3] + d[5]), d[0] - d[4]])
    assert np.allclose(t[:3, 3], [-0.8172, -0.2329, 0.0628])
    # Flange z axis points along -y at zero.
    assert np.allclose(t[:3, 2], [0.0, -1.0, 0.0])


def test_upright_pose():
    # Shoulder -90 deg: upper arm and forearm straight up; height d1 - a2 - a3 (+ d5 for wrist).
    t = kin.forward(np.array([0.0, -np.pi / 2, 0.0, -np.pi / 2, 0.0, 0.0]))
    assert t[2, 3] == pytest.approx(0.1625 + 0.425 + 0.3922 + 0.0997, abs=1e-9)


def test_inverse_round_trip_all_solutions():
    rng = np.random.default_rng(1)
    q = rng.uniform(-np.pi, np.pi, (300, 6))
    poses = kin.forward(q)
    sols = kin.inverse(poses)
    assert sols.shape == (300, 8, 6)
    for i in range(300):
        ok = np.all(np.isfinite(sols[i]), axis=1)
        assert ok.sum() >= 2
        assert np.allclose(kin.forward(sols[i][ok]), poses[i], atol=1e-9)
        assert np.allclose(kin.nearest_solution(sols[i], q[i]), q[i], atol=1e-9)


def test_generic_pose_has_eight_distinct_solutions():
    q = np.radians([30.0, -100.0, 80.0, -60.0, 70.0, 20.0])
    sols = kin.inverse(kin.forward(q))
    assert np.all(np.isfinite(sols))
    assert len({tuple(np.round(s, 6)) for s in sols}) == 8


def test_tcp_offset_round_trip():
    tcp = np.array([0.0, 0.0, 0.15, 0.0, 0.0, 0.0])
    q = np.radians([10.0, -80.0, 90.0, -100.0, -60.0, 5.0])
    t = kin.forward(q, tcp=tcp)
    assert np.allclose(t[:3, 3] - kin.forward(q)[:3, 3], 0.15 * t[:3, 2])
    assert np.allclose(kin.nearest_solution(kin.inverse(t, tcp=tcp), q), q, atol=1e-9)


def test_unreachable_pose_has_no_solution():
    t = np.eye(4)
    t[:3, 3] = [1.5, 0.0, 0.3]
    assert np.all(np.isnan(kin.inverse(t)))


def test_limits_and_singularity_measures():
    q = np.radians([0.0, -90.0, 200.0, 0.0, 0.0, 0.0])
    assert not kin.within_limits(q)  # elbow beyond 180 deg
    assert kin.within_limits(np.zeros(6))
    assert kin.wrist_singularity(np.zeros(6)) == pytest.approx(0.0)
    assert kin.wrist_singularity(np.radians([0, 0, 0, 0, 90, 0])) == pytest.approx(1.0)
    assert kin.elbow_singularity(np.zeros(6)) == pytest.approx(0.0)


def test_bad_input_raises():
    with pytest.raises(kin.KinematicsError):
        kin.forward(np.zeros(5))
    with pytest.raises(kin.KinematicsError):
        kin.inverse(np.full((4, 4), np.nan))
