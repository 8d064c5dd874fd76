"""Grammar files with numbers that made validation hang or encoding grow without bound.

Each number a grammar file gives is checked against its documented range (docs/grammar-format.md,
"Limits") before it is used; the loader stays pure (text in, Grammar or GrammarError out).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from vbc_core.grammar import GrammarError, parse_grammar_text
from vbc_core.grammar.loader import MAX_BLOCKS, MAX_LITERAL_SYMBOLS, MAX_SYMBOL_LVU

ROOT = Path(__file__).resolve().parents[2]
DEFAULT = (ROOT / "grammars" / "default.toml").read_text(encoding="utf-8")


def _issues(text: str) -> list[str]:
    with pytest.raises(GrammarError) as info:
        parse_grammar_text(text, "g.toml")
    return [str(i) for i in info.value.issues]


def _with(old: str, new: str) -> str:
    assert old in DEFAULT
    return DEFAULT.replace(old, new, 1)


@pytest.mark.parametrize("modulus, shown", [
    ("2305843009213693951", "2305843009213693951"),  # the Mersenne prime 2^61 - 1
    ("1" + "0" * 400, "401-digit"),                    # raised OverflowError
    ("257", "257"), ("2", "2"), ("-5", "-5"),
])
def test_a_modulus_out_of_range_is_one_issue(modulus, shown):
    issues = _issues(_with("modulus = 5", f"modulus = {modulus}"))
    assert len(issues) == 1
    assert issues[0].startswith("g.toml: integrity.modulus: must be 3..256") and shown in issues[0]


def test_the_largest_allowed_modulus_is_a_prime_check():
    assert "must be a prime" in _issues(_with("modulus = 5", "modulus = 255"))[0]
    g = parse_grammar_text(_with("modulus = 5", "modulus = 251"), "g.toml")
    assert g.integrity is not None and g.integrity.modulus == 251


def test_a_huge_explicit_lvu_is_refused():
    text = _with("[categories.Atomic]\n", "[categories.Atomic]\nlvu = 99999999999999999\n")
    (issue,) = _issues(text)
    assert issue == (f"g.toml: categories.Atomic.lvu: must be 1..{MAX_SYMBOL_LVU}, "
                     "got 99999999999999999")
    ok = parse_grammar_text(
        _with("[categories.Atomic]\n", f"[categories.Atomic]\nlvu = {MAX_SYMBOL_LVU}\n"), "g.toml")
    assert ok.root.by_name["Atomic"] == MAX_SYMBOL_LVU


def test_priority_must_be_a_finite_bounded_number():
    for bad in ("nan", "inf", "1e300", "1" + "0" * 400):
        issues = _issues(_with("[categories.Atomic]\npriority = 1\n",
                               f"[categories.Atomic]\npriority = {bad}\n"))
        assert any("categories.Atomic.priority: must be" in i for i in issues), issues


def _minimal(extra: str = "", actions: str = "", codecs: str = "") -> str:
    return f"""
