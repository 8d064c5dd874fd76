"""docs/reliability.md names, for every fault, the test that shows it: those tests must exist.

The page is only worth reading while it is true; this keeps each ``path::name`` it cites (and
each ``::name`` that follows one in the same cell) pointing at a real test function.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "reliability.md"


def _cited() -> list[tuple[str, str]]:
    """(test file, function) pairs cited in the page's tables."""
    pairs: list[tuple[str, str]] = []
    for line in DOC.read_text().splitlines():
        if not line.startswith("|"):
            continue
        cell = line.rstrip("|").rsplit("|", 1)[-1]
        for part in re.split(r"[;,]", cell):
            part = part.strip().strip("`")
            m = re.match(r"(tests/[\w/]+\.py)?::(\w+)", part)
            if m is None:
                continue
            path = m.group(1) or (pairs[-1][0] if pairs else "")
            pairs.append((path, m.group(2)))
    return pairs


def _functions(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    return {n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef)}


def test_the_page_cites_tests() -> None:
    assert len(_cited()) >= 40


def test_every_cited_test_exists() -> None:
    missing = []
    for path, name in _cited():
        file = ROOT / path
        if not file.is_file() or name not in _functions(file):
            missing.append(f"{path}::{name}")
    assert not missing, f"docs/reliability.md cites tests that do not exist: {missing}"
