"""Pre-flight: the checks a session must pass before the arm may move.

Every check yields a :class:`Check` with pass/fail, the measured value, the limit and a
one-line reason, so ``--dry-run`` can print them and a refusal can say exactly why. The checks
run vectorised over the whole 500 Hz path: kinematic reachability (analytic IK on every
waypoint), joint limits, joint speed along the branch a servo loop would stay on (this also
catches branch flips), wrist and elbow singularity margins, TCP speed and acceleration, and a
safety box around the window.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from . import kinematics as kin
from .window import Window

#: The controller's servo period on e-Series (500 Hz).
CONTROL_PERIOD = 0.002


class PreflightError(RuntimeError):
    """A session was refused before any motion; ``report`` says which checks failed."""

    def __init__(self, report: PreflightReport) -> None:
        self.report = report
        failed = "; ".join(f"{c.name}: {c.reason}" for c in report.checks if not c.passed)
        super().__init__(f"pre-flight refused the session ({failed})")


class PathError(ValueError):
    """A timed path that cannot be a trajectory (shapes, non-finite, time not increasing)."""


@dataclass(frozen=True)
class Limits:
    """Configurable motion limits. Defaults are conservative for a desk-side demonstration."""

    max_tcp_speed: float = 0.25  # m/s
    max_tcp_acceleration: float = 2.5  # m/s^2
    #: Safety box (base frame, metres): the window path must stay inside it.
    box_min: tuple[float, float, float] = (-0.75, -0.75, 0.05)
    box_max: tuple[float, float, float] = (0.75, 0.75, 1.0)
    #: Minimum |sin q5| (wrist) and |sin q3| (elbow) along the path.
    min_wrist_sin: float = 0.12
    min_elbow_sin: float = 0.05
    #: Fraction of the joint speed limits the path may use.
    joint_speed_fraction: float = 0.5

    def __post_init__(self) -> None:
        if self.max_tcp_speed <= 0 or self.max_tcp_acceleration <= 0:
            raise ValueError("TCP speed and acceleration limits must be positive")
        if any(lo >= hi for lo, hi in zip(self.box_min, self.box_max, strict=True)):
            raise ValueError(f"empty safety box {self.box_min} .. {self.box_max}")


@dataclass(frozen=True)
class Check:
    name: str
    passed: bool
    reason: str
    value: float | None = None
    limit: float | None = None


@dataclass
class PreflightReport:
    """The outcome of pre-flight plus what was planned (joint path, branch)."""

    checks: list[Check]
    t: np.ndarray
    poses: np.ndarray  # (N, 6) commanded TCP poses
    q: np.ndarray  # (N, 6) joint path on the chosen branch (NaN where unreachable)
    branch: int | None
    window: Window
    extra: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return all(c.passed for c in self.checks)

    def failed(self) -> list[Check]:
        return [c for c in self.checks if not c.passed]

    def to_json(self) -> dict:
        """The plan and every check, JSON-ready (what ``vbc send --dry-run`` prints)."""
        return {
            "ok": self.ok,
            "window_pose": list(self.window.pose),
            "waypoints": int(len(self.t)),
            "duration_s": float(self.t[-1] - self.t[0]) if len(self.t) else 0.0,
            "ik_branch": self.branch,
            "start_joints_deg": (
                np.degrees(self.q[0]).round(3).tolist()
                if len(self.q) and np.all(np.isfinite(self.q[0]))
                else None
            ),
            "checks": [
                {
                    "name": c.name,
                    "passed": c.passed,
                    "reason": c.reason,
                    "value": c.value,
                    "limit": c.limit,
                }
                for c in self.checks
            ],
        }

    def format(self) -> str:
        """Human-readable plan and checks for ``--dry-run``."""
        p = self.window.pose
        lines = [
            f"window pose (base frame): {', '.join(f'{v:.4f}' for v in p)}",
            f"waypoints: {len(self.t)} over {self.t[-1] - self.t[0]:.3f} s"
            f" at {1.0 / CONTROL_PERIOD:.0f} Hz",
            f"IK branch: {self.branch if self.branch is not None else 'none'}",
        ]
        if len(self.q) and np.all(np.isfinite(self.q[0])):
            lines.append(
                "start joints (deg): " + ", ".join(f"{v:.1f}" for v in np.degrees(self.q[0]))
            )
        for c in self.checks:
            lines.append(f"[{'PASS' if c.passed else 'FAIL'}] {c.name}: {c.reason}")
        lines.append("pre-flight: " + ("all checks passed" if self.ok else "REFUSED"))
        return "\n".join(lines)


def resample(
    t: np.ndarray, xy: np.ndarray, period: float = CONTROL_PERIOD
) -> tuple[np.ndarray, np.ndarray]:
    """Validate a timed path and resample it on the controller's clock (linear interpolation)."""
    t = np.asarray(t, dtype=float)
    xy = np.asarray(xy, dtype=float)
    if t.ndim != 1 or xy.shape != (t.shape[0], 2):
        raise PathError(f"a path is t (N,) and xy (N, 2); got {t.shape} and {xy.shape}")
    if t.shape[0] < 2:
        raise PathError("a path needs at least two samples")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(xy))):
        raise PathError("the path contains non-finite values")
    if np.any(np.diff(t) <= 0):
        raise PathError("path time must be strictly increasing")
    n = int(np.floor((t[-1] - t[0]) / period + 1e-9)) + 1
    tt = t[0] + np.arange(n) * period
    out = np.empty((n, 2))
    out[:, 0] = np.interp(tt, t, xy[:, 0])
    out[:, 1] = np.interp(tt, t, xy[:, 1])
    return tt, out


