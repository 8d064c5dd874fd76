"""The UR5e session on the ``ur_rtde`` client, in the calling process (:class:`RTDEActuator`).

vbc runs this only in a child process (:class:`vbc_ur.ur5e.UR5eActuator`, what ``vbc send
--actuator ur5e`` uses): a process that has loaded ur_rtde's native modules depends on their
threads to exit, and their constructors hold the interpreter lock while they wait for the
controller, so only another process can bound them.

Default motion mode is ``servo``: the 500 Hz path is streamed with ``servoL`` at the
controller's own rate (``initPeriod``/``waitPeriod``), so every sample's time is honoured and
the commanded and actual poses can be logged per period. The alternative ``path`` mode sends
one blended ``moveL(path)`` for the whole session (never one call per symbol: each call
restarts the control script); its timing is the controller's blend planner's, not ours, which
is why it is not the default.

Safety: nothing moves until pre-flight passes; before and during motion the gates check the
connection, that the control script runs, that the safety mode is normal and the robot is not
protectively or emergency stopped. Any failure, Ctrl-C or exception stops the arm (``servoStop``
or ``stopL``, then ``stopScript``) and the result says where in the session it stopped. Blocking
client calls run in a worker thread with a timeout, a dead connection is never commanded (it is
checked and ``reconnect()``-ed explicitly before motion), and the servo loop arms the
controller's RTDE watchdog so the arm stops by itself if this process stalls. The pose log is
returned in the result; writing ``--log`` is the caller's job.
"""

from __future__ import annotations

import concurrent.futures as cf
import importlib
import logging
import queue
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import numpy as np

from . import kinematics as kin
from .preflight import CONTROL_PERIOD, Limits, PreflightError, PreflightReport, run_preflight
from .session_log import ExecutionResult, PoseLog
from .window import DEFAULT_WINDOW_POSE, Window, pose_to_matrix

log = logging.getLogger(__name__)

T = TypeVar("T")

SAFETY_MODE_NORMAL = 1
SAFETY_MODE_NAMES = {
    1: "NORMAL",
    2: "REDUCED",
    3: "PROTECTIVE_STOP",
    4: "RECOVERY",
    5: "SAFEGUARD_STOP",
    6: "SYSTEM_EMERGENCY_STOP",
    7: "ROBOT_EMERGENCY_STOP",
    8: "VIOLATION",
    9: "FAULT",
    10: "VALIDATE_JOINT_ID",
    11: "UNDEFINED_SAFETY_MODE",
    12: "AUTOMATIC_MODE_SAFEGUARD_STOP",
    13: "SYSTEM_THREE_POSITION_ENABLING_STOP",
}
# safety_status_bits: 2 protective stop, 4 safeguard, 5/6/7 emergency, 8 violation, 9 fault.
_BAD_SAFETY_BITS = {
    2: "protective stop",
    4: "safeguard stop",
    5: "system emergency stop",
    6: "robot emergency stop",
    7: "emergency stop",
    8: "safety violation",
    9: "safety fault",
}
UR_CLIENT_VERSION = "1.6.5"


class URClientMissing(RuntimeError):
    """``ur_rtde`` is not installed (``pip install 'vbc[ur]'``)."""


class URConnectionError(RuntimeError):
    """The controller could not be reached, or stopped answering within the timeout."""


class SafetyGateError(RuntimeError):
    """A safety gate failed before motion (program not running, protective stop, ...)."""


def import_rtde() -> tuple[Any, Any]:
    """The ``rtde_control`` and ``rtde_receive`` modules, imported on first use."""
    try:
        return importlib.import_module("rtde_control"), importlib.import_module("rtde_receive")
    except ImportError as exc:
        raise URClientMissing(
            "the ur5e actuator needs ur_rtde"
            f" (pip install 'vbc[ur]' or ur-rtde=={UR_CLIENT_VERSION})"
        ) from exc


