"""Against URSim or a real UR5e: skipped unless an environment variable names the host.

    VBC_URSIM_HOST=127.0.0.1 pytest -m ursim tests/ur/test_robot.py
    VBC_UR5E_HOST=192.168.1.10 pytest -m hardware tests/ur/test_robot.py   # the arm MOVES

The hardware test moves the TCP on a 2 cm circle (0.05 m/s) in the plane of its current
pose; clear the workspace and keep the emergency stop at hand. The client runs in a child
process (:mod:`vbc_ur.loopback.client`), so this process never loads ur_rtde.
"""

import importlib.util
import os

import numpy as np
import pytest

if importlib.util.find_spec("rtde_control") is None:
    pytest.skip("ur_rtde is not installed", allow_module_level=True)

from vbc_ur.loopback.client import ActuatorProcess  # noqa: E402
from vbc_ur.preflight import Limits  # noqa: E402

URSIM = os.environ.get("VBC_URSIM_HOST")
UR5E = os.environ.get("VBC_UR5E_HOST")


def small_circle(duration=2.0, speed=0.05, r=0.02):
    t = np.arange(0.0, duration, 0.002)
    om = speed / r
    return t, np.stack([r * np.cos(om * t) - r, r * np.sin(om * t)], axis=1)


def _session(host, tmp_path):
    t, xy = small_circle()
    # A generous box: the window is the robot's current pose, wherever it was left.
    limits = Limits(box_min=(-1.0, -1.0, -0.2), box_max=(1.0, 1.0, 1.2))
    with ActuatorProcess(host=host, limits=limits, connect_timeout=15.0) as act:
        report = act.plan(t, xy)
        assert report.ok, report.format()
        res = act.execute(t, xy, log_path=tmp_path / "log.csv")
    res.raise_for_stop()
    rows = res.log.rows
    # One row per period sent; a late period skips samples instead of stretching the timing.
    assert len(rows) + res.info["skipped_periods"] == len(report.t)
    # On a real controller the actual path must follow the command within a few mm.
    lag = np.abs(rows[:, 8:11] - rows[:, 2:5]).max()
    assert lag < 0.01
    return res


@pytest.mark.ursim
@pytest.mark.skipif(not URSIM, reason="set VBC_URSIM_HOST to a URSim host")
def test_session_on_ursim(tmp_path):
    _session(URSIM, tmp_path)


@pytest.mark.hardware
@pytest.mark.skipif(not UR5E, reason="set VBC_UR5E_HOST to a UR5e (the arm moves)")
def test_session_on_ur5e(tmp_path):
    _session(UR5E, tmp_path)
