"""Fault injection: a UR controller that accepts and then says nothing, and Ctrl-C at each stage
of ``vbc send --actuator ur5e`` (issue 30, item 1).

``vbc`` runs as a subprocess in its own session, and Ctrl-C is SIGINT to that whole process
group, as a terminal sends it (so the ur_rtde child gets it too). The fake controllers listen on
a private loopback address (127.x.y.z): the UR ports are fixed, and this keeps them apart from
any other controller on the machine. Elapsed times are measured from the event the bound is
about (the server's first accept, the signal), not from vbc's own start-up, and each bound
allows for a loaded machine: it is the product's figure plus what the same vbc process took,
in the same test, to start and reach the fault (``start_up``). Waits are on conditions with
generous deadlines that only a hang reaches.
"""

from __future__ import annotations

import importlib.util
import os
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from vbc_ur import rtde_protocol as rp
from vbc_ur.actuator import URConnectionError
from vbc_ur.loopback import LoopbackProcess, private_host
from vbc_ur.ur5e import UR5eActuator

RTDE, DASHBOARD = 30004, 29999
CMD_SERVO_STOP, CMD_STOP_SCRIPT = 16, 255
MESSAGE = "Atomic -> Halt"


class FakeController:
    """RTDE and dashboard listeners that accept every connection and never close one.

    ``answer_probe=False``: silent. ``True``: answers the protocol-version request and greets
    on the dashboard (what vbc's probe asks), then is silent — a controller that hangs right
    after the handshake, so the real client blocks inside its constructor.
    """

    def __init__(self, answer_probe: bool) -> None:
        self.answer_probe = answer_probe
        self.host = private_host()
        self.first_accept: float | None = None
        self.rtde_connections = 0
        self.client_connected = threading.Event()  # a second RTDE connection: the client's
        self.client_connected_at: float | None = None
        self._stop = threading.Event()
        self._socks: list[socket.socket] = []
        for port, serve in ((RTDE, self._rtde), (DASHBOARD, self._dashboard)):
            ls = socket.create_server((self.host, port))
            self._socks.append(ls)
            threading.Thread(target=self._accept, args=(ls, serve), daemon=True).start()

    def _accept(self, ls: socket.socket, serve) -> None:  # noqa: ANN001
        while not self._stop.is_set():
            try:
                conn, _ = ls.accept()
            except OSError:
                return
            if self.first_accept is None:
                self.first_accept = time.monotonic()
            self._socks.append(conn)
            threading.Thread(target=serve, args=(conn,), daemon=True).start()

    def _rtde(self, conn: socket.socket) -> None:
        self.rtde_connections += 1
        if self.rtde_connections >= 2:
            self.client_connected_at = time.monotonic()
            self.client_connected.set()
        buf = b""
        while not self._stop.is_set():
            try:
                chunk = conn.recv(4096)
            except OSError:
                return
            if not chunk:
                return
            packets, buf = rp.split_packets(buf + chunk)
            for ptype, _ in packets:
                if self.answer_probe and ptype == rp.REQUEST_PROTOCOL_VERSION:
                    conn.sendall(rp.pack(ptype, b"\x01"))

    def _dashboard(self, conn: socket.socket) -> None:
        if self.answer_probe:
            conn.sendall(b"Connected: Universal Robots Dashboard Server\n")

    def close(self) -> None:
        self._stop.set()
        for s in self._socks:
            s.close()


@pytest.fixture
def silent():
    ctl = FakeController(answer_probe=False)
    yield ctl
    ctl.close()


@pytest.fixture
def hangs_after_handshake():
    ctl = FakeController(answer_probe=True)
    yield ctl
    ctl.close()


#: Longest wait for a fault to be reached or for vbc to exit: only a hang takes this long.
HANG = 300.0
#: The loopback controller's watchdog stretched 20 times (2 s at vbc's 10 Hz): these tests are
#: about Ctrl-C and a frozen controller, and on a loaded host the client's servo loop stalls
#: longer than the real 100 ms (its session then ends before the fault is reached).
RELAXED_WATCHDOG = 20.0


