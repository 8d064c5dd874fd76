"""Shared fixtures: the shipped grammars, loaded once per session."""

from __future__ import annotations

import pytest

from vbc_core.grammar_files import resolve_grammar


@pytest.fixture(scope="session")
def default_grammar():
    return resolve_grammar("default")


@pytest.fixture(scope="session")
def phase1_grammar():
    return resolve_grammar("phase1")


_exit_status: int | None = None


def pytest_sessionfinish(session, exitstatus):
    global _exit_status
    _exit_status = int(exitstatus)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    """The ur_rtde client's native threads can hang or crash the interpreter at shutdown (seen
    after the loopback tests passed): once pytest has reported, leave without running them."""
    import os
    import sys

    if _exit_status is not None and any(m.startswith(("rtde_", "ur_rtde")) for m in sys.modules):
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_exit_status)
