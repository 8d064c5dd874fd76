"""Run the real ur_rtde client in a child process.

A process that has loaded ur_rtde's native modules owns their threads until it exits, and its
exit then depends on them (seen in pytest: the interpreter hung or crashed after the loopback
tests had passed). Protocol tests therefore run the client in a spawned child: the test process
never imports ``rtde_control``/``rtde_receive``, results and exceptions come back over a pipe,
and how the child ended (its exit code, whether it had to be killed) is reported to the parent,
so an exit problem fails the test that caused it instead of the whole test run.
"""

from __future__ import annotations

import faulthandler
import logging
import multiprocessing as mp
import pickle
import threading
import time
import traceback
from collections.abc import Callable
from typing import Any

log = logging.getLogger(__name__)


class ClientChildError(RuntimeError):
    """The ur_rtde child died, did not answer, or did not exit by itself."""


def _portable(exc: BaseException) -> BaseException:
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


def _child_setup() -> None:
    """A crash in native code prints every thread's stack to stderr (pytest captures it)."""
    faulthandler.enable()
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")


def _actuator_main(conn: Any, kwargs: dict) -> None:
    """Child: one ``UR5eActuator``, driven by the parent's commands until ``close``."""
    _child_setup()
    from vbc_ur.actuator import UR5eActuator, import_rtde

    try:
        import_rtde()  # loaded before "ready", as an in-process test would have it
        act = UR5eActuator(**kwargs)
    except Exception as exc:  # noqa: BLE001 - reported to the parent
        conn.send(("error", _portable(exc)))
        return
    conn.send(("ready", None))
    outcome: list[tuple[str, Any]] = []

    def run(t: Any, xy: Any, kw: dict) -> None:
        try:
            outcome.append(("result", act.execute(t, xy, **kw)))
        except Exception as exc:  # noqa: BLE001 - reported to the parent
            outcome.append(("error", _portable(exc)))

    worker: threading.Thread | None = None
    try:
        while True:
            if worker is not None and not worker.is_alive():
                worker = None
                conn.send(outcome.pop())
            if not conn.poll(0.01):
                continue
            cmd, args = conn.recv()
            if cmd == "execute":
                worker = threading.Thread(target=run, args=args, name="session", daemon=True)
                worker.start()
                conn.send(("started", None))
            elif cmd == "interrupt":
                act.interrupt()
            elif cmd == "plan":
                try:
                    conn.send(("result", act.plan(*args)))
                except Exception as exc:  # noqa: BLE001 - reported to the parent
                    conn.send(("error", _portable(exc)))
            elif cmd == "close":
                act.close()
                conn.send(("closed", None))
                return
    except (EOFError, OSError):
        act.close()


def _call_main(conn: Any, fn: Callable[..., Any], args: tuple) -> None:
    """Child: ``fn(*args)``, its result or exception sent to the parent."""
    _child_setup()
    try:
        conn.send(("result", fn(*args)))
    except Exception as exc:  # noqa: BLE001 - reported to the parent
        conn.send(("error", _portable(exc)))


class _Child:
    """A spawned child with a pipe; ``finish()`` waits for it to exit by itself."""

    def __init__(self, target: Callable[..., None], args: tuple, exit_timeout: float) -> None:
        ctx = mp.get_context("spawn")
        self._conn, child_end = ctx.Pipe()
        self._proc = ctx.Process(target=target, args=(child_end, *args), daemon=True)
        self.exit_timeout = exit_timeout
        self.exitcode: int | None = None
        self.exit_seconds: float | None = None
        self.killed = False
        self._proc.start()
        child_end.close()

    def send(self, cmd: str, *args: Any) -> None:
        self._conn.send((cmd, args))

    def recv(self, timeout: float, what: str) -> tuple[str, Any]:
        """The child's next message; a dead or silent child is an error, not a hang."""
        if not self._conn.poll(timeout):
            raise ClientChildError(f"the ur_rtde child did not answer {what} within {timeout:g} s")
        try:
            return self._conn.recv()
        except EOFError:
            self._proc.join(1.0)
            code = self._proc.exitcode
            raise ClientChildError(
                f"the ur_rtde child ended while waiting for {what} (exit code {code})"
            ) from None

    def poll(self, timeout: float) -> bool:
        return self._conn.poll(timeout)

    def finish(self) -> None:
        """Wait up to ``exit_timeout`` for the child to exit; kill it if it does not."""
        t0 = time.monotonic()
        self._proc.join(self.exit_timeout)
        if self._proc.is_alive():
            self.killed = True
            log.error("the ur_rtde child did not exit in %.1f s: killing it", self.exit_timeout)
            self._proc.kill()
            self._proc.join(5.0)
        self.exit_seconds = time.monotonic() - t0
        self.exitcode = self._proc.exitcode
        self._conn.close()

    def check_exit(self) -> None:
        """Raise unless the child exited by itself with code 0."""
        if self.killed or self.exitcode != 0:
            how = (
                f"did not exit within {self.exit_timeout:g} s and was killed"
                if self.killed
                else f"exited with code {self.exitcode}"
            )
            raise ClientChildError(f"the ur_rtde child {how}")


def _unwrap(status: str, value: Any) -> Any:
    if status == "error":
        raise value
    return value


