"""Shared fixtures: the shipped grammars, loaded once per session; link keys from fixed bytes."""

from __future__ import annotations

import random
import sys
from collections.abc import Callable
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from vbc_core.grammar_files import resolve_grammar
from vbc_core.link import LinkKey
from vbc_core.link_files import KEY_BYTES, write_key

#: ur_rtde's native modules. A process that loaded them can hang or crash at exit (their
#: threads outlive the Python objects), so the actuator runs the real client in a child process
#: (``vbc_ur.ur5e.UR5eActuator``; tests: ``vbc_ur.loopback.client``) and this one must never
#: import them.
UR_RTDE_MODULES = ("rtde_control", "rtde_receive", "rtde_io", "dashboard_client", "script_client")

#: The hypothesis settings of the property tests that draw from the session fixtures (the
#: grammars, link keys and sessions): ``settings.get_profile(PROPERTIES)``, one place for
#: them all. No deadline (a shared machine times an example badly, not the code); the
#: fixture health check is off because those fixtures are read-only, so one value serves
#: every example.
PROPERTIES = "properties"
settings.register_profile(PROPERTIES, max_examples=60, deadline=None,
                          suppress_health_check=[HealthCheck.function_scoped_fixture])


@pytest.fixture(scope="session")
def default_grammar():
    return resolve_grammar("default")


@pytest.fixture(scope="session")
def phase1_grammar():
    return resolve_grammar("phase1")


@pytest.fixture(scope="session")
def session_strategy() -> Callable[..., st.SearchStrategy]:
    """``session_strategy(grammar)``: a hypothesis strategy of the grammar's random sessions
    (``random_session`` on a hypothesis-drawn, reproducible ``Random``)."""
    from vbc_core.grammar.sampling import random_session

    return lambda g: st.randoms(use_true_random=False).map(lambda r: random_session(g, r))


@pytest.fixture(scope="session")
def halt_render(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """``vbc simulate "Atomic -> Halt" --distance 2 --json``, rendered once for every test that
    only reads what it wrote: the video in the default container (its ground truth beside
    it) and, where rosbags is installed, the same frames in a ROS 2 bag (``--out-bag``).

    ``{"video": Path, "bag": Path | None, "summary": its JSON line, "stderr": str}``; run
    as ``vbc`` runs off a terminal (stdout and stderr are not ttys)."""
    import contextlib
    import importlib.util
    import io
    import json

    from vbc_video.writer import DEFAULT_SUFFIX

    from vbc_core.cli import main

    folder = tmp_path_factory.mktemp("halt")
    video = folder / f"halt{DEFAULT_SUFFIX}"
    bag = folder / "halt" if importlib.util.find_spec("rosbags") else None
    argv = ["simulate", "Atomic -> Halt", "--out", str(video), "--distance", "2", "--json"]
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv + (["--out-bag", str(bag)] if bag else []))
    assert code == 0, err.getvalue()
    assert video.exists() and video.with_suffix(".json").exists()
    return {"video": video, "bag": bag, "summary": json.loads(out.getvalue()),
            "stderr": err.getvalue()}


@pytest.fixture(scope="session")
def halt_clip(halt_render: dict) -> Path:
    """The video of :func:`halt_render` (its ground truth beside it)."""
    return halt_render["video"]


def fixed_link_key(seed: int = 1, sender: str = "arm1") -> LinkKey:
    """The link key drawn from ``random.Random(seed)``: the same bytes on every run."""
    return LinkKey(random.Random(seed).randbytes(KEY_BYTES), sender)


@pytest.fixture(scope="session")
def fixed_key(tmp_path_factory: pytest.TempPathFactory) -> Callable[..., Path]:
    """A factory: ``fixed_key(path=None, seed=1, sender="arm1")`` writes the key file of
    :func:`fixed_link_key` (at ``path``, or in a new temporary folder) and returns its path.

    Tests that simulate or decode video with a key must use it, not ``vbc keygen``: the link
    tag's bits depend on the key, so a random key renders a different clip on every run (CI
    once failed on a key that made a damaged clip read differently)."""

    def make(path: str | Path | None = None, seed: int = 1, sender: str = "arm1") -> Path:
        p = Path(path) if path is not None else tmp_path_factory.mktemp("key") / "pair.key"
        write_key(p, fixed_link_key(seed, sender))
        return p

    return make


@pytest.fixture(scope="session")
def signed_lbc_halt(tmp_path_factory: pytest.TempPathFactory,
                    fixed_key: Callable[..., Path]) -> tuple[Path, Path, Path]:
    """``vbc simulate --modality lbc --key KEY --link-state tx.json "Atomic -> Halt"``: an
    authenticated session on the LED, counter 1 (the first of a new state file), rendered
    once for the link and LED-answer tests that read it. ``(key, video, tx state)``; the
    key is :func:`fixed_key`'s (seed 1, sender arm1)."""
    from vbc_core.cli import main

    folder = tmp_path_factory.mktemp("signed_lbc")
    key, video, tx = fixed_key(folder / "pair.key"), folder / "halt.mp4", folder / "tx.json"
    assert main(["simulate", "--modality", "lbc", "--key", str(key), "--link-state", str(tx),
                 "Atomic -> Halt", "--out", str(video), "--no-progress"]) == 0
    return key, video, tx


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
