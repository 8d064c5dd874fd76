"""The parser-noise experiment (examples/parser_noise.py) runs and accounts for every session."""

from __future__ import annotations

import runpy
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "examples" / "parser_noise.py"


def test_parser_noise_table(monkeypatch, capsys) -> None:
    monkeypatch.setattr(sys, "argv", [str(SCRIPT), "--sessions", "3", "--sigma", "0.1", "0.3"])
    runpy.run_path(str(SCRIPT), run_name="__main__")
    rows = [r for r in capsys.readouterr().out.splitlines() if r.startswith("| 0.")]
    assert [r.split(" | ")[1] for r in rows] == ["contested held", "taken at once"] * 2
    for r in rows:
        cells = r.strip("| ").split(" | ")
        ok, refused = (float(c.rstrip(" %")) for c in cells[2:4])
        wrong = float(cells[4].split(" %")[0])
        assert abs(ok + refused + wrong - 100.0) < 0.2
        assert cells[4].endswith("/39)")  # 13 messages x 3 sessions
    # At sigma 0.1 every symbol rounds right far more often than not.
    assert float(rows[0].split(" | ")[2].rstrip(" %")) > 90.0