def _derivatives(t: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    v = np.gradient(p, t, axis=0)
    a = np.gradient(v, t, axis=0)
    return np.linalg.norm(v, axis=1), np.linalg.norm(a, axis=1)


def _branch_path(sols: np.ndarray, k: int, q_ref: np.ndarray | None) -> np.ndarray:
    """Joint path on IK branch ``k``, unwrapped in time and shifted next to ``q_ref``."""
    q = sols[:, k, :]
    bad = ~np.all(np.isfinite(q), axis=1)
    if bad.any():
        q = q.copy()
        q[np.argmax(bad) :] = np.nan
    good = ~np.isnan(q[:, 0])
    if good.any():
        last = int(np.argmin(good)) if not good.all() else len(good)
        q[:last] = np.unwrap(q[:last], axis=0)
        if q_ref is not None:
            q[:last] += 2 * np.pi * np.round((q_ref - q[0]) / (2 * np.pi))
    return q


def run_preflight(
    t: np.ndarray,
    xy: np.ndarray,
    window: Window,
    limits: Limits | None = None,
    q_start: Sequence[float] | None = None,
    tcp: Sequence[float] | None = None,
    model: kin.URModel = kin.UR5E,
) -> PreflightReport:
    """Check a window-plane path; never raises for a bad plan, the report says what failed.

    ``q_start`` (the robot's current joints) selects the IK branch the controller will stay
    on; without it (dry run) every branch is tried and the one with the widest margins wins.
    """
    limits = limits or Limits()
    tt, pxy = resample(t, xy)
    poses = window.poses(pxy)
    mats = window.matrices(pxy)
    tcp_arr = None if tcp is None else np.asarray(tcp, dtype=float)
    checks: list[Check] = []

    # TCP speed and acceleration (window-plane path; orientation is constant).
    speed, acc = _derivatives(tt, poses[:, :3])
    vmax, amax = float(speed.max()), float(acc.max())
    over = ""
    if vmax > limits.max_tcp_speed + 1e-9:
        over = f", first exceeded at t={tt[int(np.argmax(speed > limits.max_tcp_speed))]:.3f} s"
    checks.append(
        Check(
            "tcp_speed",
            vmax <= limits.max_tcp_speed + 1e-9,
            f"max {vmax:.3f} m/s (limit {limits.max_tcp_speed:.3f} m/s)" + over,
            vmax,
            limits.max_tcp_speed,
        )
    )
    checks.append(
        Check(
            "tcp_acceleration",
            amax <= limits.max_tcp_acceleration + 1e-9,
            f"max {amax:.3f} m/s^2 (limit {limits.max_tcp_acceleration:.3f} m/s^2)",
            amax,
            limits.max_tcp_acceleration,
        )
    )

    # Safety box.
    lo, hi = np.asarray(limits.box_min), np.asarray(limits.box_max)
    box = f"({', '.join(f'{v:g}' for v in lo)}) .. ({', '.join(f'{v:g}' for v in hi)}) m"
    pos = poses[:, :3]
    outside = np.any((pos < lo) | (pos > hi), axis=1)
    if outside.any():
        i = int(np.argmax(outside))
        reason = (
            f"waypoint {i} at ({pos[i, 0]:.3f}, {pos[i, 1]:.3f}, {pos[i, 2]:.3f}) m is"
            f" outside the box {box}"
        )
    else:
        reason = f"path inside the box {box}"
    checks.append(Check("safety_box", not outside.any(), reason))

    # Kinematics: all branches on all waypoints, then pick one.
    sols = kin.inverse(mats, tcp=tcp_arr, model=model)
    reachable = np.any(np.all(np.isfinite(sols), axis=2), axis=1)
    if not reachable.all():
        i = int(np.argmax(~reachable))
        checks.append(
            Check(
                "reachable",
                False,
                f"waypoint {i} (t={tt[i]:.3f} s, pose {np.round(poses[i], 4).tolist()}) has no"
                " inverse-kinematics solution",
            )
        )
        q = np.full((len(tt), 6), np.nan)
        return PreflightReport(checks, tt, poses, q, None, window)
    checks.append(Check("reachable", True, f"all {len(tt)} waypoints have IK solutions"))

    q_ref = None if q_start is None else np.asarray(q_start, dtype=float)
    if q_ref is not None:
        first = kin.nearest_solution(sols[0], q_ref)
        shifted = sols[0] + 2 * np.pi * np.round((q_ref - sols[0]) / (2 * np.pi))
        err = np.where(np.isnan(shifted), np.inf, np.abs(shifted - first)).max(axis=1)
        candidates = [int(np.argmin(err))]
    else:
        candidates = list(range(8))

    qd_lim = model.qd_max * limits.joint_speed_fraction
    best: tuple[float, int, list[Check], np.ndarray] | None = None
    for k in candidates:
        q = _branch_path(sols, k, q_ref)
        if np.isnan(q).any():
            continue
        branch_checks = _joint_checks(tt, q, model, limits, qd_lim)
        n_pass = sum(c.passed for c in branch_checks)
        margin = float(min(kin.wrist_singularity(q).min(), 1.0))
        # Prefer the usual "shoulder up" configuration (upper arm above horizontal).
        shoulder_up = 1.0 if -np.pi <= q[0, 1] <= 0.0 else 0.0
        score = n_pass * 10.0 + 2.0 * shoulder_up + margin
        if best is None or score > best[0]:
            best = (score, k, branch_checks, q)
    if best is None:
        checks.append(Check("branch", False, "no IK branch is continuous along the whole path"))
        return PreflightReport(checks, tt, poses, np.full((len(tt), 6), np.nan), None, window)
    _, k, branch_checks, q = best
    checks.extend(branch_checks)
    return PreflightReport(checks, tt, poses, q, k, window)


def _joint_checks(
    t: np.ndarray, q: np.ndarray, model: kin.URModel, limits: Limits, qd_lim: np.ndarray
) -> list[Check]:
    out: list[Check] = []
    inside = kin.within_limits(q, model)
    if inside.all():
        out.append(Check("joint_limits", True, "all joints inside their limits"))
    else:
        i = int(np.argmax(~inside))
        j = int(np.argmax((q[i] < model.q_min) | (q[i] > model.q_max)))
        out.append(
            Check(
                "joint_limits",
                False,
                f"joint {j + 1} at {np.degrees(q[i, j]):.1f} deg at t={t[i]:.3f} s"
                " is outside its limits",
            )
        )
    qd = np.abs(np.diff(q, axis=0)) / np.diff(t)[:, None]
    ratio = (qd / qd_lim).max(axis=1) if len(qd) else np.zeros(1)
    worst = float(ratio.max())
    if worst <= 1.0:
        out.append(
            Check(
                "joint_speed",
                True,
                f"peak joint speed {100 * worst * limits.joint_speed_fraction:.0f}%"
                " of the joint limits",
                worst,
                1.0,
            )
        )
    else:
        i = int(np.argmax(ratio))
        j = int(np.argmax(qd[i] / qd_lim))
        out.append(
            Check(
                "joint_speed",
                False,
                f"joint {j + 1} would need {np.degrees(qd[i, j]):.0f} deg/s at"
                f" t={t[i]:.3f} s (allowed {np.degrees(qd_lim[j]):.0f} deg/s;"
                " a branch flip or a singularity)",
                worst,
                1.0,
            )
        )
    ws = kin.wrist_singularity(q)
    wmin = float(ws.min())
    i = int(np.argmin(ws))
    out.append(
        Check(
            "wrist_singularity",
            wmin >= limits.min_wrist_sin,
            f"min |sin q5| = {wmin:.3f} at t={t[i]:.3f} s (need >= {limits.min_wrist_sin:.3f})",
            wmin,
            limits.min_wrist_sin,
        )
    )
    es = kin.elbow_singularity(q)
    emin = float(es.min())
    out.append(
        Check(
            "elbow_singularity",
            emin >= limits.min_elbow_sin,
            f"min |sin q3| = {emin:.3f} (need >= {limits.min_elbow_sin:.3f}; near 0 the arm is"
            " stretched to its reach)",
            emin,
            limits.min_elbow_sin,
        )
    )
    return out
