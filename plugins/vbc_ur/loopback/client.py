"""The real ur_rtde client in a child process, as protocol tests use it.

A process that has loaded ur_rtde's native modules owns their threads until it exits, and its
exit then depends on them (seen in pytest: the interpreter hung or crashed after the loopback
tests had passed). The actuator therefore always runs the client in a spawned child
(:class:`vbc_ur.ur5e.UR5eActuator`); :class:`ActuatorProcess` is that actuator with the exit
checked, and :func:`call_in_child` runs one function the same way. The test process never
imports ``rtde_control``/``rtde_receive``; results and exceptions come back over a pipe, and
how the child ended (its exit code, whether it had to be killed) is reported to the parent, so
an exit problem fails the test that caused it instead of the whole test run.
"""

from __future__ import annotations

import faulthandler
import logging
import multiprocessing as mp
import time
from collections.abc import Callable
from typing import Any

from ..ur5e import ClientChildError, UR5eActuator, portable

log = logging.getLogger(__name__)

__all__ = ["ActuatorProcess", "ClientChildError", "call_in_child", "probe_receive_and_dashboard"]


def _child_setup() -> None:
    """A crash in native code prints every thread's stack to stderr (pytest captures it)."""
    faulthandler.enable()
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")


def _call_main(conn: Any, fn: Callable[..., Any], args: tuple) -> None:
    """Child: ``fn(*args)``, its result or exception sent to the parent."""
    _child_setup()
    try:
        conn.send(("result", fn(*args)))
    except Exception as exc:  # noqa: BLE001 - reported to the parent
        conn.send(("error", portable(exc)))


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


class ActuatorProcess(UR5eActuator):
    """:class:`~vbc_ur.ur5e.UR5eActuator` as the tests use it: crash stacks on the child's
    stderr, a generous start-up, and leaving the block (unless an exception is already on its
    way) raises :class:`ClientChildError` if the child did not exit by itself with code 0
    within ``exit_timeout`` — an exit problem fails the test that caused it."""

    def __init__(self, start_timeout: float = 30.0, exit_timeout: float = 10.0, **kwargs: Any):
        super().__init__(
            start_timeout=start_timeout, exit_timeout=exit_timeout, debug=True, **kwargs
        )

    def __exit__(self, exc_type: object, *exc: object) -> None:
        self.close()
        if exc_type is None:
            self.check_exit()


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
