"""A plain (non-editable) install has every module: each folder with an ``__init__.py``
under a mapped package folder is listed in pyproject's ``packages``.

setuptools installs only the packages listed, so a subpackage left out (``vbc_mbc.stages``
was, for four sessions) is missing from ``pip install .`` while the tests, which import from
the source tree, still pass.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_every_package_folder_is_listed_in_pyproject() -> None:
    setup = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"][
        "setuptools"]
    listed = set(setup["packages"])
    found = set()
    for name, folder in setup["package-dir"].items():
        base = ROOT / folder
        for init in base.rglob("__init__.py"):
            rel = init.parent.relative_to(base)
            if "__pycache__" in rel.parts:
                continue
            found.add(".".join((name, *rel.parts)))
    assert found - listed == set(), f"packages missing from pyproject: {sorted(found - listed)}"
    assert listed - found == set(), f"packages listed with no folder: {sorted(listed - found)}"
