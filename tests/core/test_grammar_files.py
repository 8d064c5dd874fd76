"""Grammar files: the shipped ones load; each bad fixture gives its own specific error."""

from __future__ import annotations

from pathlib import Path

import pytest

from vbc_core.grammar import GrammarError
from vbc_core.grammar_files import load_grammar, resolve_grammar

BAD = sorted((Path(__file__).parent / "bad_grammars").glob("*.toml"))


def _expected(path: Path) -> str:
    first = path.read_text(encoding="utf-8").splitlines()[0]
    assert first.startswith("# expect: "), path
    return first.removeprefix("# expect: ")


def test_shipped_grammars_load(default_grammar, phase1_grammar):
    assert default_grammar.explicit and default_grammar.integrity is not None
    assert not phase1_grammar.explicit and phase1_grammar.integrity is None
    for group in ("Movement", "Manipulation", "Perception", "Execute"):
        assert group in default_grammar.categories
    for name in ("Agent", "Gripper", "Tool", "Container", "Portal", "Obstacle", "Location",
                 "Self", "Sender", "Receiver", "HeldS", "HeldR"):
        assert name in default_grammar.entities
    for name in ("Integer", "IntegerD", "IntegerVector", "IntegerVectorD", "String", "Boolean",
                 "Nearest", "Register"):
        assert name in default_grammar.value_types
    assert default_grammar.value_types["Nearest"].intrinsic
    for name in ("Self", "Sender", "Receiver", "HeldS", "HeldR"):
        assert default_grammar.entities[name].intrinsic


def test_halt_is_the_cheapest_message(default_grammar):
    """Safety first: Atomic is 1 LVU and Halt 1 LVU among its siblings."""
    assert default_grammar.root.by_name["Atomic"] == 1
    assert default_grammar.categories["Atomic"].children.by_name["Halt"] == 1


@pytest.mark.parametrize("path", BAD, ids=[p.stem for p in BAD])
def test_bad_grammar_reports_its_error(path):
    with pytest.raises(GrammarError) as info:
        load_grammar(path)
    report = info.value.report()
    assert _expected(path) in report
    # every issue names the file and a key path
    for issue in info.value.issues:
        assert issue.file == str(path) and issue.key


def test_all_problems_are_reported_at_once(tmp_path):
    f = tmp_path / "many.toml"
    f.write_text('[grammar]\nname="x"\n[categories.A]\nchildren=["Nope"]\n'
                 '[actions.B]\nentities=["Ghost"]\nbogus=1\n', encoding="utf-8")
    with pytest.raises(GrammarError) as info:
        load_grammar(f)
    text = info.value.report()
    assert "unknown action type 'Nope'" in text
    assert "unknown entity type 'Ghost'" in text
    assert "actions.B.bogus: unknown key" in text
    assert len(info.value.issues) >= 4


def test_missing_file_and_unknown_name():
    with pytest.raises(GrammarError, match="cannot read"):
        load_grammar("/nonexistent/grammar.toml")
    with pytest.raises(GrammarError, match="no installed grammar of that name"):
        resolve_grammar("no-such-grammar")


def test_grammar_file_is_never_executed(tmp_path):
    """Data only: a string that looks like code stays a string."""
    f = tmp_path / "g.toml"
    f.write_text('[grammar]\nname = "__import__(\'os\').system(\'false\')"\n'
                 '[categories.A]\natomic = true\nchildren = ["Halt"]\n'
                 '[atomic.Halt]\nsentence = "{__class__}"\n', encoding="utf-8")
    with pytest.raises(GrammarError, match="placeholder"):
        load_grammar(f)