class _Bounded:
    """Runs blocking client calls on one worker thread and gives up after a timeout.

    A hung call cannot be killed, but the session can stop waiting, report, and never issue
    another motion command on that connection. The worker is a daemon thread of its own, not a
    ``ThreadPoolExecutor``: the executor's exit hook joins its workers, so one call hung in the
    client (a frozen controller) kept the process from ever exiting after it had reported.
    """

    def __init__(self) -> None:
        self._jobs: queue.SimpleQueue[tuple[cf.Future, Callable[..., Any], tuple] | None] = (
            queue.SimpleQueue()
        )
        self._worker = threading.Thread(target=self._run, name="ur-rtde", daemon=True)
        self._worker.start()
        self.hung = False

    def _run(self) -> None:
        while (job := self._jobs.get()) is not None:
            fut, fn, args = job
            if not fut.set_running_or_notify_cancel():
                continue
            try:
                fut.set_result(fn(*args))
            except BaseException as exc:  # noqa: BLE001 - handed to the waiting caller
                fut.set_exception(exc)

    def call(self, what: str, timeout: float, fn: Callable[..., T], *args: Any) -> T:
        if self.hung:
            raise URConnectionError(f"{what}: an earlier call to the controller never returned")
        fut: cf.Future[T] = cf.Future()
        self._jobs.put((fut, fn, args))
        try:
            return fut.result(timeout=timeout)
        except cf.TimeoutError:
            self.hung = True
            fut.cancel()
            raise URConnectionError(
                f"{what}: no answer from the controller within {timeout:g} s"
            ) from None

    def close(self) -> None:
        """End the worker; after a hung call it is left behind (a daemon, never joined)."""
        self._jobs.put(None)
        if not self.hung:
            self._worker.join()