[grammar]
name = "t"
structure = "explicit"
{extra}
[codecs.int8]
kind = "binary"
max_bits = 8
{codecs}
[categories.Act]
children = ["Go"]
[actions.Go]
entities = ["Here"]
{actions}
[entities.Here]
intrinsic = true
[value_types.Num]
codec = "int8"
"""


def test_entity_block_counts_are_bounded():
    (issue,) = _issues(_minimal(actions="ea = [1, 1000000000]"))
    assert issue == (f"g.toml: actions.Go.ea[1]: must be a whole number 0..{MAX_BLOCKS}, "
                     "got 1000000000")


def test_more_siblings_than_a_symbol_can_count_are_refused():
    names = [f"A{i}" for i in range(MAX_SYMBOL_LVU + 1)]
    text = ('[grammar]\nname = "t"\n[categories.Act]\natomic = true\nchildren = ['
            + ", ".join(f'"{n}"' for n in names) + "]\n"
            + "".join(f"[atomic.{n}]\n" for n in names))
    issues = _issues(text)
    assert any(f"more than {MAX_SYMBOL_LVU} children" in i for i in issues), issues


@pytest.mark.parametrize("codec, key", [
    ('[codecs.s]\nkind = "string"\nmax_length = 100000', "codecs.s.max_length: must be 0..255"),
    ('[codecs.v]\nkind = "vector"\nelement = "int8"\nlength = 1000000000', "codecs.v.length"),
    ('[codecs.u]\nkind = "unary"\nmin = 0\nmax = 1' + "0" * 30, "codecs.u.max: must be"),
    ('[codecs.b]\nkind = "binary"\nmax_bits = 65', "codecs.b.max_bits: must be 1..64"),
])
def test_codec_sizes_are_bounded(codec, key):
    issues = _issues(_minimal(codecs=codec))
    assert any(key in i for i in issues), issues


def test_nested_vectors_cannot_multiply_a_literal_beyond_the_limit():
    # each level 255 elements of the one below: 255^3 symbols for one literal
    codecs = ('[codecs.v1]\nkind = "vector"\nelement = "int8"\nlength = 255\n'
              '[codecs.v2]\nkind = "vector"\nelement = "v1"\nlength = 255\n'
              '[codecs.v3]\nkind = "vector"\nelement = "v2"\nlength = 255\n')
    issues = _issues(_minimal(codecs=codecs))
    assert any(re.search(rf"codecs\.v1: a literal may take up to \d+ symbols, more than "
                         rf"{MAX_LITERAL_SYMBOLS}", i) for i in issues), issues
    assert sum("more than" in i for i in issues) == 3


@pytest.mark.parametrize("text", [
    "a = " + "[" * 5000 + "]" * 5000,
    "a = " + "{b = " * 3000 + "1" + "}" * 3000,
])
def test_deeply_nested_toml_is_one_issue_naming_the_file(text):
    assert _issues(text) == ["g.toml: (toml): not valid TOML: nested too deeply"]


def test_an_integer_over_python_digit_limit_is_one_issue():
    (issue,) = _issues("[grammar]\nname = " + "1" * 5000 + "\n")
    assert issue.startswith("g.toml: (toml): not valid TOML:")


def test_validate_reports_every_file_and_does_not_hang(tmp_path):
    """``vbc grammar validate`` on the issue's files: each reported, the good one still ok.

    The 2^61 - 1 modulus used to hang trial division; a hang here fails on the timeout.
    """
    files = {
        "mersenne.toml": _with("modulus = 5", "modulus = 2305843009213693951"),
        "deep.toml": "a = " + "[" * 5000 + "]" * 5000,
        "lvu.toml": _with("[categories.Atomic]\n",
                          "[categories.Atomic]\nlvu = 99999999999999999\n"),
        "good.toml": DEFAULT,
    }
    for name, text in files.items():
        (tmp_path / name).write_text(text, encoding="utf-8")
    proc = subprocess.run([sys.executable, "-m", "vbc_core.cli", "grammar", "validate",
                           *files], cwd=tmp_path, capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": f"{ROOT}:{ROOT / 'plugins'}"})
    assert proc.returncode == 1
    err = proc.stderr.splitlines()
    assert err == ["mersenne.toml: integrity.modulus: must be 3..256, got 2305843009213693951",
                   "deep.toml: (toml): not valid TOML: nested too deeply",
                   "lvu.toml: categories.Atomic.lvu: must be 1..256, got 99999999999999999"]
    assert proc.stdout.startswith("good.toml: ok")


@pytest.mark.parametrize("key, value, issue", [
    ("counter_digits", "1000000000", "link.counter_digits: must be 1..16, got 1000000000"),
    ("tag_bits", "65", "link.tag_bits: must be 1..64, got 65"),
    ("tag_symbols", "129", "link.tag_symbols: must be 1..128, got 129"),
    ("digit_base", "1" + "0" * 30, "link.digit_base: must be 2..256, got a 31-digit number"),
    ("ack", "257", "link.ack: must be 1..256, got 257"),
])
def test_link_header_sizes_are_bounded(key, value, issue):
    """A ``[link]`` header of a billion digits would make every session that long."""
    text = re.sub(rf"(?m)^{key} = .*$", f"{key} = {value}", DEFAULT, count=1)
    assert text != DEFAULT
    assert f"g.toml: {issue}" in _issues(text)