class ActuatorProcess:
    """A :class:`~vbc_ur.actuator.UR5eActuator` in a spawned child process.

    ``with ActuatorProcess(host=...) as act:`` then ``act.execute(t, xy)``, or ``act.start(t,
    xy)`` / ``act.interrupt()`` / ``act.wait(timeout)`` / ``act.result()`` for a session that
    runs while the caller does something else (what a thread would do in-process). Results and
    exceptions are the child's, unpickled. Leaving the block closes the actuator and, unless an
    exception is already on its way, raises :class:`ClientChildError` if the child did not exit
    by itself with code 0 within ``exit_timeout``.
    """

    def __init__(self, start_timeout: float = 30.0, exit_timeout: float = 10.0, **kwargs: Any):
        self.kwargs = kwargs
        self.start_timeout = start_timeout
        self.exit_timeout = exit_timeout
        self._child: _Child | None = None
        self._outcome: tuple[str, Any] | None = None
        #: how the child ended (set by :meth:`close`): exit code, seconds waited for it
        self.exitcode: int | None = None
        self.exit_seconds: float | None = None

    @property
    def child(self) -> _Child:
        if self._child is None:
            raise RuntimeError("ActuatorProcess is not running (use it as a context manager)")
        return self._child

    def __enter__(self) -> ActuatorProcess:
        self._child = _Child(_actuator_main, (self.kwargs,), self.exit_timeout)
        try:
            _unwrap(*self.child.recv(self.start_timeout, "start-up"))
        except BaseException:
            self.close(check=False)
            raise
        return self

    def __exit__(self, exc_type: object, *exc: object) -> None:
        self.close(check=exc_type is None)

    def plan(self, t: Any, xy: Any) -> Any:
        """``UR5eActuator.plan`` in the child: the :class:`PreflightReport`."""
        self.child.send("plan", t, xy)
        return _unwrap(*self.child.recv(self.start_timeout, "plan"))

    def start(self, t: Any, xy: Any, **kw: Any) -> None:
        """Begin ``execute(t, xy, **kw)`` in the child; returns once it is running."""
        self._outcome = None
        self.child.send("execute", t, xy, kw)
        status, _ = self.child.recv(self.start_timeout, "execute")
        if status != "started":
            raise ClientChildError(f"the ur_rtde child answered {status!r} to execute")

    def interrupt(self) -> None:
        """``UR5eActuator.interrupt()`` in the child (what Ctrl-C does)."""
        self.child.send("interrupt")

    def wait(self, timeout: float) -> bool:
        """True once the session started by :meth:`start` has ended (like ``Thread.join``)."""
        if self._outcome is None and self.child.poll(timeout):
            self._outcome = self.child.recv(0.0, "the session's result")
        return self._outcome is not None

    def result(self) -> Any:
        """The session's ``ExecutionResult``, or its exception raised here."""
        if self._outcome is None:
            raise RuntimeError("the session has not ended (call wait() first)")
        return _unwrap(*self._outcome)

    def execute(self, t: Any, xy: Any, timeout: float = 120.0, **kw: Any) -> Any:
        """``UR5eActuator.execute`` in the child, waited for up to ``timeout``."""
        self.start(t, xy, **kw)
        if not self.wait(timeout):
            raise ClientChildError(f"the session did not end within {timeout:g} s")
        return self.result()

    def close(self, check: bool = True) -> None:
        """Close the actuator in the child and wait for the child to exit (see the class)."""
        child, self._child = self._child, None
        if child is None:
            return
        try:
            child.send("close")
            while child.recv(self.exit_timeout, "close")[0] != "closed":
                pass  # a session's result that nobody waited for
        except (ClientChildError, OSError):
            if check:
                child.finish()
                self.exitcode, self.exit_seconds = child.exitcode, child.exit_seconds
                raise
        child.finish()
        self.exitcode, self.exit_seconds = child.exitcode, child.exit_seconds
        if check:
            child.check_exit()


def call_in_child(
    fn: Callable[..., Any], *args: Any, timeout: float = 30.0, exit_timeout: float = 10.0
) -> Any:
    """``fn(*args)`` in a spawned child (``fn`` importable by name); its result, or its
    exception raised here. Raises :class:`ClientChildError` if the child does not answer
    within ``timeout`` or does not then exit by itself with code 0."""
    child = _Child(_call_main, (fn, args), exit_timeout)
    try:
        outcome = child.recv(timeout, getattr(fn, "__name__", "the call"))
    finally:
        child.finish()
    value = _unwrap(*outcome)
    child.check_exit()
    return value


def probe_receive_and_dashboard(host: str, frequency: float = 500.0) -> dict:
    """What a bare receive interface and dashboard client see on ``host`` (for contract tests).

    Two timestamps 0.1 s apart, the TCP pose, safety and robot modes; the dashboard's
    connection state, robot mode string and remote-control flag.
    """
    import dashboard_client
    import rtde_receive

    out: dict[str, Any] = {}
    r = rtde_receive.RTDEReceiveInterface(host, frequency)
    try:
        out["timestamp_0"] = r.getTimestamp()
        time.sleep(0.1)
        out["timestamp_1"] = r.getTimestamp()
        out["tcp_pose"] = list(r.getActualTCPPose())
        out["safety_mode"] = r.getSafetyMode()
        out["robot_mode"] = r.getRobotMode()
    finally:
        r.disconnect()
    db = dashboard_client.DashboardClient(host)
    db.connect()
    try:
        out["dashboard_connected"] = db.isConnected()
        out["dashboard_robotmode"] = db.robotmode()
        out["dashboard_remote_control"] = db.isInRemoteControl()
    finally:
        db.disconnect()
    return out
