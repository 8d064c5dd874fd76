"""Fault injection: ``vbc send --log`` to a path that cannot be written (issue 30, item 8).

The log is opened before anything else happens — before a dry run plans, before a controller
is contacted — so a bad path is one error line and nothing moves; a dry run writes the planned
path to it.
"""

from __future__ import annotations

import json
import socket

import numpy as np
import pytest
from vbc_ur.loopback import private_host
from vbc_ur.session_log import read_log_csv

from vbc_core.cli import main

MESSAGE = "Atomic -> Halt"


def error_lines(capsys) -> list[str]:  # noqa: ANN001
    return [line for line in capsys.readouterr().err.splitlines() if line.startswith("vbc:")]


@pytest.mark.parametrize("actuator", ["ur5e", "sim"])
def test_dry_run_log_to_a_missing_folder_is_refused(actuator, tmp_path, capsys):
    bad = tmp_path / "missing" / "x.csv"
    code = main(["send", "--actuator", actuator, "--dry-run", "--log", str(bad), MESSAGE])
    assert code == 1
    assert error_lines(capsys) == [
        f"vbc: error: --log {bad}: cannot write it (No such file or directory)"
    ]
    assert not bad.parent.exists()


def test_log_to_a_folder_is_refused_before_the_controller_is_contacted(tmp_path, capsys):
    """A listener on the RTDE port of a private loopback address stands in for the
    controller: nobody connects to it."""
    host = private_host()
    with socket.create_server((host, 30004)) as srv:
        srv.settimeout(0.0)
        code = main(["send", "--actuator", "ur5e", "--host", host, "--log", str(tmp_path),
                     MESSAGE])
        with pytest.raises(BlockingIOError):
            srv.accept()
    assert code == 1
    (line,) = error_lines(capsys)
    assert line.startswith(f"vbc: error: --log {tmp_path}: cannot write it")


def test_dry_run_writes_the_planned_path(tmp_path, capsys):
    out = tmp_path / "plan.csv"
    code = main(["send", "--actuator", "ur5e", "--dry-run", "--log", str(out), MESSAGE])
    assert code == 0
    plan = json.loads(capsys.readouterr().out)
    rows = read_log_csv(out)
    assert len(rows) == plan["waypoints"]
    assert np.allclose(np.diff(rows[:, 0]), 0.002)  # one row per 500 Hz period
    # In the window's plane (the default window faces base -y), with its orientation.
    window = plan["window_pose"]
    assert np.allclose(rows[:, 3], window[1]) and np.allclose(rows[:, 5:8], window[3:])
    assert np.ptp(rows[:, 2]) > 0.01 and np.ptp(rows[:, 4]) > 0.01  # it moves in that plane
    assert np.all(np.isnan(rows[:, 1])) and np.all(np.isnan(rows[:, 8:]))  # nothing measured


def test_a_refused_dry_run_leaves_no_log(tmp_path, capsys):
    out = tmp_path / "plan.csv"
    # A window 3 m away: outside the safety box, refused by pre-flight.
    code = main(["send", "--actuator", "ur5e", "--dry-run", "--window-pose", "3,0,0.5,0,0,0",
                 "--log", str(out), MESSAGE])
    assert code == 1
    (line,) = error_lines(capsys)
    assert "pre-flight refused" in line
    assert not out.exists()
