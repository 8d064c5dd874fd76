"""``ur5e``: the UR5e actuator of ``vbc send``, with the ur_rtde client in a child process.

The client (:class:`~vbc_ur.actuator.RTDEActuator`) holds the interpreter lock while its
constructors wait for the controller, without a bound, and a process that has loaded it
depends on its native threads to exit. So :class:`UR5eActuator` keeps it out of this process:

* First, :func:`~vbc_ur.probe.probe_controller` asks the controller's RTDE and dashboard
  servers the client's first questions with a deadline (``probe_timeout``, 2 s): a controller
  that accepts the connection and never answers is one error line, not a hang.
* Then the client runs in a spawned child; this process only waits on a pipe, so every wait is
  bounded (the child sends a heartbeat; silence for ``silence_timeout`` — longer than the
  client's own ``connect_timeout`` — gets it killed with a one-line error).
* Ctrl-C is honoured at every stage within ``interrupt_budget`` (1 s): a connected session is
  asked to stop (servoStop or stopL, then stopScript, sent by the child), then the child is
  ended — no orderly disconnect, which takes 0.5 s or more. A child still connecting (inside a
  client constructor) is killed at once. Whenever the child is killed or dies after it began
  the control interface, and whenever a session could not send stopScript itself, the
  dashboard's ``stop`` is sent (a warning if that fails too).
* The child ignores SIGINT (a terminal's Ctrl-C reaches the whole process group): only this
  process decides how a session ends. The client's own output on stdout/stderr becomes DEBUG
  records of the ``ur_rtde`` logger (vbc's stdout carries JSON, its stderr one line per
  error); the child's log records come to this process's logging.
* ``--log`` is opened before anything moves and written here, from the session's result.
"""

from __future__ import annotations

import faulthandler
import logging
import multiprocessing as mp
import os
import pickle
import queue
import signal
import threading
import time
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .actuator import RTDEActuator, URConnectionError
from .preflight import PreflightError, PreflightReport
from .probe import dashboard_stop, probe_controller
from .session_log import ExecutionResult, LogFile, PoseLog

log = logging.getLogger(__name__)

#: Seconds between the child's heartbeats while it waits for a command.
HEARTBEAT = 0.25
#: What the client is doing after each stage the child reports (for error messages).
_STAGES = {
    "receive": "the connection of the receive interface",
    "control": "the connection of the control interface (it uploads the control script)",
}


class ClientChildError(URConnectionError):
    """The ur_rtde client's process died, stopped answering, or did not exit by itself."""


# -- the child ------------------------------------------------------------------------------


def portable(exc: BaseException) -> BaseException:
    """The exception itself if it pickles, else a RuntimeError naming it; with the child's
    traceback attached as a note (the parent re-raises it)."""
    tb = "".join(traceback.format_exception(exc))
    try:
        pickle.loads(pickle.dumps(exc))
        out: BaseException = exc
    except Exception:  # noqa: BLE001 - any pickling failure falls back to a plain error
        out = RuntimeError(f"{type(exc).__name__}: {exc}")
    out.__traceback__ = None
    out.add_note(f"in the ur_rtde child process:\n{tb}")
    return out


class _Link:
    """The child's end of the pipe; several threads send (the session, logging, the loop)."""

    def __init__(self, conn: Any) -> None:
        self.conn = conn
        self._lock = threading.Lock()

    def send(self, kind: str, value: Any = None) -> None:
        with self._lock:
            self.conn.send((kind, value))


class _PipeHandler(logging.Handler):
    def __init__(self, link: _Link) -> None:
        super().__init__()
        self.link = link

    def emit(self, record: logging.LogRecord) -> None:
        try:
            self.link.send("log", (record.levelno, record.name, record.getMessage()))
        except Exception:  # noqa: BLE001 - the parent is gone; nobody to tell
            pass


