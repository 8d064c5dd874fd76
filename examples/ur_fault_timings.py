"""How long ``vbc send --actuator ur5e`` takes to end on UR controller faults and on Ctrl-C
(issue 30, item 1): the figures in docs/ur5e.md.

Uses the fake controllers of ``tests/faults/test_ur_connect.py`` (private 127.x.y.z loopback
addresses, Linux) and the loopback controller; each case runs ``--runs`` times. Times are from
the event (the controller's first accept, the Ctrl-C, the freeze) to vbc's exit, so vbc's own
start-up is not in them.

    PYTHONPATH=.:plugins python examples/ur_fault_timings.py --runs 3
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import time
from pathlib import Path

from vbc_ur.loopback import LoopbackProcess

_spec = importlib.util.spec_from_file_location(
    "ur_faults", Path(__file__).resolve().parents[1] / "tests" / "faults" / "test_ur_connect.py"
)
assert _spec is not None and _spec.loader is not None
faults = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(faults)


def on_fake(answer_probe: bool, ctrl_c: bool) -> str:
    ctl = faults.FakeController(answer_probe)
    proc = faults.start_vbc("send", "--actuator", "ur5e", "--host", ctl.host, faults.MESSAGE)
    try:
        if not ctrl_c:
            code, lines, ended = faults.finish(proc)
            return f"{ended - ctl.first_accept:.2f} s, exit {code}: {lines[-1]}"
        if answer_probe:  # the client's own connection: it is inside its constructor
            faults.wait_for(ctl.client_connected.is_set, 60.0, proc)
            time.sleep(0.3)
        else:
            faults.wait_for(lambda: ctl.first_accept is not None, 60.0, proc)
        sent = faults.ctrl_c(proc)
        code, lines, ended = faults.finish(proc)
        return f"{ended - sent:.2f} s, exit {code}: {lines[-1]}"
    finally:
        ctl.close()


def on_loopback(ready, fault: str) -> str:  # noqa: ANN001
    host = faults.private_host()
    with LoopbackProcess(host=host, timeout=30.0) as ctl:
        proc = faults.start_vbc("send", "--actuator", "ur5e", "--host", host, faults.MESSAGE)
        faults.wait_for(lambda: ready(ctl.report()), 60.0, proc)
        if fault == "freeze":
            sent = time.monotonic()
            ctl.freeze()
        else:
            sent = faults.ctrl_c(proc)
        code, lines, ended = faults.finish(proc)
        rep = ctl.report()
    state = "stopped" if rep["runtime_state"] == 1 else "running"
    last = [c for _, c in rep["commands"]][-2:]
    return (
        f"{ended - sent:.2f} s, exit {code}: {lines[-1]} | program {state},"
        f" dashboard stop {'stop' in rep['dashboard']}, last commands {last}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    runs = ap.parse_args().runs
    streaming = lambda rep: len(rep["servo_targets"]) > 50  # noqa: E731
    cases = [
        ("silent controller, first accept -> exit", lambda: on_fake(False, False)),
        ("Ctrl-C while probing a silent controller", lambda: on_fake(False, True)),
        ("Ctrl-C in the client's receive constructor", lambda: on_fake(True, True)),
        ("Ctrl-C as the control script arrives", lambda: on_loopback(
            lambda rep: rep["scripts"] > 0, "ctrl-c")),
        ("Ctrl-C mid-session", lambda: on_loopback(streaming, "ctrl-c")),
        ("controller freezes mid-session", lambda: on_loopback(streaming, "freeze")),
    ]
    print(f"load average {os.getloadavg()[0]:.1f}")
    for name, run in cases:
        for _ in range(runs):
            print(f"{name}: {run()}", flush=True)
    print(f"load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