class RTDEActuator:
    """Sends sessions to a UR5e: ``execute(t, xy)`` -> :class:`ExecutionResult`.

    ``window_pose`` (x, y, z, rx, ry, rz in the base frame) places the window; by default the
    current TCP pose does (for ``--dry-run`` without a robot: :data:`DEFAULT_WINDOW_POSE`).
    Constructing one validates every option and loads nothing; ``on_stage(name)`` is called
    before each client constructor (``"receive"``, ``"control"``: from then on a control
    script may run on the controller) and once both are up (``"connected"``).
    """

    def __init__(
        self,
        host: str | None = None,
        window_pose: Sequence[float] | str | None = None,
        limits: Limits | None = None,
        mode: str = "servo",
        lookahead_time: float = 0.1,
        gain: float = 300.0,
        approach_speed: float = 0.1,
        approach_acceleration: float = 0.5,
        watchdog_hz: float = 10.0,
        connect_timeout: float = 10.0,
        call_timeout: float = 1.0,
        stale_timeout: float = 0.1,
        dry_run: bool = False,
        on_stage: Callable[[str], None] | None = None,
        **_ignored: Any,
    ) -> None:
        if mode not in ("servo", "path"):
            raise ValueError(f"mode must be 'servo' or 'path', got {mode!r}")
        if not 0.03 <= lookahead_time <= 0.2:
            raise ValueError(f"lookahead_time must be in [0.03, 0.2] s, got {lookahead_time}")
        if not 100 <= gain <= 2000:
            raise ValueError(f"gain must be in [100, 2000], got {gain}")
        if not dry_run and not host:
            raise ValueError("the ur5e actuator needs --host (or --dry-run)")
        self.host = host
        # Validate --window-pose now, not when the arm is about to move.
        self.window_pose = None if window_pose is None else Window.from_pose(window_pose).pose
        self.limits = limits or Limits()
        self.mode = mode
        self.lookahead_time = float(lookahead_time)
        self.gain = float(gain)
        self.approach_speed = float(approach_speed)
        self.approach_acceleration = float(approach_acceleration)
        self.watchdog_hz = float(watchdog_hz)
        self.connect_timeout = float(connect_timeout)
        self.call_timeout = float(call_timeout)
        self.stale_timeout = float(stale_timeout)
        self._last_ts = float("nan")
        self._last_ts_change = 0.0
        self.dry_run = dry_run
        self._on_stage = on_stage or (lambda _stage: None)
        self._rc: Any = None
        self._rr: Any = None
        self._calls: _Bounded | None = None
        self._interrupt = threading.Event()
        self._skipped: dict[str, Any] = {}
        self._stops: dict[str, bool] = {}
        self._approaching = False

    # -- connection ----------------------------------------------------------------------------

    def connect(self) -> None:
        """Open the receive then the control interface (uploads ur_rtde's control script)."""
        if self._rc is not None:
            return
        rtde_control, rtde_receive = import_rtde()
        self._calls = _Bounded()
        try:
            self._on_stage("receive")
            self._rr = self._calls.call(
                "connect (receive)",
                self.connect_timeout,
                rtde_receive.RTDEReceiveInterface,
                self.host,
                1.0 / CONTROL_PERIOD,
            )
            # Refuse early, with the real reason: the control interface would otherwise upload
            # its script and wait for a handshake a stopped robot never gives.
            why = self._calls.call("safety state", self.call_timeout, self._safety_reason)
            if why:
                raise SafetyGateError(f"no motion: {why}")
            self._on_stage("control")
            self._rc = self._calls.call(
                "connect (control)",
                self.connect_timeout,
                rtde_control.RTDEControlInterface,
                self.host,
                1.0 / CONTROL_PERIOD,
            )
            self._on_stage("connected")
        except (URConnectionError, SafetyGateError):
            raise
        except RuntimeError as exc:
            raise URConnectionError(
                f"cannot connect to the UR controller at {self.host}: {exc}"
            ) from exc

    def close(self) -> None:
        """Disconnect both interfaces (best effort, in parallel, bounded by ``call_timeout``).

        Each ``disconnect`` of ur_rtde 1.6.5 waits about 0.5 s; after a hung call nothing is
        sent at all.
        """
        calls = self._calls
        if calls is not None and not calls.hung:
            threads = [
                threading.Thread(target=_quiet_disconnect, args=(obj,), daemon=True)
                for obj in (self._rc, self._rr)
                if obj is not None
            ]
            for th in threads:
                th.start()
            deadline = time.monotonic() + self.call_timeout
            for th in threads:
                th.join(max(0.0, deadline - time.monotonic()))
        if calls is not None:
            calls.close()
        self._rc = self._rr = self._calls = None

    def __enter__(self) -> RTDEActuator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def interrupt(self) -> None:
        """Ask a running session to stop (thread-safe; what Ctrl-C does). It stays asked until
        :meth:`clear_interrupt`, so an interrupt that arrives while a session is being set up
        (connecting, pre-flight) refuses its motion instead of being forgotten."""
        self._interrupt.set()

    def clear_interrupt(self) -> None:
        """Before a new session: forget an earlier :meth:`interrupt`."""
        self._interrupt.clear()

    def _refuse_if_interrupted(self) -> None:
        if self._interrupt.is_set():
            raise SafetyGateError("no motion: interrupted")

    # -- planning ------------------------------------------------------------------------------

    def window(self) -> Window:
        if self.window_pose is not None:
            return Window.from_pose(self.window_pose)
        if self.dry_run or self._rr is None:
            return Window.from_pose(DEFAULT_WINDOW_POSE)
        pose = self._call("read TCP pose", self._rr.getActualTCPPose)
        return Window.from_pose(pose)

    def plan(self, t: np.ndarray, xy: np.ndarray) -> PreflightReport:
        """Pre-flight for the path; with a robot connected it uses the actual joints and TCP."""
        q_start = tcp = None
        if not self.dry_run:
            self.connect()
            q_start = self._call("read joints", self._rr.getActualQ)
            # TCP poses include the robot's configured tool offset; the IK must use it too.
            tcp = self._call("read TCP offset", self._rc.getTCPOffset)
        return run_preflight(t, xy, self.window(), self.limits, q_start=q_start, tcp=tcp)

    # -- gates ---------------------------------------------------------------------------------

    def _call(self, what: str, fn: Callable[..., T], *args: Any, timeout: float | None = None) -> T:
        assert self._calls is not None
        return self._calls.call(what, timeout or self.call_timeout, fn, *args)

    def gate(self) -> str | None:
        """None when motion is allowed, else the reason it is not (one short phrase)."""
        rc, rr = self._rc, self._rr
        if rc is None or rr is None:
            return "not connected"
        if not rr.isConnected() or not rc.isConnected():
            return "connection to the controller lost"
        # A hung controller keeps the socket open but its clock stops: catch that long before
        # the client's own receive timeout.
        ts, now = float(rr.getTimestamp()), time.monotonic()
        if ts != self._last_ts:
            self._last_ts, self._last_ts_change = ts, now
        elif now - self._last_ts_change > self.stale_timeout:
            return f"no fresh data from the controller for {now - self._last_ts_change:.2f} s"
        why = self._safety_reason()
        if why:
            return why
        if not rc.isProgramRunning():
            return "the control script is not running"
        return None

    def _safety_reason(self) -> str | None:
        """From the receive interface: None in normal safety mode, else what is wrong."""
        rr = self._rr
        mode = int(rr.getSafetyMode())
        if mode != SAFETY_MODE_NORMAL:
            return f"safety mode {SAFETY_MODE_NAMES.get(mode, mode)}"
        bits = int(rr.getSafetyStatusBits())
        for bit, why in _BAD_SAFETY_BITS.items():
            if bits & (1 << bit):
                return why
        return None

    def _ensure_ready(self) -> None:
        """Before motion: reconnect explicitly if needed, then every gate must pass."""
        if not self._call("check connection", self._rc.isConnected):
            log.warning("control connection down; reconnecting before any motion")
            self._call("reconnect", self._rc.reconnect, timeout=self.connect_timeout)
        if not self._call("check connection", self._rr.isConnected):
            self._call("reconnect", self._rr.reconnect, timeout=self.connect_timeout)
        self._last_ts, self._last_ts_change = float("nan"), time.monotonic()
        reason = self._call("safety gates", self.gate)
        if reason:
            raise SafetyGateError(f"no motion: {reason}")

    # -- execution -----------------------------------------------------------------------------

    def execute(self, t: np.ndarray, xy: np.ndarray) -> ExecutionResult:
        """Pre-flight, approach the start, stream the path; always stops the arm at the end."""
        report = self.plan(t, xy)
        if not report.ok:
            raise PreflightError(report)
        if self.dry_run:
            raise ValueError("dry run: use plan() and print its report; nothing is executed")
        self._skipped = {}
        self._stops = {}
        tt, poses = report.t, report.poses
        plog = PoseLog(len(tt) + 16)
        stopped_at: float | None = None
        reason: str | None = None
        self._refuse_if_interrupted()
        self._ensure_ready()  # raises before any motion
        self._refuse_if_interrupted()
        try:
            self._approach(poses[0])
            if self.mode == "servo":
                stopped_at, reason = self._servo(tt, poses, plog)
            else:
                stopped_at, reason = self._move_path(tt, poses, plog)
        except KeyboardInterrupt:
            stopped_at, reason = (
                stopped_at if stopped_at is not None else 0.0,
                "interrupted (Ctrl-C)",
            )
            raise
        except (URConnectionError, SafetyGateError, RuntimeError) as exc:
            stopped_at = 0.0 if stopped_at is None else stopped_at
            reason = str(exc)
        finally:
            self._stop_motion()
            if reason is not None:
                reason = self._with_root_cause(reason)
        window = report.window
        rows = plog.rows
        act_xy = window.project(rows[:, 8:11]) if len(rows) else np.zeros((0, 2))
        result = ExecutionResult(
            t=tt[0] + rows[:, 0] if len(rows) else np.zeros(0),
            xy=act_xy,
            commanded_t=tt,
            commanded_xy=window.project(poses[:, :3]),
            completed=reason is None,
            stopped_at=stopped_at,
            stop_reason=reason,
            log=plog,
            info={
                "mode": self.mode,
                "branch": report.branch,
                "window_pose": window.pose,
                "skipped_periods": int(self._skipped.get("skipped", 0)),
                # Each stop command sent and whether the controller accepted it.
                "stop_commands": dict(self._stops),
            },
        )
        if reason is not None:  # the result says it; raise_for_stop() makes it the error
            log.info("session stopped at t=%.3f s: %s", stopped_at or 0.0, reason)
        return result

    def _approach(self, start: np.ndarray) -> None:
        """One asynchronous moveL to the path start, watched by the gates until it arrives.

        Asynchronous so that a gate failure or Ctrl-C can stop it (``stopL``) instead of
        waiting for a blocking call. The straight line there is checked first: inside the
        safety box (convex, so its end points suffice) and reachable all along.
        """
        cur = np.asarray(self._call("read TCP pose", self._rr.getActualTCPPose))
        dist = float(np.linalg.norm(cur[:3] - start[:3]))
        lo, hi = np.asarray(self.limits.box_min), np.asarray(self.limits.box_max)
        if np.any(cur[:3] < lo) or np.any(cur[:3] > hi):
            raise SafetyGateError("no motion: the TCP is outside the safety box")
        if dist < 1e-4 and np.allclose(cur[3:], start[3:], atol=1e-4):
            return
        line = cur[:3] + np.linspace(0.0, 1.0, 50)[:, None] * (start[:3] - cur[:3])
        for rot in (cur[3:], start[3:]):
            mats = np.broadcast_to(pose_to_matrix(np.r_[cur[:3], rot]), (50, 4, 4)).copy()
            mats[:, :3, 3] = line
            if not np.all(np.any(np.all(np.isfinite(kin.inverse(mats)), axis=2), axis=1)):
                raise SafetyGateError(
                    "no motion: the straight approach to the path start"
                    " leaves the reachable workspace"
                )
        self._refuse_if_interrupted()
        ok = self._call(
            "approach moveL",
            self._rc.moveL,
            start.tolist(),
            self.approach_speed,
            self.approach_acceleration,
            True,
        )
        if not ok:
            raise SafetyGateError("approach moveL to the path start was refused by the controller")
        self._approaching = True
        budget = dist / self.approach_speed + 2 * self.approach_speed / self.approach_acceleration
        t_start = time.monotonic()
        deadline = t_start + budget + 5.0
        seen = False
        while True:
            why = self._call("safety gates", self.gate)
            if why:
                raise SafetyGateError(f"approach stopped: {why}")
            if self._interrupt.is_set():
                raise SafetyGateError("approach stopped: interrupted")
            running = self._call(
                "progress", lambda: self._rc.getAsyncOperationProgressEx().isAsyncOperationRunning()
            )
            # The progress register may lag the moveL's acknowledgement by a cycle or two.
            seen = seen or running
            if not running and (seen or time.monotonic() - t_start > 0.2):
                break
            if time.monotonic() > deadline:
                raise SafetyGateError("approach stopped: the arm did not arrive in time")
            time.sleep(0.01)
        self._approaching = False
        here = np.asarray(self._call("read TCP pose", self._rr.getActualTCPPose))
        if np.linalg.norm(here[:3] - start[:3]) > 0.005:
            raise SafetyGateError("approach stopped: the arm is not at the path start")

    def _servo(
        self, tt: np.ndarray, poses: np.ndarray, plog: PoseLog
    ) -> tuple[float | None, str | None]:
        """The 500 Hz loop: gates, servoL, log one row; returns (stopped_at, why).

        No ``kickWatchdog()``: every servoL package rewrites ``input_int_register_0``, which is
        what the controller's watchdog watches; a kick would overwrite the servoL command with
        NO_CMD within the same control cycle, so the script could miss the new target.
        """
        rc, rr = self._rc, self._rr
        self._call("set watchdog", rc.setWatchdog, self.watchdog_hz)
        speed, acc = self.limits.max_tcp_speed, self.limits.max_tcp_acceleration
        holder: dict[str, Any] = {"i": -1, "reason": None, "beat": time.monotonic(), "skipped": 0}
        self._skipped = holder
        t0 = tt[0]

        def loop() -> None:
            # Time-driven: each period sends the sample due *now*, so a late period (a busy
            # host) skips samples instead of stretching the session's timing.
            n = len(tt)
            t_wall0 = time.monotonic()
            i = 0
            try:
                while i < n:
                    holder["i"] = i
                    holder["beat"] = time.monotonic()
                    if self._interrupt.is_set():
                        holder["reason"] = "interrupted"
                        return
                    start = rc.initPeriod()
                    why = self.gate()
                    if why:
                        holder["reason"] = why
                        return
                    if not rc.servoL(
                        poses[i].tolist(),
                        speed,
                        acc,
                        CONTROL_PERIOD,
                        self.lookahead_time,
                        self.gain,
                    ):
                        holder["reason"] = "servoL refused by the controller"
                        return
                    plog.add(tt[i] - t0, rr.getTimestamp(), poses[i], rr.getActualTCPPose())
                    rc.waitPeriod(start)
                    due = int((time.monotonic() - t_wall0) / CONTROL_PERIOD + 1e-6)
                    nxt = max(i + 1, due)
                    if nxt >= n and i < n - 1:
                        nxt = n - 1  # always finish on the last sample
                    holder["skipped"] += min(nxt, n) - i - 1
                    i = nxt
                # Stop here, in the period after the last sample: from the main thread the
                # gap could outlast the watchdog on a busy host, and then the controller has
                # stopped the program itself and refuses both stop commands.
                holder["beat"] = time.monotonic()
                self._send_stop("servoStop", rc.servoStop, 10.0)
                self._send_stop("stopScript", rc.stopScript)
            except Exception as exc:  # noqa: BLE001 - reported as the stop reason
                holder["reason"] = f"client error: {exc}"

        worker = threading.Thread(target=loop, name="ur-servo", daemon=True)
        worker.start()
        try:
            while worker.is_alive():
                worker.join(timeout=0.05)
                if time.monotonic() - holder["beat"] > self.call_timeout and worker.is_alive():
                    assert self._calls is not None
                    self._calls.hung = True
                    i = max(holder["i"], 0)
                    return float(tt[i] - t0), (
                        f"the controller stopped answering for more than {self.call_timeout:g} s"
                    )
        except KeyboardInterrupt:
            self._interrupt.set()
            worker.join(timeout=self.call_timeout)
            i = max(holder["i"], 0)
            return float(tt[i] - t0), "interrupted (Ctrl-C)"
        if holder["reason"] is not None:
            return float(tt[max(holder["i"], 0)] - t0), holder["reason"]
        return None, None

    def _move_path(
        self, tt: np.ndarray, poses: np.ndarray, plog: PoseLog
    ) -> tuple[float | None, str | None]:
        """One blended ``moveL(path)`` for the whole session, monitored until it finishes."""
        path = blended_path(tt, poses, self.limits.max_tcp_acceleration)
        duration = float(tt[-1] - tt[0])
        ok = self._call("moveL(path)", self._rc.moveL, path, True, timeout=self.connect_timeout)
        if not ok:
            return 0.0, "moveL(path) refused by the controller"
        t_start = time.monotonic()
        seen_running = False
        while True:
            elapsed = time.monotonic() - t_start
            why = self._call("safety gates", self.gate)
            if why:
                return elapsed, why
            act = self._call("read TCP pose", self._rr.getActualTCPPose)
            i = min(int(elapsed / CONTROL_PERIOD), len(poses) - 1)
            plog.add(elapsed, self._call("read timestamp", self._rr.getTimestamp), poses[i], act)
            running = self._call(
                "progress", lambda: self._rc.getAsyncOperationProgressEx().isAsyncOperationRunning()
            )
            seen_running = seen_running or running
            if not running and (seen_running or elapsed > 0.5):
                return None, None
            if elapsed > duration * 3 + 10:
                return elapsed, "moveL(path) did not finish in three times its duration"
            if self._interrupt.is_set():
                return elapsed, "interrupted"
            time.sleep(CONTROL_PERIOD * 5)

    def _with_root_cause(self, reason: str) -> str:
        """Add the safety state to a stop reason: the control and receive interfaces report
        a protective stop at slightly different times, and the user needs the cause."""
        calls = self._calls
        if self._rr is None or calls is None or calls.hung:
            return reason
        try:
            time.sleep(0.05)
            cause = calls.call("safety state", self.call_timeout, self._safety_reason)
        except Exception:  # noqa: BLE001 - the original reason stands
            return reason
        return f"{reason} ({cause})" if cause and cause not in reason else reason

    def _stop_motion(self) -> None:
        """servoStop (or stopL), then stopScript — only on a live, answering connection.

        What could not be sent is logged at INFO and shows in ``info["stop_commands"]``: the
        caller (:class:`vbc_ur.ur5e.UR5eActuator`) then tries the dashboard's stop and warns
        only if that fails too."""
        rc, calls = self._rc, self._calls
        if rc is None or calls is None or calls.hung:
            return
        try:
            if not calls.call("check connection", self.call_timeout, rc.isConnected):
                log.info("not sending stop commands: the connection is down")
                return
            stop = "servoStop" if self.mode == "servo" and not self._approaching else "stopL"
            if stop not in self._stops:
                calls.call(stop, self.call_timeout, self._send_stop, stop, getattr(rc, stop), 10.0)
            self._approaching = False
            if "stopScript" not in self._stops:
                calls.call(
                    "stopScript", self.call_timeout, self._send_stop, "stopScript", rc.stopScript
                )
        except Exception as exc:  # noqa: BLE001 - stopping is best effort, reported in the log
            log.info("stopping the arm: %s", exc)

    def _send_stop(self, name: str, fn: Callable[..., bool | None], *args: Any) -> bool:
        """One stop command; ``_stops`` records whether the controller accepted it.

        ur_rtde's servoStop returns False (it does not raise) when the control script is no
        longer running: the controller already stopped it (its watchdog, a protective stop).
        stopL and stopScript return nothing: sent counts as accepted.
        """
        ok = fn(*args) is not False
        self._stops[name] = ok
        if not ok:
            log.warning(
                "the controller refused %s: its program was no longer running"
                " (stopped by the controller itself, e.g. its watchdog)",
                name,
            )
        return ok


