"""Protocol-contract tests: the REAL ur_rtde client against the loopback controller.

These check the conversation (what arrives, in which order, what happens on faults), not
motion quality: the loopback controller's kinematics are a simple model. The ports are fixed
(30004, 29999, 30002, 30003), so each controller listens on a private loopback address.

The client runs in a spawned child process (:mod:`vbc_ur.loopback.client`), the controller in
another: this process never loads ur_rtde's native modules, whose threads made its exit hang or
crash. Leaving an ``ActuatorProcess`` block also checks that the client's process exited by
itself with code 0.
"""

import importlib.util
import time

import numpy as np
import pytest

if importlib.util.find_spec("rtde_control") is None:
    pytest.skip("ur_rtde is not installed", allow_module_level=True)

from vbc_ur.actuator import SafetyGateError, blended_path  # noqa: E402
from vbc_ur.loopback import LoopbackProcess, private_host  # noqa: E402
from vbc_ur.loopback.client import (  # noqa: E402
    ActuatorProcess,
    ClientChildError,
    call_in_child,
    probe_receive_and_dashboard,
)
from vbc_ur.session_log import SessionStopped, read_log_csv  # noqa: E402
from vbc_ur.window import DEFAULT_WINDOW_POSE, Window  # noqa: E402

pytestmark = pytest.mark.loopback

CMD_MOVEL, CMD_SERVOL, CMD_SERVO_STOP, CMD_WATCHDOG, CMD_STOP_SCRIPT = 3, 24, 16, 35, 255
CMD_GET_TCP_OFFSET = 40


@pytest.fixture
def controller():
    """A loopback controller on a private address (127.x.y.z): the UR ports are fixed, and
    another test run on the same machine (or a controller on 127.0.0.1) must not collide."""
    with LoopbackProcess(host=private_host(), timeout=30.0) as ctl:
        yield ctl


def circle(duration=1.0, speed=0.1, r=0.02):
    t = np.arange(0.0, duration, 0.002)
    om = speed / r
    return t, np.stack([r * np.cos(om * t) - r, r * np.sin(om * t)], axis=1)


def window_offset(dx=0.02):
    """A window 2 cm beside the controller's start pose, so the session needs an approach."""
    pose = list(DEFAULT_WINDOW_POSE)
    pose[0] += dx
    return pose


def test_whole_session_arrives_in_order(controller, tmp_path):
    t, xy = circle()
    log = tmp_path / "session.csv"
    with ActuatorProcess(
        host=controller.host, window_pose=window_offset(), stale_timeout=0.5
    ) as act:
        res = act.execute(t, xy, log_path=log)
    assert res.completed, res.stop_reason
    assert res.info["stop_commands"] == {"servoStop": True, "stopScript": True}
    rep = controller.report()
    cmds = [c for _, c in rep["commands"]]
    assert not any("watchdog" in e for e in rep["events"]), rep["events"]
    # TCP offset query (pre-flight), approach moveL, the watchdog, the servo stream,
    # servoStop, stopScript - in this order.
    assert cmds == [
        CMD_GET_TCP_OFFSET,
        CMD_MOVEL,
        CMD_WATCHDOG,
        CMD_SERVOL,
        CMD_SERVO_STOP,
        CMD_STOP_SCRIPT,
    ]
    assert rep["scripts"] == 1 and rep["dashboard"]
    sent = np.array([p for _, p in rep["servo_targets"]])
    win = Window.from_pose(res.info["window_pose"])
    planned = win.poses(res.commanded_xy)
    # Every servoL package carried a planned pose, in time order, from the first sample to the
    # last; a late period skips samples (a busy host) rather than stretching the timing.
    idx = [int(np.argmin(np.abs(planned[:, :3] - p[:3]).sum(axis=1))) for p in sent]
    assert np.allclose(planned[idx], sent, atol=1e-9)
    assert idx[0] == 0 and idx[-1] == len(planned) - 1 and np.all(np.diff(idx) > 0)
    assert len(sent) + res.info["skipped_periods"] == len(planned)
    # The log has commanded and actual poses; the actual ones follow the command.
    rows = read_log_csv(log)
    assert len(rows) == len(sent)
    assert np.all(np.diff(rows[:, 1]) >= 0)  # controller timestamps never go back
    assert np.all(np.isfinite(rows[:, 8:14]))
    # The controller stopped on the commanded path, near its end. How near depends on the
    # machine's load, not the protocol: servoStop halts the simulated arm where it is, and a
    # simulation tick starved for 40 ms left it 3.8 mm short (1 run in 6 on a loaded
    # machine with a 3 mm bound), so the bound is on the path, not on time.
    gap = np.linalg.norm(sent[:, :3] - rep["tcp"][:3], axis=1)
    nearest = int(np.argmin(gap))
    assert gap[nearest] < 1e-3
    assert nearest >= 0.75 * (len(sent) - 1)
    res.raise_for_stop()  # completed: no exception


def test_receive_and_dashboard_contract(controller):
    seen = call_in_child(probe_receive_and_dashboard, controller.host, 500.0)
    assert seen["timestamp_1"] > seen["timestamp_0"]
    assert np.allclose(seen["tcp_pose"], DEFAULT_WINDOW_POSE, atol=1e-9)
    assert seen["safety_mode"] == 1 and seen["robot_mode"] == 7
    assert seen["dashboard_connected"]
    assert "RUNNING" in seen["dashboard_robotmode"]
    assert seen["dashboard_remote_control"]