def child_setup(link: _Link, level: int, debug: bool) -> None:
    """SIGINT ignored; log records to the parent. The client writes its own diagnostics to
    stdout and stderr (several lines per lost connection): they become DEBUG records of the
    ``ur_rtde`` logger in the parent. With ``debug``, stderr is left as it is and a crash in
    native code prints every thread's stack there; stdout goes to /dev/null."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    root = logging.getLogger()
    root.handlers[:] = [_PipeHandler(link)]
    root.setLevel(level)
    if debug:
        faulthandler.enable()
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 1)
        os.close(devnull)
        return
    r, w = os.pipe()
    os.dup2(w, 1)
    os.dup2(w, 2)
    os.close(w)

    def forward() -> None:
        with os.fdopen(r, "rb") as fh:
            for raw in fh:
                line = raw.decode(errors="replace").rstrip()
                try:
                    link.send("log", (logging.DEBUG, "ur_rtde", line))
                except OSError:
                    return

    threading.Thread(target=forward, name="client-output", daemon=True).start()


def _child_main(conn: Any, options: dict, level: int, debug: bool) -> None:
    """Child: one :class:`RTDEActuator`, driven by the parent's commands until ``close``."""
    link = _Link(conn)
    child_setup(link, level, debug)
    from .actuator import import_rtde

    try:
        import_rtde()
        act = RTDEActuator(**options, on_stage=lambda stage: link.send("stage", stage))
    except Exception as exc:  # noqa: BLE001 - reported to the parent
        link.send("error", portable(exc))
        return
    link.send("ready")

    def run(fn: Callable[..., Any], args: tuple) -> None:
        try:
            outcome: tuple[str, Any] = ("result", fn(*args))
        except Exception as exc:  # noqa: BLE001 - reported to the parent
            outcome = ("error", portable(exc))
        try:
            link.send("outcome", outcome)
        except OSError:
            pass  # the parent is gone; the main loop stops and disconnects

    job: threading.Thread | None = None
    try:
        while True:
            if not conn.poll(HEARTBEAT):
                if job is not None and job.is_alive():
                    link.send("alive")  # only while the parent waits for a job
                continue
            cmd, args = conn.recv()
            if cmd in ("plan", "execute"):
                if job is not None and job.is_alive():
                    link.send("outcome", ("error", RuntimeError("a session is already running")))
                    continue
                if cmd == "execute":
                    act.clear_interrupt()  # here, not in the job: an interrupt may follow at once
                fn = act.plan if cmd == "plan" else act.execute
                job = threading.Thread(target=run, args=(fn, args), name=cmd, daemon=True)
                job.start()
                link.send("started")
            elif cmd == "interrupt":
                act.interrupt()
            elif cmd == "close":
                break
    except (EOFError, OSError):
        pass  # the parent is gone: stop what runs, then disconnect
    act.interrupt()
    if job is not None:
        job.join(10.0)
    act.close()
    try:
        link.send("closed")
    except OSError:
        pass


# -- the parent -----------------------------------------------------------------------------


def _exit_text(code: int | None) -> str:
    if code is not None and code < 0:
        try:
            return f"exit code {code}, {signal.Signals(-code).name}"
        except ValueError:
            pass
    return f"exit code {code}"


