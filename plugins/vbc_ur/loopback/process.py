"""Run the loopback controller in a child process.

The ur_rtde client holds the GIL inside some calls (its constructors do), so a controller in
the same interpreter would stall exactly when the client waits for it. A child process has
its own interpreter; a pipe carries fault injection and observations.
"""

from __future__ import annotations

import multiprocessing as mp
import random
from typing import Any

from .controller import LoopbackController, Ports


def private_host() -> str:
    """A random loopback address 127.x.y.z (Linux routes all of 127/8 to lo): the UR ports are
    fixed, so controllers and fake servers on private addresses never collide with each other
    or with another test run on the machine."""
    return f"127.{random.randint(100, 250)}.{random.randint(1, 250)}.{random.randint(1, 250)}"


_COMMANDS = ("protective_stop", "die", "freeze", "report")


def _serve(conn: Any, ports: Ports, host: str, watchdog_scale: float = 1.0) -> None:
    ctl = LoopbackController(host=host, ports=ports, watchdog_scale=watchdog_scale)
    try:
        ctl.start()
    except Exception as exc:  # noqa: BLE001 - reported to the parent
        conn.send(("error", str(exc)))
        return
    conn.send(("ready", None))
    try:
        while True:
            if not conn.poll(0.1):
                continue
            cmd = conn.recv()
            if cmd == "stop":
                break
            if cmd == "protective_stop":
                ctl.inject_protective_stop()
            elif cmd == "die":
                ctl.die()
            elif cmd == "freeze":
                ctl.freeze()
            conn.send(("ok", _report(ctl)))
    except (EOFError, OSError):
        pass
    finally:
        ctl.stop()


def _report(ctl: LoopbackController) -> dict:
    with ctl._lock:  # noqa: SLF001 - same package
        return {
            "commands": list(ctl.commands),
            "servo_targets": [(t, p.tolist()) for t, p in ctl.servo_targets],
            "scripts": len(ctl.scripts),
            "dashboard": list(ctl.dashboard_log),
            "events": list(ctl.events),
            "move_path": [(p.tolist(), v) for p, v in ctl._path],  # noqa: SLF001
            "tcp": ctl.tcp.tolist(),
            "runtime_state": ctl.runtime_state,
            "safety_mode": ctl.safety_mode,
        }


class LoopbackProcess:
    """``with LoopbackProcess() as ctl:`` -> a controller on 127.0.0.1 in a child process.

    ``host`` may be any loopback address (127.x.y.z on Linux): the ports are fixed, so a
    private address keeps tests apart from other controllers on the same machine.
    ``watchdog_scale``: see :class:`LoopbackController`.
    """

    def __init__(
        self,
        ports: Ports | None = None,
        timeout: float = 5.0,
        host: str = "127.0.0.1",
        watchdog_scale: float = 1.0,
    ) -> None:
        self.ports = ports or Ports()
        self.host = host
        self.timeout = timeout
        ctx = mp.get_context("spawn")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(
            target=_serve, args=(child, self.ports, host, watchdog_scale), daemon=True
        )

    def __enter__(self) -> LoopbackProcess:
        self._proc.start()
        if not self._conn.poll(self.timeout):
            self.close()
            raise RuntimeError("loopback controller did not start in time")
        status, msg = self._conn.recv()
        if status != "ready":
            self.close()
            raise RuntimeError(f"loopback controller failed to start: {msg}")
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _ask(self, cmd: str) -> dict:
        if cmd not in _COMMANDS:
            raise ValueError(f"unknown loopback command {cmd!r}")
        self._conn.send(cmd)
        if not self._conn.poll(self.timeout):
            raise RuntimeError(f"loopback controller did not answer {cmd!r}")
        return self._conn.recv()[1]

    def protective_stop(self) -> dict:
        return self._ask("protective_stop")

    def die(self) -> dict:
        return self._ask("die")

    def freeze(self) -> dict:
        return self._ask("freeze")

    def report(self) -> dict:
        return self._ask("report")

    def close(self) -> None:
        """Stop the child and wait for it; kill it if it does not exit in time."""
        if self._proc.is_alive():
            try:
                self._conn.send("stop")
            except (OSError, BrokenPipeError):
                pass
            self._proc.join(self.timeout)
            if self._proc.is_alive():
                self._proc.kill()
                self._proc.join(self.timeout)
        self._conn.close()
