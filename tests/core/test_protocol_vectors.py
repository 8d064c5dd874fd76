"""The test vectors in docs/protocol.md are what the code produces, and parse back."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from vbc_core.grammar import MessageDecoded, encode_session, lvus_of, parse_lvus, parse_session
from vbc_core.grammar_files import resolve_grammar

DOC = Path(__file__).resolve().parents[2] / "docs" / "protocol.md"
BLOCK = re.compile(r"<!-- test-vectors: (\w+) -->(.*?)<!-- end test-vectors -->", re.S)
ROW = re.compile(r"^\| `(.+)` \| `([\d,]+)` \|$", re.M)


def vectors():
    text = DOC.read_text(encoding="utf-8")
    out = []
    for grammar, body in BLOCK.findall(text):
        for message, lvus in ROW.findall(body):
            out.append((grammar, message, [int(k) for k in lvus.split(",")]))
    return out


def test_the_document_has_vectors():
    found = vectors()
    assert len(found) >= 20
    assert {g for g, _, _ in found} == {"default", "phase1"}


@pytest.mark.parametrize("grammar,message,expected", vectors())
def test_vector(grammar, message, expected):
    g = resolve_grammar(grammar)
    messages = parse_session(g, message)
    assert lvus_of(encode_session(g, messages)) == expected
    decoded = [e.message for e in parse_lvus(g, expected) if isinstance(e, MessageDecoded)]
    assert decoded == messages
