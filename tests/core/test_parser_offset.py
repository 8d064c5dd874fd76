"""Grammars without a check symbol: a symbol read too far from a whole count refuses its
message (``uncertain_symbol``) instead of becoming another message (issues 28 and 29)."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vbc_core.grammar import (
    MessageDecoded,
    ParseError,
    Parser,
    SessionEnded,
    encode_session,
    lvus_of,
    parse_session,
)
from vbc_core.grammar.parser import MAX_OFFSET
from vbc_core.lvu import Symbol, Toggle

SETTINGS = settings.get_profile("properties")  # tests/conftest.py: PROPERTIES


def measured(k: int, raw: float) -> Symbol:
    """A symbol as the MBC decoders report it: the confidence falls with the distance."""
    return Symbol(k, raw=raw, confidence=max(0.0, 1.0 - 2.0 * abs(raw - k)))


def feed(p: Parser, symbols: list[Symbol]) -> list:
    out = p.feed(Toggle())
    for s in symbols:
        out += p.feed(s)
    return out + p.feed(Toggle(t=1.0))


def _offsets(n: int, near: bool):
    """``n`` signed offsets from the counts: within ``MAX_OFFSET`` (near) or anywhere."""
    bound = MAX_OFFSET - 1e-9 if near else 0.499  # (k + o) - k is not always o
    return st.lists(st.floats(-bound, bound), min_size=n, max_size=n)


@SETTINGS
@given(data=st.data())
def test_readings_near_their_counts_are_all_read(phase1_grammar, session_strategy, data):
    """No message is lost to the rule while every reading is within ``max_offset``."""
    g = phase1_grammar
    messages = data.draw(session_strategy(g))
    lvus = lvus_of(encode_session(g, messages))
    offs = data.draw(_offsets(len(lvus), near=True))
    out = feed(Parser(g), [measured(k, k + o) for k, o in zip(lvus, offs, strict=True)])
    assert not [e for e in out if isinstance(e, ParseError)]
    assert [e.message for e in out if isinstance(e, MessageDecoded)] == messages


@SETTINGS
@given(data=st.data())
def test_a_reading_far_from_its_count_is_never_read_as_a_message(phase1_grammar, session_strategy,
                                                                 data):
    """One symbol (not a 1 read below 1) further than ``max_offset`` from its count: the
    messages that ended before it stand, it and everything after it in the session are
    refused with one ``uncertain_symbol`` error at its position, and the session ends
    unclean."""
    g = phase1_grammar
    messages = data.draw(session_strategy(g))
    lvus = lvus_of(encode_session(g, messages))
    offs = data.draw(_offsets(len(lvus), near=False))
    candidates = [i for i, k in enumerate(lvus) if k > 1 or offs[i] > 0]
    if not candidates:
        return
    bad = data.draw(st.sampled_from(candidates))
    far = data.draw(st.floats(MAX_OFFSET + 1e-6, 0.5))
    offs[bad] = far if (lvus[bad] == 1 or data.draw(st.booleans())) else -far
    # every other reading near its count, so that only ``bad`` is uncertain
    near = MAX_OFFSET - 1e-9
    offs = [o if i == bad else max(-near, min(near, o)) for i, o in
            enumerate(offs)]
    out = feed(Parser(g), [measured(k, k + o) for k, o in zip(lvus, offs, strict=True)])
    errors = [e for e in out if isinstance(e, ParseError)]
    assert [(e.kind, e.position, e.lvu) for e in errors] == [
        ("uncertain_symbol", bad, lvus[bad])]
    ends = [len(lvus_of(encode_session(g, messages[: i + 1]))) for i in range(len(messages))]
    before = [m for m, end in zip(messages, ends, strict=True) if end <= bad]
    assert [e.message for e in out if isinstance(e, MessageDecoded)] == before
    assert out[-1] == SessionEnded(1.0, None, "", len(before), False)


@SETTINGS
@given(raw=st.floats(0.01, 0.999))
def test_a_1_read_below_1_is_read(phase1_grammar, raw):
    """No count lies below 1: a 1 read as 0.55 is a 1 however far it is."""
    g = phase1_grammar
    lvus = lvus_of(encode_session(g, parse_session(g, "Atomic -> Halt")))
    out = feed(Parser(g), [measured(lvus[0], raw), *(Symbol(k) for k in lvus[1:])])
    assert [e.text for e in out if isinstance(e, MessageDecoded)] == ["Atomic -> Halt"]


def test_the_misread_found_by_the_tuner_is_refused(phase1_grammar):
    """The legacy MBC decoder on the tuner's first phase1 dev clip (M04 [3, 1, 1, 1] at
    5 m, dim, the sender at 0.7x): the 3 read 3.59, rounded to 4, which the grammar takes
    as ``Perception -> Analyze -> None``, a message never sent."""
    readings = [(4, 3.59), (1, 0.91), (1, 1.05), (1, 1.05)]
    out = feed(Parser(phase1_grammar), [measured(k, r) for k, r in readings])
    assert not [e for e in out if isinstance(e, MessageDecoded)]
    (error,) = [e for e in out if isinstance(e, ParseError)]
    assert error.kind == "uncertain_symbol" and error.position == 0 and error.lvu == 4
    assert "3.59" in error.reason and "no check symbol" in error.reason
    # the rule off: the wrong message, as it was read before
    out = feed(Parser(phase1_grammar, max_offset=None), [measured(k, r) for k, r in readings])
    assert [e.text for e in out if isinstance(e, MessageDecoded)] == [
        "Perception -> Analyze -> None"]


def test_a_check_symbol_confirms_what_the_rule_would_refuse(default_grammar):
    """With a check symbol the rule is off: the check decides (a reading 0.45 from its
    count whose check matches is a message)."""
    g = default_grammar
    lvus = lvus_of(encode_session(g, parse_session(g, "Atomic -> Halt")))
    p = Parser(g)
    assert p.max_offset is None
    out = feed(p, [measured(k, k + 0.45) for k in lvus])
    assert [e.text for e in out if isinstance(e, MessageDecoded)] == ["Atomic -> Halt"]


@pytest.mark.parametrize("bad", [0.0, -0.1, 0.51, float("nan")])
def test_max_offset_must_be_a_distance_a_reading_can_have(phase1_grammar, bad):
    with pytest.raises(ValueError, match="max_offset"):
        Parser(phase1_grammar, max_offset=bad)