def start_vbc(*args: str) -> subprocess.Popen:
    """``vbc ARGS`` in its own session; ``proc.started`` is when it was started."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))  # this checkout's vbc
    proc = subprocess.Popen(
        [sys.executable, "-m", "vbc_core.cli", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,
    )
    proc.started = time.monotonic()  # type: ignore[attr-defined]
    return proc


def start_up(proc: subprocess.Popen, reached: float) -> float:
    """Seconds from starting ``proc`` to ``reached`` (when it reached the fault): the
    allowance for the machine's load that every time bound adds (idle, about a second of
    imports and connecting; a loaded machine stretches it as it stretches the bound)."""
    return reached - proc.started  # type: ignore[attr-defined]


def assert_within(elapsed: float, bound: float, allowance: float, what: str) -> None:
    assert elapsed < bound + allowance, (
        f"{what} took {elapsed:.1f} s: more than {bound:g} s + {allowance:.1f} s of start-up")


def ctrl_c(proc: subprocess.Popen) -> float:
    """SIGINT to vbc's whole process group, as a terminal sends it; the time it was sent."""
    os.killpg(proc.pid, signal.SIGINT)
    return time.monotonic()


def wait_for(cond, proc: subprocess.Popen) -> float:  # noqa: ANN001
    """Wait until ``cond()`` (vbc reached the fault); when it did."""
    end = time.monotonic() + HANG
    while not cond():
        assert proc.poll() is None, f"vbc ended early: {proc.communicate()}"
        assert time.monotonic() < end, "the fault was never reached"
        time.sleep(0.01)
    return time.monotonic()


def finish(proc: subprocess.Popen) -> tuple[int, list[str], float]:
    """Exit code, stderr lines, and when vbc exited."""
    try:
        _, err = proc.communicate(timeout=HANG)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        pytest.fail(f"vbc did not exit within {HANG:g} s")
    return proc.returncode, err.splitlines(), time.monotonic()


def assert_one_error_line(lines: list[str], text: str) -> None:
    """The ``sending:`` progress line, then exactly one ``vbc:`` line; no traceback."""
    assert lines[0].startswith("sending: "), lines
    assert len(lines) == 2, lines
    assert lines[1].startswith("vbc: ") and text in lines[1], lines


def ctrl_c_ends_it(proc: subprocess.Popen, reached: float) -> None:
    """Ctrl-C once vbc ``reached`` the fault: it exits with 130 and one line, within 2 s of
    the signal (plus the load allowance)."""
    sent = ctrl_c(proc)
    code, lines, ended = finish(proc)
    assert code == 130
    assert_one_error_line(lines, "vbc: interrupted")
    assert_within(ended - sent, 2.0, start_up(proc, reached), "the exit after Ctrl-C")


def test_a_silent_controller_is_one_error_line_within_5_s(silent):
    proc = start_vbc("send", "--actuator", "ur5e", "--host", silent.host, MESSAGE)
    code, lines, ended = finish(proc)
    assert code == 1
    assert_one_error_line(lines, f"{silent.host}:30004 (RTDE) accepted the connection but did not")
    assert silent.first_accept is not None
    assert_within(ended - silent.first_accept, 5.0, start_up(proc, silent.first_accept),
                  "giving up on the silent controller")


def test_ctrl_c_while_probing_a_silent_controller(silent):
    proc = start_vbc("send", "--actuator", "ur5e", "--host", silent.host, MESSAGE)
    ctrl_c_ends_it(proc, wait_for(lambda: silent.first_accept is not None, proc))


@pytest.mark.skipif(importlib.util.find_spec("rtde_control") is None, reason="needs ur_rtde")
def test_ctrl_c_while_the_client_blocks_in_its_constructor(hangs_after_handshake):
    """The probe passes; the real client then waits (holding its interpreter's lock) for an
    answer that never comes. Its process is killed; vbc reports the interrupt."""
    ctl = hangs_after_handshake
    proc = start_vbc("send", "--actuator", "ur5e", "--host", ctl.host, MESSAGE)
    reached = wait_for(ctl.client_connected.is_set, proc)
    time.sleep(0.3)  # well inside the constructor (earlier, it is inside it all the same)
    ctrl_c_ends_it(proc, reached)


