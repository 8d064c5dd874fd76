"""The communication window: a plane in the robot's base frame that faces the receiver.

A window is a UR pose ``x, y, z, rx, ry, rz`` (metres, rotation vector): its origin is the
window centre and its rotation is the tool orientation held for the whole session. The path's
x runs along the pose's x axis (the receiver's right), its y along the pose's y axis (up), and
the pose's z axis points at the receiver. Placing a path therefore keeps the tool orientation
fixed and only translates the TCP inside the plane.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: Dry-run default: 0.45 m in front of the base (-y), 0.45 m up, the tool z axis pointing at a
#: receiver standing on the base's -y side (rotation vector (pi/2, 0, 0)); path x = base +x.
DEFAULT_WINDOW_POSE = (0.0, -0.45, 0.45, np.pi / 2, 0.0, 0.0)


class WindowError(ValueError):
    """Raised for a malformed window pose or path."""


def rotvec_to_matrix(rv: Sequence[float] | np.ndarray) -> np.ndarray:
    """Rodrigues: rotation vector(s) (..., 3) -> rotation matrices (..., 3, 3)."""
    rv = np.asarray(rv, dtype=float)
    theta = np.linalg.norm(rv, axis=-1, keepdims=True)
    safe = np.where(theta < 1e-12, 1.0, theta)
    k = rv / safe
    kx, ky, kz = k[..., 0], k[..., 1], k[..., 2]
    zero = np.zeros_like(kx)
    kmat = np.stack(
        [
            np.stack([zero, -kz, ky], -1),
            np.stack([kz, zero, -kx], -1),
            np.stack([-ky, kx, zero], -1),
        ],
        -2,
    )
    th = theta[..., None]
    eye = np.broadcast_to(np.eye(3), kmat.shape)
    return eye + np.sin(th) * kmat + (1 - np.cos(th)) * (kmat @ kmat)


def matrix_to_rotvec(r: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) -> rotation vector (3,), robust near 0 and pi."""
    r = np.asarray(r, dtype=float)
    cos_t = np.clip((np.trace(r) - 1.0) / 2.0, -1.0, 1.0)
    theta = float(np.arccos(cos_t))
    if theta < 1e-9:
        return np.zeros(3)
    if np.pi - theta < 1e-6:
        # Near pi the antisymmetric part vanishes; take the axis from the symmetric part.
        m = (r + np.eye(3)) / 2.0
        axis = m[int(np.argmax(np.diag(m)))]
        axis = axis / np.linalg.norm(axis)
        return axis * theta
    w = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    return w / (2.0 * np.sin(theta)) * theta


def pose_to_matrix(pose: Sequence[float] | np.ndarray) -> np.ndarray:
    """UR pose ``(x, y, z, rx, ry, rz)`` -> 4x4 homogeneous transform."""
    pose = np.asarray(pose, dtype=float)
    if pose.shape != (6,) or not np.all(np.isfinite(pose)):
        raise WindowError(f"a pose is 6 finite numbers x,y,z,rx,ry,rz; got {pose.tolist()}")
    t = np.eye(4)
    t[:3, :3] = rotvec_to_matrix(pose[3:])
    t[:3, 3] = pose[:3]
    return t


def matrix_to_pose(t: np.ndarray) -> np.ndarray:
    """4x4 homogeneous transform -> UR pose ``(x, y, z, rx, ry, rz)``."""
    return np.concatenate([t[:3, 3], matrix_to_rotvec(t[:3, :3])])


def parse_pose(text: str) -> tuple[float, ...]:
    """Parse ``--window-pose x,y,z,rx,ry,rz`` (commas or spaces)."""
    parts = [p for p in text.replace(",", " ").split() if p]
    try:
        values = tuple(float(p) for p in parts)
    except ValueError as exc:
        raise WindowError(f"bad pose {text!r}: expected six numbers x,y,z,rx,ry,rz") from exc
    if len(values) != 6 or not all(np.isfinite(values)):
        raise WindowError(f"bad pose {text!r}: expected six finite numbers x,y,z,rx,ry,rz")
    return values


@dataclass(frozen=True)
class Window:
    """A window plane: ``pose`` is the centre and the held tool orientation (UR pose)."""

    pose: tuple[float, float, float, float, float, float]

    @classmethod
    def from_pose(cls, pose: Sequence[float] | str) -> Window:
        """From a UR pose, or its ``--window-pose`` text ``x,y,z,rx,ry,rz``."""
        values = parse_pose(pose) if isinstance(pose, str) else tuple(float(v) for v in pose)
        pose_to_matrix(values)  # validates
        return cls(values)  # type: ignore[arg-type]

    @property
    def matrix(self) -> np.ndarray:
        return pose_to_matrix(self.pose)

    @property
    def centre(self) -> np.ndarray:
        return np.asarray(self.pose[:3])

    @property
    def axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Base-frame unit vectors: path x (receiver's right), path y (up), normal (to receiver)."""
        r = rotvec_to_matrix(self.pose[3:])
        return r[:, 0], r[:, 1], r[:, 2]

    def positions(self, xy: np.ndarray) -> np.ndarray:
        """Window-plane path (N, 2) metres -> TCP positions (N, 3) in the base frame."""
        xy = np.asarray(xy, dtype=float)
        if xy.ndim != 2 or xy.shape[1] != 2 or not np.all(np.isfinite(xy)):
            raise WindowError(f"a window path is finite (N, 2) metres, got shape {xy.shape}")
        ex, ey, _ = self.axes
        return self.centre + xy[:, :1] * ex + xy[:, 1:2] * ey

    def poses(self, xy: np.ndarray) -> np.ndarray:
        """UR poses (N, 6) for the path: positions in the plane, orientation held fixed."""
        pos = self.positions(xy)
        rv = np.broadcast_to(np.asarray(self.pose[3:]), pos.shape)
        return np.concatenate([pos, rv], axis=1)

    def matrices(self, xy: np.ndarray) -> np.ndarray:
        """Homogeneous TCP transforms (N, 4, 4) for the path."""
        pos = self.positions(xy)
        out = np.broadcast_to(self.matrix, (pos.shape[0], 4, 4)).copy()
        out[:, :3, 3] = pos
        return out

    def project(self, positions: np.ndarray) -> np.ndarray:
        """Base-frame TCP positions (N, 3) -> window-plane coordinates (N, 2) (drops the normal)."""
        ex, ey, _ = self.axes
        rel = np.asarray(positions, dtype=float) - self.centre
        return np.stack([rel @ ex, rel @ ey], axis=1)
