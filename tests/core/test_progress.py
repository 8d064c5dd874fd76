"""Progress bars: drawn on a terminal, nothing in a pipe or when turned off."""

from __future__ import annotations

import io

from vbc_core import progress


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def run_bar(monkeypatch, stream, requested=True) -> str:
    monkeypatch.setattr("sys.stderr", stream)
    with progress.bar(3, requested, desc="work", unit="clip") as b:
        for _ in range(3):
            b.update(1)
    progress.write("a line", requested)
    return stream.getvalue()


def test_a_terminal_gets_a_bar_and_lines(monkeypatch):
    text = run_bar(monkeypatch, Terminal())
    assert "work:" in text and "/3 [" in text and "a line\n" in text


def test_a_pipe_gets_nothing(monkeypatch):
    assert run_bar(monkeypatch, io.StringIO()) == ""


def test_no_progress_gets_nothing_on_a_terminal(monkeypatch):
    assert run_bar(monkeypatch, Terminal(), requested=False) == ""
