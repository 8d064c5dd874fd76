"""``sim``: an actuator that executes a session on a model of the UR5e instead of a robot.

It has the UR5e actuator's interface and runs the same pre-flight (so a session the real arm
would refuse is refused here too), then plays the path through a model of ``servoL``
tracking: a critically damped follower whose settling time is the lookahead time, with the TCP
speed and acceleration saturated at the configured limits, stepped at the controller's 500 Hz.
The result is the TCP path a camera would see (lag, rounded corners, overshoot-free stops),
handed on to the camera simulator. It is a motion model, not a dynamics simulation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .preflight import CONTROL_PERIOD, Limits, PreflightError, PreflightReport, run_preflight
from .session_log import ExecutionResult, LogFile, PoseLog
from .window import DEFAULT_WINDOW_POSE, Window


class SimArmActuator:
    """Executes sessions on a UR5e motion model; ``execute(t, xy)`` -> :class:`ExecutionResult`.

    Options mirror :class:`~vbc_ur.actuator.UR5eActuator`: ``window_pose`` (default
    :data:`~vbc_ur.window.DEFAULT_WINDOW_POSE`), ``limits``, ``lookahead_time``, ``log``
    (CSV path), plus ``render`` (a ``render(trajectory, out, **options)`` callable, normally the
    camera simulator's) used by :meth:`send` when ``out`` is given.
    """

    name = "sim"

    def __init__(
        self,
        window_pose: Sequence[float] | str | None = None,
        limits: Limits | None = None,
        lookahead_time: float = 0.1,
        q_start: Sequence[float] | None = None,
        tail: float | None = None,
        log_path: str | Path | None = None,
        render: Any = None,
        log: str | Path | None = None,
        out: str | Path | None = None,
        **_ignored: Any,
    ) -> None:
        if not 0.03 <= lookahead_time <= 0.2:
            raise ValueError(f"lookahead_time must be in [0.03, 0.2] s, got {lookahead_time}")
        self.window = Window.from_pose(
            window_pose if window_pose is not None else DEFAULT_WINDOW_POSE
        )
        self.limits = limits or Limits()
        self.lookahead_time = float(lookahead_time)
        self.q_start = q_start
        self.tail = 3.0 * lookahead_time if tail is None else float(tail)
        self.log_path = log_path or log  # ``log`` is the CLI's --log
        self.render = render
        self.out = out  # the CLI's --out: the rendered video

    def plan(self, t: np.ndarray, xy: np.ndarray) -> PreflightReport:
        """Pre-flight only (``--dry-run``)."""
        return run_preflight(t, xy, self.window, self.limits, q_start=self.q_start)

    def execute(
        self, t: np.ndarray, xy: np.ndarray, log_path: str | Path | None = None
    ) -> ExecutionResult:
        """Refuse (``PreflightError``) or run the session on the model; returns what it did.

        An unwritable ``--log`` is refused (``ValueError``) before anything runs."""
        path = log_path or self.log_path
        target = LogFile(path) if path else None
        try:
            return self._run(t, xy, target)
        finally:
            if target is not None:
                target.close()

    def _run(self, t: np.ndarray, xy: np.ndarray, target: LogFile | None) -> ExecutionResult:
        report = self.plan(t, xy)
        if not report.ok:
            raise PreflightError(report)
        tt, cmd_xy = report.t, self.window.project(report.poses[:, :3])
        act_xy = track(
            cmd_xy,
            CONTROL_PERIOD,
            self.lookahead_time,
            self.limits.max_tcp_speed,
            self.limits.max_tcp_acceleration,
            self.tail,
        )
        t_out = tt[0] + np.arange(len(act_xy)) * CONTROL_PERIOD
        cmd_full = np.concatenate([cmd_xy, np.repeat(cmd_xy[-1:], len(act_xy) - len(cmd_xy), 0)])
        plog = PoseLog.from_arrays(
            t_out - tt[0], t_out, self.window.poses(cmd_full), self.window.poses(act_xy)
        )
        if target is not None:
            target.write(plog)
        lag = float(np.abs(act_xy[: len(cmd_xy)] - cmd_xy).max())
        return ExecutionResult(
            t_out,
            act_xy,
            tt,
            cmd_xy,
            True,
            log=plog,
            info={"max_tracking_error_m": lag, "branch": report.branch},
        )

    def send(
        self,
        trajectory: Any,
        out: str | Path | None = None,
        meta: dict | None = None,
        **render_options: Any,
    ) -> Any:
        """Execute an encoder ``Trajectory``; with ``out`` (or ``--out``) render the video too.

        Returns the executed trajectory (a copy of ``trajectory`` with the executed path), or
        the renderer's result (the simulator's ground truth) when a video is written. The
        renderer is ``render`` if given, else the registered camera simulator for ``mbc``.
        """
        result = self.execute(trajectory.t, trajectory.xy)
        executed = result.as_trajectory(trajectory)
        out = out or self.out
        if out is None:
            return executed
        render = self.render
        if render is None:
            from vbc_core.plugins import get_plugin_manager

            render = get_plugin_manager().simulator_for("mbc").render
        if meta is not None:
            render_options["meta"] = meta
        return render(executed, out, **render_options)


def track(
    target: np.ndarray,
    dt: float,
    lookahead_time: float,
    v_max: float,
    a_max: float,
    tail: float = 0.0,
) -> np.ndarray:
    """Follow ``target`` (N, 2) like a servo loop: critically damped, speed/accel saturated.

    The natural frequency is chosen so the follower settles in about ``lookahead_time``
    (the controller's smoothing horizon). ``tail`` seconds of holding the last target are
    appended so the arm comes to rest. Scalar loop: 500 Hz x a session is a few thousand steps.
    """
    n_tail = int(round(tail / dt))
    omega = 4.0 / lookahead_time
    k_p, k_d = omega * omega, 2.0 * omega
    n = target.shape[0]
    out = np.empty((n + n_tail, 2))
    tx, ty = target[:, 0].tolist(), target[:, 1].tolist()
    px, py = tx[0], ty[0]
    vx = vy = 0.0
    for i in range(n + n_tail):
        j = i if i < n else n - 1
        # Feed-forward of the target velocity keeps the lag small on smooth paths.
        if 0 < j < n - 1 and i < n:
            fx = (tx[j + 1] - tx[j - 1]) / (2 * dt)
            fy = (ty[j + 1] - ty[j - 1]) / (2 * dt)
        else:
            fx = fy = 0.0
        ax = k_p * (tx[j] - px) + k_d * (fx - vx)
        ay = k_p * (ty[j] - py) + k_d * (fy - vy)
        a = math.hypot(ax, ay)
        if a > a_max:
            ax, ay = ax * a_max / a, ay * a_max / a
        vx += ax * dt
        vy += ay * dt
        v = math.hypot(vx, vy)
        if v > v_max:
            vx, vy = vx * v_max / v, vy * v_max / v
        px += vx * dt
        py += vy * dt
        out[i, 0] = px
        out[i, 1] = py
    return out
