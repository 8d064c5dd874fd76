"""The link frame: tags, counters, answers, the [link] grammar table."""

from __future__ import annotations

import dataclasses

import pytest
from hypothesis import given
from hypothesis import strategies as st

from vbc_core.grammar import GrammarError, parse_grammar_text
from vbc_core.link import LinkError, LinkKey, answer_frame, session_frame, session_tag
from vbc_core.link.frame import read_answer, reconstruct, tag_code


def test_header_then_messages(default_grammar, key, sessions):
    spec = default_grammar.link
    framed = session_frame(default_grammar, key, 5, sessions[1])
    assert framed[spec.header_len:] == sessions[1]
    assert len(framed) == spec.header_len + len(sessions[1])
    assert all(1 <= k <= spec.digit_base for k in framed[:spec.counter_digits])
    # counter 5 mod 16 as two base-4 digits (1, 1) -> LVU 2, 2
    assert framed[:2] == [2, 2]
    # the tag: a word of the lightest code, 20 bits in 9 symbols of at most 24 LVU in all
    tag = framed[spec.counter_digits:spec.header_len]
    assert tag_code(spec).decode(tag) is not None and sum(tag) <= 24


def test_tag_binds_key_sender_counter_messages_and_grammar(default_grammar, phase1_grammar,
                                                           key, sessions):
    base = session_tag(default_grammar, key, 3, sessions[0])
    assert session_tag(default_grammar, key, 3, sessions[0]) == base
    others = [
        session_tag(default_grammar, LinkKey(bytes(32 - i for i in range(32)), "arm1"), 3,
                    sessions[0]),
        session_tag(default_grammar, LinkKey(key.secret, "arm2"), 3, sessions[0]),
        session_tag(default_grammar, key, 4, sessions[0]),
        session_tag(default_grammar, key, 3 + 16, sessions[0]),  # same digits sent, other counter
        session_tag(default_grammar, key, 3, sessions[2]),
        session_tag(phase1_grammar, key, 3, sessions[0]),
    ]
    assert all(t != base for t in others)
    assert len(base) == default_grammar.link.tag_symbols


def test_key_never_shows():
    k = LinkKey(b"\x01" * 32, "arm1")
    assert "01" not in repr(k) and "arm1" in repr(k)
    with pytest.raises(LinkError):
        LinkKey(b"short", "arm1")


@given(last=st.integers(0, 10_000), delta=st.integers(-7, 8))
def test_counter_reconstruction_within_the_window(default_grammar, last, delta):
    spec = default_grammar.link
    c = last + delta
    assert reconstruct(spec, last, c % spec.window) == c


@given(counter=st.integers(1, 2 ** 40), kind=st.sampled_from(["ack", "nack"]))
def test_answers_read_back(default_grammar, key, counter, kind):
    spec = default_grammar.link
    frame = read_answer(spec, answer_frame(default_grammar, key, counter, kind))
    assert frame is not None and frame.kind == kind and frame.residue == counter % spec.window


def test_not_an_answer(default_grammar):
    spec = default_grammar.link
    n = spec.answer_len
    assert read_answer(spec, [3] + [1] * (n - 1)) is None  # neither ACK nor NACK
    assert read_answer(spec, [1] + [5] * (n - 1)) is None  # 5 is not a base-4 digit
    assert read_answer(spec, [1, 1, 1] + [8] * (n - 3)) is None  # not a word of the code
    assert read_answer(spec, [1] * (n + 1)) is None


def test_grammar_without_link_refuses_keys(default_grammar, key, sessions):
    g = dataclasses.replace(default_grammar, link=None)
    with pytest.raises(LinkError, match="no \\[link\\] table"):
        session_frame(g, key, 1, sessions[0])


MINIMAL = """
[grammar]
name = "tiny"
[categories.Atomic]
priority = 1
atomic = true
children = ["Halt"]
[atomic.Halt]
sentence = "stop"
"""


def test_link_table_is_checked():
    g = parse_grammar_text(MINIMAL + "[link]\ntag_bits = 24\nack = 3\nnack = 4\n")
    assert (g.link.tag_bits, g.link.ack, g.link.nack, g.link.digit_base) == (24, 3, 4, 4)
    assert g.link.tag_symbols == 10  # the lightest length for 24 bits
    # a grammar file of session 27: its base-4 digits read as bits of the same strength
    old = parse_grammar_text(MINIMAL + "[link]\ntag_digits = 12\nack_tag_digits = 5\n")
    assert (old.link.tag_bits, old.link.ack_tag_bits) == (24, 10)
    for bad, says in (("tag_digits = 10\ntag_bits = 20\n", "not both"),
                      ("tag_bits = 20\ntag_symbols = 6\n", "cannot carry 20 bits")):
        with pytest.raises(GrammarError, match=says):
            parse_grammar_text(MINIMAL + "[link]\n" + bad)
    with pytest.raises(GrammarError) as err:
        parse_grammar_text(MINIMAL + "[link]\ndigit_base = 1\nack = 2\nnack = 2\nfoo = 1\n")
    text = str(err.value.report())
    assert "link.digit_base" in text and "link.nack" in text and "link.foo" in text
