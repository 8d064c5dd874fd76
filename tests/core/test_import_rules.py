"""The import rules between the core and the plugin packages, read off the source with ``ast``.

* ``vbc_core`` imports no plugin package (it reaches backends through the plugin manager);
* a plugin package imports another only through that package's declared public surface: its
  root (names in its ``__all__``, when it has one) and the modules in its ``PUBLIC_MODULES``;
* no two plugin packages import each other, directly or round a longer loop;
* no modality name appears in ``vbc_core`` (modality-specific options come from the specs).

Imports inside functions count: a lazy import is still a dependency.
"""

from __future__ import annotations

import ast
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def packages(root: Path) -> dict[str, Path]:
    """Top-level package -> its folder, from pyproject's ``package-dir``."""
    data = tomllib.loads((root / "pyproject.toml").read_text(encoding="utf-8"))
    dirs = data["tool"]["setuptools"]["package-dir"]
    return {name: root / path for name, path in dirs.items() if "." not in name}


@dataclass(frozen=True)
class Import:
    file: str
    line: int
    module: str  # absolute dotted module imported from
    names: tuple[str, ...]  # the names taken from it (empty for ``import module``)


def imports_of(folder: Path, package: str) -> list[Import]:
    """Every absolute import in ``folder`` (relative ones stay inside the package)."""
    out = []
    for f in sorted(folder.rglob("*.py")):
        tree = ast.parse(f.read_text(encoding="utf-8"), filename=str(f))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                out += [Import(str(f), node.lineno, a.name, ()) for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                out.append(Import(str(f), node.lineno, node.module,
                                  tuple(a.name for a in node.names)))
    return out


def _literal(folder: Path, name: str) -> tuple[str, ...] | None:
    """The strings assigned to ``name`` in the package's ``__init__.py`` (None: not set)."""
    init = folder / "__init__.py"
    if not init.exists():
        return None
    for node in ast.parse(init.read_text(encoding="utf-8")).body:
        targets = ([node.target] if isinstance(node, ast.AnnAssign) else
                   node.targets if isinstance(node, ast.Assign) else [])
        if any(isinstance(t, ast.Name) and t.id == name for t in targets) and node.value:
            return tuple(ast.literal_eval(node.value))
    return None


def violations(root: Path) -> list[str]:
    """Every import breaking the first two rules, and every loop between plugin packages."""
    pkgs = packages(root)
    plugins = {n: d for n, d in pkgs.items() if n != "vbc_core"}
    public = {n: _literal(d, "PUBLIC_MODULES") for n, d in plugins.items()}
    exported = {n: _literal(d, "__all__") for n, d in plugins.items()}
    bad: list[str] = []
    graph: dict[str, set[str]] = {n: set() for n in plugins}
    for me, folder in pkgs.items():
        for imp in imports_of(folder, me):
            top, _, rest = imp.module.partition(".")
            if top not in plugins or top == me:
                continue
            where = f"{Path(imp.file).relative_to(root)}:{imp.line}"
            if me == "vbc_core":
                bad.append(f"{where}: the core imports the plugin package {imp.module}")
                continue
            graph[me].add(top)
            if public[top] is None:
                bad.append(f"{where}: {top} declares no PUBLIC_MODULES")
                continue
            if rest:
                if rest.split(".")[0] not in public[top]:
                    bad.append(f"{where}: {imp.module} is not a public module of {top} "
                               f"(PUBLIC_MODULES: {', '.join(public[top]) or 'none'})")
            elif imp.names and exported[top] is not None:
                hidden = [n for n in imp.names
                          if n not in exported[top] and n not in public[top]]
                if hidden:
                    bad.append(f"{where}: {', '.join(hidden)} not in {top}.__all__")
    bad += [f"import loop between plugin packages: {' -> '.join(c)}" for c in cycles(graph)]
    return bad


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One loop per strongly connected group of packages (depth-first search)."""
    found: list[list[str]] = []
    state: dict[str, int] = {}  # 1 on the path, 2 done

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                found.append(path[path.index(nxt):] + [node, nxt] if nxt in path
                             else [node, nxt])
            elif nxt not in state:
                visit(nxt, path + [node])
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [])
    return found


def test_the_import_rules_hold():
    assert violations(ROOT) == []


def test_no_modality_name_appears_in_the_core():
    from vbc_core.plugins import PluginManager

    names = sorted(PluginManager(autoload=False).modalities())
    assert len(names) >= 3  # the built-in modalities loaded: the test below means something
    word = re.compile(rf"(?<![\w.])({'|'.join(map(re.escape, names))})(?!\w)", re.I)
    hits = [f"{f.relative_to(ROOT)}:{n}: {line.strip()}"
            for f in sorted((ROOT / "vbc_core").rglob("*.py"))
            for n, line in enumerate(f.read_text(encoding="utf-8").splitlines(), 1)
            if word.search(line)]
    assert hits == []


def _tree(tmp_path: Path, files: dict[str, str]) -> Path:
    dirs = {"vbc_core": "vbc_core", "vbc_a": "plugins/vbc_a", "vbc_b": "plugins/vbc_b"}
    (tmp_path / "pyproject.toml").write_text(
        "[tool.setuptools.package-dir]\n" + "".join(f'{k} = "{v}"\n' for k, v in dirs.items()))
    for path, text in files.items():
        f = tmp_path / path
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text(text)
    return tmp_path


@pytest.mark.parametrize("files, expected", [
    ({"vbc_core/cli.py": "def f():\n    from vbc_a.writer import W\n"},
     "the core imports the plugin package vbc_a.writer"),
    ({"plugins/vbc_a/__init__.py": "PUBLIC_MODULES = ('encoder',)\n",
      "plugins/vbc_b/__init__.py": "PUBLIC_MODULES = ()\n",
      "plugins/vbc_b/x.py": "from vbc_a.decoder import D\n"},
     "vbc_a.decoder is not a public module of vbc_a"),
    ({"plugins/vbc_a/__init__.py": "__all__ = ['A']\nPUBLIC_MODULES = ()\n",
      "plugins/vbc_b/__init__.py": "PUBLIC_MODULES = ()\n",
      "plugins/vbc_b/x.py": "from vbc_a import _private\n"},
     "_private not in vbc_a.__all__"),
    ({"plugins/vbc_a/__init__.py": "PUBLIC_MODULES = ('m',)\n",
      "plugins/vbc_a/m.py": "import vbc_b.m\n",
      "plugins/vbc_b/__init__.py": "PUBLIC_MODULES = ('m',)\n",
      "plugins/vbc_b/m.py": "def f():\n    import vbc_a.m\n"},
     "import loop between plugin packages: vbc_a -> vbc_b -> vbc_a"),
    ({"plugins/vbc_a/__init__.py": "",
      "plugins/vbc_b/__init__.py": "PUBLIC_MODULES = ()\n",
      "plugins/vbc_b/x.py": "import vbc_a\n"},
     "vbc_a declares no PUBLIC_MODULES"),
])
def test_each_rule_catches_its_violation(tmp_path, files, expected):
    found = violations(_tree(tmp_path, files))
    assert any(expected in v for v in found), found


def test_a_clean_tree_passes(tmp_path):
    root = _tree(tmp_path, {
        "vbc_core/cli.py": "from vbc_core.plugins import get_plugin_manager\n",
        "plugins/vbc_a/__init__.py": "__all__ = ['A']\nPUBLIC_MODULES = ('encoder',)\n",
        "plugins/vbc_b/__init__.py": "PUBLIC_MODULES = ()\n",
        "plugins/vbc_b/x.py": "from vbc_a import A\nfrom vbc_a.encoder import encode\n",
    })
    assert violations(root) == []