class UR5eActuator:
    """Sends sessions to a UR5e (see the module): ``plan``, ``execute``, ``send``.

    Options are :class:`~vbc_ur.actuator.RTDEActuator`'s (validated here, at once), plus
    ``log_path`` (or the CLI's ``log``), ``probe_timeout``, ``start_timeout`` (the child's
    start-up), ``exit_timeout`` (its orderly exit), ``interrupt_budget`` and ``debug``. A
    session can also be run piecewise — ``start(t, xy)``, ``interrupt()``, ``wait(timeout)``,
    ``result()`` — and after :meth:`close`, ``exitcode`` / ``killed`` / ``exit_seconds`` say
    how the child ended.
    """

    name = "ur5e"

    def __init__(
        self,
        host: str | None = None,
        window_pose: Sequence[float] | str | None = None,
        *,
        log_path: str | Path | None = None,
        log: str | Path | None = None,
        probe_timeout: float = 2.0,
        start_timeout: float = 30.0,
        exit_timeout: float = 5.0,
        interrupt_budget: float = 1.0,
        debug: bool = False,
        **options: Any,
    ) -> None:
        # Validates every option now; it also plans a dry run (which loads no client).
        self._local = RTDEActuator(host=host, window_pose=window_pose, **options)
        self.host = host
        self.dry_run = self._local.dry_run
        self._options = {"host": host, "window_pose": window_pose, **options}
        self.log_path = log_path or log  # ``log`` is the CLI's --log
        self.probe_timeout = float(probe_timeout)
        self.start_timeout = float(start_timeout)
        self.exit_timeout = float(exit_timeout)
        self.interrupt_budget = float(interrupt_budget)
        self.debug = debug or bool(os.environ.get("VBC_DEBUG"))
        loc = self._local
        #: No message from the child for this long means it is stuck in a client call.
        self.silence_timeout = loc.connect_timeout + 2 * loc.call_timeout + 2.0
        self._proc: Any = None
        self._conn: Any = None
        self._inbox: queue.SimpleQueue[tuple[str, Any] | None] = queue.SimpleQueue()
        self._reader: threading.Thread | None = None
        self._stage: str | None = None
        self._heard = 0.0
        self._busy: str | None = None  # the job the child runs: "plan" or "execute"
        self._ready = False  # the child has loaded the client and reads commands
        self._script_stopped = False  # the last session's stopScript was accepted
        self._aborting = False
        self._outcome: tuple[str, Any] | None = None
        self.exitcode: int | None = None
        self.exit_seconds: float | None = None
        self.killed = False

    def __enter__(self) -> UR5eActuator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- the child process ---------------------------------------------------------------------

    def _spawn(self) -> None:
        """Probe the controller, then start the child and wait until it has loaded the client."""
        if self._proc is not None:
            return
        assert self.host
        probe_controller(self.host, self.probe_timeout)
        ctx = mp.get_context("spawn")
        self._conn, child_end = ctx.Pipe()
        level = logging.getLogger().getEffectiveLevel()
        proc = ctx.Process(
            target=_child_main,
            args=(child_end, self._options, level, self.debug),
            name="vbc-ur-rtde",
            daemon=True,
        )
        # The child inherits SIGINT blocked, so a Ctrl-C in its first instants (before it
        # ignores SIGINT) cannot end it with a traceback; here the signal waits until unblocked.
        old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            proc.start()
            self._proc, self._stage, self._ready, self.killed = proc, None, False, False
            self.exitcode = self.exit_seconds = None
            self._heard = time.monotonic()
            self._inbox = queue.SimpleQueue()
            self._reader = threading.Thread(
                target=self._read, args=(self._conn, self._inbox), name="ur-child", daemon=True
            )
            self._reader.start()
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)
            child_end.close()
        deadline = self._heard + self.start_timeout
        ready: list[Any] = []

        def started() -> bool:
            return bool(ready)

        self._pump(started, "start-up", deadline=deadline, on=lambda k, v: ready.append((k, v)))
        kind, value = ready[0]
        if kind != "ready":
            self._finish(self.exit_timeout)
            raise value if kind == "error" else ClientChildError(f"child said {kind!r}")
        self._ready = True

    def _read(self, conn: Any, inbox: queue.SimpleQueue) -> None:
        """Thread: every message from the child as it comes (so the child never blocks on a
        full pipe, even while nobody waits for it); log records are emitted at once, the rest
        queued for :meth:`_pump`; ``None`` when the child's end closed."""
        while True:
            try:
                kind, value = conn.recv()
            except (EOFError, OSError):
                inbox.put(None)
                return
            self._heard = time.monotonic()
            if kind == "log":
                level, name, msg = value
                logging.getLogger(name).log(level, "%s", msg)
            else:
                inbox.put((kind, value))

    def _handle(self, kind: str, value: Any) -> bool:
        """Book-keeping for one message; False if the caller should see it."""
        if kind == "stage":
            self._stage = value
        elif kind == "alive":
            pass
        elif kind == "outcome":
            self._outcome, self._busy = value, None
            status, result = value
            self._script_stopped = (
                status == "result"
                and result.info.get("stop_commands", {}).get("stopScript") is True
            )
        else:
            return False
        return True

    def _pump(
        self,
        done: Callable[[], bool],
        what: str,
        deadline: float | None = None,
        on: Callable[[str, Any], None] | None = None,
        until: float | None = None,
    ) -> bool:
        """Read the child's messages until ``done()``; ``until`` (monotonic) returns False
        instead. A silent or dead child is killed and raised as :class:`ClientChildError`;
        Ctrl-C stops the session (:meth:`_abort`) and is raised again."""
        try:
            while not done():
                now = time.monotonic()
                if until is not None and now >= until:
                    return False
                limit = deadline if deadline is not None else self._heard + self.silence_timeout
                if now >= limit:
                    self._kill()
                    doing = _STAGES.get(self._stage, what) if what != "start-up" else what
                    raise ClientChildError(
                        f"the ur_rtde client stopped answering for {now - self._heard:.0f} s"
                        f" during {doing} (the controller at {self.host} stopped answering?);"
                        " its process was killed"
                    )
                step = min(0.1, limit - now, (until - now) if until is not None else 0.1)
                try:
                    msg = self._inbox.get(timeout=max(step, 0.0))
                except queue.Empty:
                    continue
                if msg is None:
                    self._died(what)
                kind, value = msg
                if not self._handle(kind, value) and on is not None:
                    on(kind, value)
        except KeyboardInterrupt:
            if not self._aborting:  # a second Ctrl-C while stopping: _abort kills the child
                self._abort()
            raise
        return True

    def _died(self, what: str) -> None:
        self._finish(1.0)
        raise ClientChildError(
            f"the ur_rtde client's process ended during {what} ({_exit_text(self.exitcode)})"
        )

    def _finish(self, wait: float) -> None:
        """Wait up to ``wait`` s for the child to exit, kill it if it does not; if it was
        killed or died after starting the control interface, send the dashboard's stop."""
        proc, self._proc = self._proc, None
        if proc is None:
            return
        t0 = time.monotonic()
        proc.join(wait)
        if proc.is_alive():
            self.killed = True
            proc.kill()
            proc.join(5.0)
        self.exit_seconds = time.monotonic() - t0
        self.exitcode = proc.exitcode
        if self._reader is not None:
            self._reader.join(1.0)  # it has seen the end of the pipe: the child is gone
        self._conn.close()
        self._busy = None
        if (
            (self.killed or self.exitcode != 0)
            and self._stage in ("control", "connected")
            and not self._script_stopped
        ):
            self._fallback_stop()

    def _kill(self) -> None:
        self._finish(0.0)

    def _fallback_stop(self) -> None:
        try:
            answer = dashboard_stop(str(self.host))
        except URConnectionError as exc:
            log.warning("the arm may still be under its last command: %s", exc)
            return
        log.info("sent the dashboard stop to %s: %s", self.host, answer)

    def _abort(self) -> None:
        """Ctrl-C: stop the session and end the child within ``interrupt_budget``."""
        if self._proc is None:
            return
        end = time.monotonic() + self.interrupt_budget
        self._aborting = True
        try:
            # A connected session stops on request and sends its stop commands; connecting is
            # a client constructor, which only ending the process interrupts.
            if self._ready and self._busy == "execute" and self._stage == "connected":
                self._conn.send(("interrupt", ()))
                # What is left of the budget is for the kill and the dashboard stop (0.3 s).
                self._pump(lambda: self._busy is None, "the interrupt", until=end - 0.35)
        except (KeyboardInterrupt, ClientChildError, OSError, EOFError, pickle.PickleError):
            pass  # a second Ctrl-C, or the child is gone: kill it below
        finally:
            self._aborting = False
        # No orderly disconnect after Ctrl-C: it takes 0.5 s or more, and the arm is stopped
        # (by the session's stop commands, else by the dashboard stop that follows the kill).
        self._finish(0.0)

    def _close_child(self, until: float) -> bool:
        """Ask the child to stop, disconnect and say ``closed``; True if it did by ``until``."""
        self._conn.send(("close", ()))
        closed: list[str] = []
        return self._pump(
            lambda: bool(closed),
            "close",
            until=until,
            on=lambda k, _v: closed.append(k) if k == "closed" else None,
        )

    def _run_job(self, cmd: str, *args: Any) -> None:
        self._spawn()
        self._outcome, self._busy, self._script_stopped = None, cmd, False
        self._conn.send((cmd, args))
        got: list[str] = []
        self._pump(lambda: bool(got), cmd, on=lambda k, _v: got.append(k))
        if got[0] != "started":
            self._busy = None
            raise ClientChildError(f"the ur_rtde client answered {got[0]!r} to {cmd}")

    # -- the actuator --------------------------------------------------------------------------

    def plan(self, t: np.ndarray, xy: np.ndarray) -> PreflightReport:
        """Pre-flight; with a robot (not ``dry_run``) on its actual joints and TCP offset."""
        if self.dry_run:
            return self._local.plan(t, xy)
        try:
            self._run_job("plan", t, xy)
            self.wait(None)
        except KeyboardInterrupt:
            self._abort()  # in case it came between two waits (done already if inside one)
            raise
        return self.result()

    def start(self, t: np.ndarray, xy: np.ndarray) -> None:
        """Begin ``execute(t, xy)`` in the child; returns once it runs there."""
        if self.dry_run:
            raise ValueError("dry run: use plan() and print its report; nothing is executed")
        self._run_job("execute", t, xy)

    def interrupt(self) -> None:
        """Ask the running session to stop (what Ctrl-C does, without ending the child)."""
        if self._proc is not None and self._busy is not None:
            self._conn.send(("interrupt", ()))

    def wait(self, timeout: float | None) -> bool:
        """True once the job started last has ended (like ``Thread.join``)."""
        if self._outcome is None and self._proc is not None:
            until = None if timeout is None else time.monotonic() + timeout
            self._pump(lambda: self._outcome is not None, "the session", until=until)
        return self._outcome is not None

    def result(self) -> Any:
        """The last job's result, or its exception raised here."""
        if self._outcome is None:
            raise RuntimeError("the session has not ended (call wait() first)")
        status, value = self._outcome
        if status == "error":
            raise value
        return value

    def execute(
        self,
        t: np.ndarray,
        xy: np.ndarray,
        log_path: str | Path | None = None,
        timeout: float | None = None,
    ) -> ExecutionResult:
        """Pre-flight, approach, stream the path (in the child); the log is written here."""
        path = log_path or self.log_path
        target = LogFile(path) if path else None  # refused before anything moves
        try:
            self.start(t, xy)
            try:
                if not self.wait(timeout):
                    raise ClientChildError(f"the session did not end within {timeout:g} s")
            finally:
                if target is not None and self._outcome and self._outcome[0] == "result":
                    plog = self._outcome[1].log
                    if plog is not None:
                        target.write(plog)
            result = self.result()
            if not result.completed and not self._script_stopped and self._proc is not None:
                self._fallback_stop()  # the session could not stop the script itself
            return result
        except KeyboardInterrupt:
            self._abort()  # in case it came between two waits (done already if inside one)
            raise
        finally:
            if target is not None:
                target.close()

    def send(self, trajectory: Any, meta: dict | None = None, **_: Any) -> Any:
        """The CLI's entry point for an encoder ``Trajectory``.

        ``--dry-run``: returns the :class:`PreflightReport` (``to_json()`` has the plan and
        every check) or raises :class:`PreflightError`; ``--log`` then gets the planned path
        (commanded poses; no robot timestamp, no actual pose). Otherwise executes, writes
        ``--log``, and returns the :class:`ExecutionResult`, raising ``SessionStopped`` if it
        was stopped.
        """
        if self.dry_run:
            target = LogFile(self.log_path) if self.log_path else None
            try:
                report = self.plan(trajectory.t, trajectory.xy)
                log.info("%s", report.format())
                if not report.ok:
                    raise PreflightError(report)
                if target is not None:
                    target.write(planned_log(report))
            finally:
                if target is not None:
                    target.close()
            return report
        try:
            result = self.execute(trajectory.t, trajectory.xy)
        finally:
            self.close()
        result.raise_for_stop()
        return result

    def close(self) -> None:
        """Ask the child to disconnect and exit; kill it after ``exit_timeout``."""
        if self._proc is None:
            return
        closed = False
        try:
            if self._ready:
                closed = self._close_child(time.monotonic() + self.exit_timeout)
        except (ClientChildError, OSError):
            pass
        # A child that did not say ``closed`` is stuck (in a client call): kill it now.
        self._finish(self.exit_timeout if closed else 0.0)

    def check_exit(self) -> None:
        """Raise :class:`ClientChildError` unless the child (if any) exited by itself with 0."""
        if self.killed or self.exitcode not in (None, 0):
            how = (
                f"did not exit within {self.exit_timeout:g} s and was killed"
                if self.killed
                else f"exited with {_exit_text(self.exitcode)}"
            )
            raise ClientChildError(f"the ur_rtde client's process {how}")


def planned_log(report: PreflightReport) -> PoseLog:
    """A dry run's ``--log``: the planned poses per control period, nothing measured."""
    n = len(report.t)
    nan = np.full(n, np.nan)
    return PoseLog.from_arrays(report.t - report.t[0], nan, report.poses, np.full((n, 6), np.nan))
