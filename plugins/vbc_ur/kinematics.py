"""UR5e kinematics from Universal Robots' published DH parameters.

Forward kinematics, the closed-form inverse kinematics with all eight solutions (the standard
spherical-wrist decomposition for the UR family), joint limits and singularity measures. All
functions are vectorised over a leading batch axis because pre-flight runs them on every
waypoint of a 500 Hz path.

Conventions: standard DH, ``T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``; poses are 4x4
homogeneous matrices of the tool flange (or of the TCP when a ``tcp`` offset is given) in the
robot base frame, metres and radians.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .window import pose_to_matrix

#: UR5e DH parameters (Universal Robots, "DH parameters for calculations of kinematics").
UR5E_D = np.array([0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996])
UR5E_A = np.array([0.0, -0.425, -0.3922, 0.0, 0.0, 0.0])
UR5E_ALPHA = np.array([np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0])

#: Joint position limits (rad). The controller allows +-360 deg on every joint; the elbow is
#: limited to +-180 deg here because beyond that the forearm folds into the upper arm.
UR5E_Q_MIN = np.array([-2 * np.pi, -2 * np.pi, -np.pi, -2 * np.pi, -2 * np.pi, -2 * np.pi])
UR5E_Q_MAX = -UR5E_Q_MIN
#: Joint speed limits (rad/s): 180 deg/s on every joint of the UR5e.
UR5E_QD_MAX = np.full(6, np.pi)


class KinematicsError(ValueError):
    """Raised for malformed kinematic input (wrong shapes, non-finite values)."""


@dataclass(frozen=True)
class URModel:
    """A UR arm's DH table and limits; defaults are the UR5e."""

    d: np.ndarray = field(default_factory=UR5E_D.copy)
    a: np.ndarray = field(default_factory=UR5E_A.copy)
    alpha: np.ndarray = field(default_factory=UR5E_ALPHA.copy)
    q_min: np.ndarray = field(default_factory=UR5E_Q_MIN.copy)
    q_max: np.ndarray = field(default_factory=UR5E_Q_MAX.copy)
    qd_max: np.ndarray = field(default_factory=UR5E_QD_MAX.copy)


UR5E = URModel()


def _dh(theta: np.ndarray, d: float, a: float, alpha: float) -> np.ndarray:
    """DH transforms for a batch of joint angles ``theta`` (N,) -> (N, 4, 4)."""
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    out = np.zeros(theta.shape + (4, 4))
    out[..., 0, 0] = ct
    out[..., 0, 1] = -st * ca
    out[..., 0, 2] = st * sa
    out[..., 0, 3] = a * ct
    out[..., 1, 0] = st
    out[..., 1, 1] = ct * ca
    out[..., 1, 2] = -ct * sa
    out[..., 1, 3] = a * st
    out[..., 2, 1] = sa
    out[..., 2, 2] = ca
    out[..., 2, 3] = d
    out[..., 3, 3] = 1.0
    return out


def _inv(t: np.ndarray) -> np.ndarray:
    """Inverse of rigid transforms (..., 4, 4) without a general matrix inverse."""
    out = np.zeros_like(t)
    rt = np.swapaxes(t[..., :3, :3], -1, -2)
    out[..., :3, :3] = rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", rt, t[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def _tcp_matrix(tcp: np.ndarray | None) -> np.ndarray | None:
    if tcp is None:
        return None
    tcp = np.asarray(tcp, dtype=float)
    return tcp if tcp.shape == (4, 4) else pose_to_matrix(tcp)


def forward(q: np.ndarray, tcp: np.ndarray | None = None, model: URModel = UR5E) -> np.ndarray:
    """Flange (or TCP) pose for joint vectors ``q`` (6,) or (N, 6) -> (4, 4) or (N, 4, 4)."""
    q = np.asarray(q, dtype=float)
    single = q.ndim == 1
    q = np.atleast_2d(q)
    if q.shape[-1] != 6 or not np.all(np.isfinite(q)):
        raise KinematicsError(f"joint vectors must be finite with 6 values, got shape {q.shape}")
    t = np.broadcast_to(np.eye(4), (q.shape[0], 4, 4)).copy()
    for i in range(6):
        t = t @ _dh(q[:, i], model.d[i], model.a[i], model.alpha[i])
    tcp_m = _tcp_matrix(tcp)
    if tcp_m is not None:
        t = t @ tcp_m
    return t[0] if single else t


