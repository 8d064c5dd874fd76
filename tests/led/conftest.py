"""Shared fixtures: the firmware host program compiled once per test session with gcc."""

from __future__ import annotations

import subprocess
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from vbc_led.firmware import build_host_program, find_compiler


@pytest.fixture(scope="session")
def host_program(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The compiled ``vbc_led_host`` (the real firmware core built for this machine)."""
    if find_compiler() is None:
        pytest.skip("no C compiler (cc/gcc/clang) on PATH: cannot build the firmware host program")
    return build_host_program(tmp_path_factory.mktemp("vbc_led_host"))


class HostOnPty:
    """A running host program on a pty: ``port`` to open, ``log`` with its LED transitions."""

    def __init__(self, exe: Path, log: Path) -> None:
        self.log = log
        self.proc = subprocess.Popen(
            [str(exe), "--pty", "--log", str(log)], stdout=subprocess.PIPE, text=True
        )
        assert self.proc.stdout is not None
        first = self.proc.stdout.readline().split()
        assert first and first[0] == "PTY", f"host program said {first!r}"
        self.port = first[1]

    def transitions(self) -> list[tuple[int, int]]:
        """``(level, t_us)`` for every logged LED change."""
        out = []
        for line in self.log.read_text().splitlines():
            word, level, t = line.split()
            assert word == "LED"
            out.append((int(level), int(t)))
        return out

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait(timeout=5)


@pytest.fixture()
def host_pty(host_program: Path, tmp_path: Path) -> Iterator[HostOnPty]:
    host = HostOnPty(host_program, tmp_path / "led.log")
    try:
        yield host
    finally:
        host.kill()


Script = list[tuple[int, str]]
VirtualRun = Callable[..., tuple[list[str], list[tuple[int, int]]]]


@pytest.fixture()
def run_virtual(host_program: Path) -> VirtualRun:
    """Feed ``(t_us, line)`` pairs to the host program's virtual clock; get replies and LED log."""
    return lambda script, poll_us=0: _run_virtual(host_program, script, poll_us)


def _run_virtual(exe: Path, script: Script, poll_us: int) -> tuple[list[str], list]:
    text = "".join(f"{t} {line}\n" for t, line in script)
    proc = subprocess.run(
        [str(exe), "--virtual", "--poll-us", str(poll_us)],
        input=text,
        capture_output=True,
        text=True,
        timeout=10,
        check=True,
    )
    log = []
    for line in proc.stderr.splitlines():
        word, level, t = line.split()
        log.append((int(level), int(t)))
    return proc.stdout.splitlines(), log
