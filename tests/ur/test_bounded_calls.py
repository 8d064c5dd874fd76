"""Bounded client calls: a call that never returns is reported, and does not stop the process
from exiting afterwards (what ``vbc send`` needs after a controller froze mid-session)."""

import os
import subprocess
import sys
import textwrap
import threading
import time

import pytest
from vbc_ur.actuator import URConnectionError, _Bounded


def test_a_hung_call_times_out_and_blocks_further_calls():
    calls = _Bounded()
    release = threading.Event()
    assert calls.call("quick", 1.0, lambda x: x + 1, 41) == 42
    t0 = time.monotonic()
    with pytest.raises(URConnectionError, match="no answer from the controller within 0.2 s"):
        calls.call("hang", 0.2, release.wait)
    assert time.monotonic() - t0 < 1.0
    with pytest.raises(URConnectionError, match="an earlier call .* never returned"):
        calls.call("after", 1.0, lambda: None)
    calls.close()  # returns at once: the hung worker is left behind
    release.set()


def test_errors_of_the_call_reach_the_caller():
    calls = _Bounded()

    def fail():
        raise RuntimeError("refused")

    with pytest.raises(RuntimeError, match="refused"):
        calls.call("fail", 1.0, fail)
    assert not calls.hung
    calls.close()


def test_process_exits_after_a_call_hung():
    script = textwrap.dedent(
        """
        import threading
        from vbc_ur.actuator import URConnectionError, _Bounded
        calls = _Bounded()
        try:
            calls.call("hang", 0.1, threading.Event().wait)  # never returns
        except URConnectionError as exc:
            print("reported:", exc, flush=True)
        calls.close()
        """
    )
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))  # this checkout's vbc_ur
    t0 = time.monotonic()
    proc = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=30, env=env
    )
    assert proc.returncode == 0, proc.stderr
    assert "reported: hang: no answer" in proc.stdout
    assert time.monotonic() - t0 < 10.0