def inverse(pose: np.ndarray, tcp: np.ndarray | None = None, model: URModel = UR5E) -> np.ndarray:
    """All eight closed-form IK solutions for poses (4, 4) or (N, 4, 4) -> (8, 6) or (N, 8, 6).

    Unreachable branches are rows of NaN. Angles are wrapped to (-pi, pi]; callers pick the branch
    and unwrap against a reference (see :func:`nearest_solution`). When the wrist is singular
    (sin q5 = 0) q6 is not determined and is set to 0.
    """
    pose = np.asarray(pose, dtype=float)
    single = pose.ndim == 2
    t06 = pose[None] if single else pose
    if t06.shape[-2:] != (4, 4) or not np.all(np.isfinite(t06)):
        raise KinematicsError(f"poses must be finite 4x4 matrices, got shape {pose.shape}")
    tcp_m = _tcp_matrix(tcp)
    if tcp_m is not None:
        t06 = t06 @ _inv(tcp_m)
    d, a = model.d, model.a
    n = t06.shape[0]
    sol = np.full((n, 8, 6), np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        p05 = t06[:, :3, 3] - d[5] * t06[:, :3, 2]
        r05 = np.hypot(p05[:, 0], p05[:, 1])
        phi1 = np.arctan2(p05[:, 1], p05[:, 0])
        phi2 = np.arccos(d[3] / r05)  # NaN when the wrist centre is inside the d4 cylinder
        t60 = _inv(t06)
        for i1, s1sign in enumerate((1.0, -1.0)):
            q1 = phi1 + s1sign * phi2 + np.pi / 2
            c1, s1 = np.cos(q1), np.sin(q1)
            arg5 = (t06[:, 0, 3] * s1 - t06[:, 1, 3] * c1 - d[3]) / d[5]
            arg5 = np.where(np.abs(arg5) - 1.0 < 1e-9, np.clip(arg5, -1.0, 1.0), np.nan)
            for i5, s5sign in enumerate((1.0, -1.0)):
                q5 = s5sign * np.arccos(arg5)
                s5 = np.sin(q5)
                y6 = (-t60[:, 1, 0] * s1 + t60[:, 1, 1] * c1) / s5
                x6 = (t60[:, 0, 0] * s1 - t60[:, 0, 1] * c1) / s5
                q6 = np.where(np.abs(s5) < 1e-12, 0.0, np.arctan2(y6, x6))
                t01 = _dh(q1, d[0], a[0], model.alpha[0])
                t45 = _dh(q5, d[4], a[4], model.alpha[4])
                t56 = _dh(q6, d[5], a[5], model.alpha[5])
                t14 = _inv(t01) @ t06 @ _inv(t45 @ t56)
                # Joints 2-4 are parallel: frame 4's origin lies in frame 1's x-y plane.
                px, py = t14[:, 0, 3], t14[:, 1, 3]
                c3 = (px**2 + py**2 - a[1] ** 2 - a[2] ** 2) / (2 * a[1] * a[2])
                c3 = np.where(np.abs(c3) - 1.0 < 1e-9, np.clip(c3, -1.0, 1.0), np.nan)
                for i3, s3sign in enumerate((1.0, -1.0)):
                    q3 = s3sign * np.arccos(c3)
                    q2 = np.arctan2(py, px) - np.arctan2(
                        a[2] * np.sin(q3), a[1] + a[2] * np.cos(q3)
                    )
                    t12 = _dh(q2, d[1], a[1], model.alpha[1])
                    t23 = _dh(q3, d[2], a[2], model.alpha[2])
                    t34 = _inv(t12 @ t23) @ t14
                    q4 = np.arctan2(t34[:, 1, 0], t34[:, 0, 0])
                    k = i1 * 4 + i5 * 2 + i3
                    sol[:, k] = np.stack([q1, q2, q3, q4, q5, q6], axis=-1)
    sol = np.angle(np.exp(1j * sol))  # wrap to (-pi, pi]; NaN stays NaN
    sol[~np.all(np.isfinite(sol), axis=-1)] = np.nan  # a branch is whole or absent
    return sol[0] if single else sol


def nearest_solution(solutions: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
    """The solution (8, 6) closest to ``q_ref``, each joint shifted by 2*pi k towards it.

    Returns NaNs when no branch exists.
    """
    q_ref = np.asarray(q_ref, dtype=float)
    shifted = solutions + 2 * np.pi * np.round((q_ref - solutions) / (2 * np.pi))
    dist = np.where(np.isnan(shifted), np.inf, np.abs(shifted - q_ref)).max(axis=-1)
    best = int(np.argmin(dist))
    return shifted[best] if np.isfinite(dist[best]) else np.full(6, np.nan)


def track_path(
    poses: np.ndarray, q_start: np.ndarray, tcp: np.ndarray | None = None, model: URModel = UR5E
) -> np.ndarray:
    """Joint path (N, 6) following poses (N, 4, 4), always taking the branch nearest the last.

    Rows are NaN from the first pose that has no solution. This is what a servo loop that
    stays on one configuration does, so its continuity and limits are what pre-flight checks.
    """
    sols = inverse(poses, tcp=tcp, model=model)
    out = np.full((sols.shape[0], 6), np.nan)
    q_prev = np.asarray(q_start, dtype=float)
    for i in range(sols.shape[0]):
        q = nearest_solution(sols[i], q_prev)
        if np.isnan(q[0]):
            break
        out[i] = q
        q_prev = q
    return out


def wrist_singularity(q: np.ndarray) -> np.ndarray:
    """|sin q5|: 0 when wrist 1 and wrist 3 axes align (the wrist loses a degree of freedom)."""
    return np.abs(np.sin(np.asarray(q, dtype=float)[..., 4]))


def elbow_singularity(q: np.ndarray) -> np.ndarray:
    """|sin q3|: 0 when the arm is fully stretched or folded."""
    return np.abs(np.sin(np.asarray(q, dtype=float)[..., 2]))


def shoulder_singularity(q: np.ndarray, model: URModel = UR5E) -> np.ndarray:
    """Horizontal distance (m) of the wrist centre from the d4 cylinder around the base axis.

    Near zero the base joint must spin fast for small Cartesian moves.
    """
    t = forward(np.atleast_2d(q), model=model)
    p05 = t[:, :3, 3] - model.d[5] * t[:, :3, 2]
    r = np.hypot(p05[:, 0], p05[:, 1]) - model.d[3]
    return r if np.ndim(q) > 1 else r[0]


def within_limits(q: np.ndarray, model: URModel = UR5E) -> np.ndarray:
    """True per row where every joint is inside the model's position limits."""
    q = np.asarray(q, dtype=float)
    return np.all((q >= model.q_min) & (q <= model.q_max), axis=-1)