@pytest.mark.skipif(importlib.util.find_spec("rtde_control") is None, reason="needs ur_rtde")
def test_ctrl_c_mid_session_stops_the_arm():
    """On the loopback controller: Ctrl-C while servoL streams ends vbc quickly, after
    servoStop and stopScript reached the controller."""
    host = private_host()
    with LoopbackProcess(host=host, timeout=HANG, watchdog_scale=RELAXED_WATCHDOG) as ctl:
        proc = start_vbc("send", "--actuator", "ur5e", "--host", host, MESSAGE)
        ctrl_c_ends_it(proc, wait_for(lambda: len(ctl.report()["servo_targets"]) > 50, proc))
        cmds = [c for _, c in ctl.report()["commands"]]
    assert cmds[-2:] == [CMD_SERVO_STOP, CMD_STOP_SCRIPT]


@pytest.mark.skipif(importlib.util.find_spec("rtde_control") is None, reason="needs ur_rtde")
def test_ctrl_c_while_the_control_script_starts_leaves_it_stopped():
    """Ctrl-C the moment the control script reaches the loopback controller (inside the
    control interface's constructor, or just after): however far the client got, vbc ends
    quickly and the controller's program is stopped — by the client's stop commands, or by the
    dashboard's stop after its process was killed."""
    host = private_host()
    with LoopbackProcess(host=host, timeout=HANG, watchdog_scale=RELAXED_WATCHDOG) as ctl:
        proc = start_vbc("send", "--actuator", "ur5e", "--host", host, MESSAGE)
        ctrl_c_ends_it(proc, wait_for(lambda: ctl.report()["scripts"] > 0, proc))
        rep = ctl.report()
    assert rep["runtime_state"] == 1  # STOPPED
    stopped_by = [c for _, c in rep["commands"]][-1:] == [CMD_STOP_SCRIPT] or (
        "stop" in rep["dashboard"]
    )
    assert stopped_by, rep


@pytest.mark.skipif(importlib.util.find_spec("rtde_control") is None, reason="needs ur_rtde")
def test_a_client_stuck_in_its_constructor_is_killed_with_one_error(hangs_after_handshake):
    """Without Ctrl-C: the child's silence (no heartbeat while the client holds its lock)
    ends the wait after ``silence_timeout`` with a one-line error, and nothing is left running."""
    t = np.arange(0.0, 0.5, 0.002)
    xy = np.stack([0.01 * np.sin(t), np.zeros_like(t)], axis=1)
    ctl = hangs_after_handshake
    act = UR5eActuator(host=ctl.host, connect_timeout=1.0, call_timeout=0.5)
    began = time.monotonic()
    with act, pytest.raises(URConnectionError, match="during the connection of the receive") as err:
        act.execute(t, xy)
    ended = time.monotonic()
    assert "\n" not in str(err.value) and "was killed" in str(err.value)
    assert act.killed and act.exitcode == -signal.SIGKILL
    assert ctl.client_connected_at is not None
    # The silence bound (4 s here) from the moment the client connected; the allowance is
    # what the client's process took to start and connect.
    assert_within(ended - ctl.client_connected_at, act.silence_timeout,
                  ctl.client_connected_at - began, "killing the stuck client")


@pytest.mark.skipif(importlib.util.find_spec("rtde_control") is None, reason="needs ur_rtde")
def test_a_controller_that_freezes_mid_session_is_one_error_and_a_warning():
    """The loopback controller stops answering while servoL streams: vbc stops the session on
    stale data, tries the dashboard stop (frozen too: one warning), exits 1 with the reason.
    The client's own diagnostics (several lines on its stderr) do not reach vbc's."""
    host = private_host()
    with LoopbackProcess(host=host, timeout=HANG, watchdog_scale=RELAXED_WATCHDOG) as ctl:
        proc = start_vbc("send", "--actuator", "ur5e", "--host", host, MESSAGE)
        reached = wait_for(lambda: len(ctl.report()["servo_targets"]) > 50, proc)
        ctl.freeze()
        frozen = time.monotonic()
        code, lines, ended = finish(proc)
    assert code == 1
    assert lines[0].startswith("sending: ") and len(lines) == 3, lines
    assert lines[1].startswith("vbc: WARNING: ") and "dashboard stop" in lines[1]
    assert lines[2].startswith("vbc: error: session stopped at t=") and "no fresh data" in lines[2]
    # Stale data is seen in 0.1 s; the stop commands then wait call_timeout (1 s) each at most.
    assert_within(ended - frozen, 5.0, start_up(proc, reached), "stopping on the frozen controller")