def _quiet_disconnect(obj: Any) -> None:
    try:
        obj.disconnect()
    except Exception as exc:  # noqa: BLE001 - closing must not raise
        log.debug("disconnect: %s", exc)


def blended_path(
    tt: np.ndarray, poses: np.ndarray, acceleration: float, step: float = 0.02, blend: float = 0.002
) -> list[list[float]]:
    """``moveL(path)`` rows ``[x, y, z, rx, ry, rz, v, a, r]`` every ``step`` seconds.

    Each row's speed is the path's local speed (so the blend planner sees the intended
    timing), the blend radius is capped at a third of the neighbouring segments, and the last
    row stops (r = 0).
    """
    idx = np.unique(
        np.concatenate([np.arange(0, len(tt), max(int(step / CONTROL_PERIOD), 1)), [len(tt) - 1]])
    )
    pts = poses[idx]
    seg = np.linalg.norm(np.diff(pts[:, :3], axis=0), axis=1)
    dt = np.diff(tt[idx])
    speed = np.concatenate([[seg[0] / dt[0]], seg / dt]) if len(seg) else np.zeros(1)
    rows = []
    for k, p in enumerate(pts):
        near = min(seg[k - 1] if k > 0 else np.inf, seg[k] if k < len(seg) else np.inf)
        r = 0.0 if k == len(pts) - 1 else float(min(blend, near / 3.0))
        v = float(max(speed[k], 0.001))
        rows.append([*map(float, p), v, float(acceleration), r])
    return rows
