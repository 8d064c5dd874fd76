"""Shared fixtures: the shipped grammars, loaded once per session."""

from __future__ import annotations

import sys

import pytest

from vbc_core.grammar_files import resolve_grammar

#: ur_rtde's native modules. A process that loaded them can hang or crash at exit (their
#: threads outlive the Python objects), so the actuator runs the real client in a child process
#: (``vbc_ur.ur5e.UR5eActuator``; tests: ``vbc_ur.loopback.client``) and this one must never
#: import them.
UR_RTDE_MODULES = ("rtde_control", "rtde_receive", "rtde_io", "dashboard_client", "script_client")


@pytest.fixture(scope="session")
def default_grammar():
    return resolve_grammar("default")


@pytest.fixture(scope="session")
def phase1_grammar():
    return resolve_grammar("phase1")


def pytest_sessionfinish(session, exitstatus):
    """Fail the run if a test loaded ur_rtde into the test process (see UR_RTDE_MODULES)."""
    loaded = sorted(m for m in UR_RTDE_MODULES if m in sys.modules)
    if loaded:
        sys.stderr.write(
            f"\nERROR: ur_rtde was loaded into the pytest process ({', '.join(loaded)}); run the"
            " real client through vbc_ur.ur5e.UR5eActuator (tests: vbc_ur.loopback.client"
            ".ActuatorProcess / call_in_child)\n"
        )
        session.exitstatus = pytest.ExitCode.TESTS_FAILED