def test_protective_stop_mid_session_stops_cleanly(controller):
    t, xy = circle(duration=2.5)
    with ActuatorProcess(host=controller.host, stale_timeout=0.5) as act:
        act.start(t, xy)
        time.sleep(0.7)
        controller.protective_stop()
        assert act.wait(10.0)
        res = act.result()
        assert not res.completed
        assert "PROTECTIVE_STOP" in res.stop_reason
        assert 0.1 < res.stopped_at < 2.0
        with pytest.raises(SessionStopped, match="stopped at t="):
            res.raise_for_stop()
    # Nothing was commanded after the stop; the session did not try to move on.
    rep = controller.report()
    assert len(rep["servo_targets"]) < len(t)


def test_no_motion_while_protectively_stopped(controller):
    controller.protective_stop()
    t, xy = circle()
    with (
        ActuatorProcess(host=controller.host, connect_timeout=5.0) as act,
        pytest.raises(SafetyGateError, match="PROTECTIVE_STOP"),
    ):
        act.execute(t, xy)
    rep = controller.report()
    assert not rep["servo_targets"] and rep["scripts"] == 0  # no script, no motion


def test_controller_dies_mid_session_clear_error_bounded(controller):
    t, xy = circle(duration=2.5)
    with ActuatorProcess(
        host=controller.host, call_timeout=1.0, connect_timeout=3.0, stale_timeout=0.5
    ) as act:
        act.start(t, xy)
        time.sleep(0.7)
        t_die = time.monotonic()
        controller.die()
        try:
            assert act.wait(15.0), "the session hung after the controller died"
            assert time.monotonic() - t_die < 15.0
            res = act.result()
        except ClientChildError as exc:
            if "exit code -11" not in str(exc):
                raise
            # ur_rtde 1.6.5's own threads sometimes crash (SIGSEGV) on the reset connection:
            # about 1 run in 15 here, the client's process dies within a second, which is
            # bounded but not the clear stop reason this test is about (docs/ur5e.md).
            assert time.monotonic() - t_die < 15.0
            pytest.xfail(f"ur_rtde crashed on the dead controller's reset: {exc}")
        assert not res.completed and res.stopped_at < 2.0
        assert any(w in res.stop_reason for w in ("connection", "client error", "answer"))


def test_controller_hangs_mid_session_detected_quickly(controller):
    t, xy = circle(duration=2.5)
    with ActuatorProcess(host=controller.host, call_timeout=1.0, stale_timeout=0.2) as act:
        act.start(t, xy)
        time.sleep(0.7)
        t_freeze = time.monotonic()
        controller.freeze()
        assert act.wait(10.0)
        assert time.monotonic() - t_freeze < 5.0
        res = act.result()
        assert not res.completed and "no fresh data" in res.stop_reason


def test_interrupt_stops_then_ends_script(controller):
    t, xy = circle(duration=2.5)
    with ActuatorProcess(host=controller.host, stale_timeout=0.5) as act:
        act.start(t, xy)
        time.sleep(0.7)
        act.interrupt()  # what Ctrl-C does from the CLI's signal handler
        assert act.wait(10.0)
        res = act.result()
        assert not res.completed and res.stop_reason == "interrupted"
        cmds = [c for _, c in controller.report()["commands"]]
        assert cmds[-2:] == [CMD_SERVO_STOP, CMD_STOP_SCRIPT]


def test_path_mode_sends_one_blended_movel(controller):
    t, xy = circle(duration=1.0, speed=0.05)
    with ActuatorProcess(host=controller.host, mode="path", stale_timeout=0.5) as act:
        res = act.execute(t, xy)
    win = Window.from_pose(res.info["window_pose"])
    assert res.completed, res.stop_reason
    rep = controller.report()
    cmds = [c for _, c in rep["commands"]]
    # ur_rtde re-uploads its script with the path injected, then runs it once (command 45).
    assert cmds.count(45) == 1 and CMD_SERVOL not in cmds and cmds[-1] == CMD_STOP_SCRIPT
    planned = blended_path(res.commanded_t, win.poses(res.commanded_xy), 2.5)
    got = np.array([p for p, _ in rep["move_path"]])
    assert got.shape == (len(planned), 6)
    # The client writes poses with 6 significant digits into the script.
    assert np.allclose(got, np.array(planned)[:, :6], atol=5e-6)


def test_protective_stop_during_approach(controller):
    t, xy = circle(duration=1.0)
    # 8 cm away at 0.05 m/s: the approach takes well over a second.
    with ActuatorProcess(
        host=controller.host,
        window_pose=window_offset(0.08),
        approach_speed=0.05,
        stale_timeout=0.5,
    ) as act:
        act.start(t, xy)
        time.sleep(0.8)
        controller.protective_stop()
        assert act.wait(10.0)
        res = act.result()
        assert not res.completed and "approach stopped" in res.stop_reason
        assert "PROTECTIVE_STOP" in res.stop_reason and res.stopped_at == 0.0
        assert not controller.report()["servo_targets"]  # the servo stream never started
