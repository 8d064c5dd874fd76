"""Rotation vectors and placing the window plane."""

import numpy as np
import pytest
from vbc_ur import window as w


def test_rotvec_round_trip_including_near_pi():
    rng = np.random.default_rng(2)
    axes = rng.normal(size=(100, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.concatenate([rng.uniform(0, np.pi - 1e-3, 97), [0.0, 1e-10, np.pi - 1e-8]])
    for ax, ang in zip(axes, angles, strict=True):
        r = w.rotvec_to_matrix(ax * ang)
        assert np.allclose(r @ r.T, np.eye(3), atol=1e-12)
        assert np.allclose(w.rotvec_to_matrix(w.matrix_to_rotvec(r)), r, atol=1e-6)


def test_pose_matrix_round_trip():
    pose = np.array([0.1, -0.4, 0.3, 0.2, -2.9, 0.4])
    assert np.allclose(w.matrix_to_pose(w.pose_to_matrix(pose)), pose)


def test_default_window_faces_receiver_on_minus_y():
    win = w.Window.from_pose(w.DEFAULT_WINDOW_POSE)
    ex, ey, ez = win.axes
    assert np.allclose(ex, [1, 0, 0]) and np.allclose(ey, [0, 0, 1]) and np.allclose(ez, [0, -1, 0])
    pos = win.positions(np.array([[0.1, 0.0], [0.0, 0.2]]))
    assert np.allclose(pos, [[0.1, -0.45, 0.45], [0.0, -0.45, 0.65]])


def test_poses_keep_orientation_and_project_back():
    win = w.Window.from_pose((0.2, -0.3, 0.5, 0.3, 1.2, -0.4))
    xy = np.random.default_rng(3).uniform(-0.1, 0.1, (50, 2))
    poses = win.poses(xy)
    assert np.allclose(poses[:, 3:], [0.3, 1.2, -0.4])
    assert np.allclose(win.project(poses[:, :3]), xy)
    # Every point is in the plane: no displacement along the normal.
    assert np.allclose((poses[:, :3] - win.centre) @ win.axes[2], 0.0)


def test_parse_pose():
    assert w.parse_pose("0.1,-0.4,0.3,0,3.14,0") == (0.1, -0.4, 0.3, 0.0, 3.14, 0.0)
    with pytest.raises(w.WindowError):
        w.parse_pose("1,2,3")
    with pytest.raises(w.WindowError):
        w.parse_pose("a,b,c,d,e,f")


def test_window_from_pose_text():
    win = w.Window.from_pose("0.1, -0.4, 0.3, 0, 0, 0")
    assert win.pose == (0.1, -0.4, 0.3, 0.0, 0.0, 0.0)
    with pytest.raises(w.WindowError):
        w.Window.from_pose("0.1,-0.4")
