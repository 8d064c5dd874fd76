"""Property-based tests of the LVU codec and the parser (hypothesis)."""

from __future__ import annotations

import random

from hypothesis import given, settings
from hypothesis import strategies as st

from vbc_core.grammar import (
    MessageDecoded,
    ParseError,
    Parser,
    encode_message,
    encode_session,
    lvus_of,
    parse_lvus,
    parse_session,
    session_text,
)
from vbc_core.grammar.codecs import BinaryInteger, String, UnaryInteger, Vector
from vbc_core.grammar.sampling import random_session
from vbc_core.lvu import Symbol, Toggle

SETTINGS = settings.get_profile("properties")  # tests/conftest.py: PROPERTIES


@SETTINGS
@given(data=st.data())
def test_every_message_round_trips(default_grammar, phase1_grammar, session_strategy, data):
    for g in (default_grammar, phase1_grammar):
        messages = data.draw(session_strategy(g))
        lvus = lvus_of(encode_session(g, messages))
        events = parse_lvus(g, lvus)
        assert not [e for e in events if isinstance(e, ParseError)]
        assert [e.message for e in events if isinstance(e, MessageDecoded)] == messages
        # and through the text notation
        assert parse_session(g, session_text(messages)) == messages


@SETTINGS
@given(stream=st.lists(st.integers(min_value=1, max_value=40), max_size=60))
def test_random_streams_never_crash_nor_pass_a_bad_check(default_grammar, stream):
    g = default_grammar
    for e in parse_lvus(g, stream):
        if isinstance(e, MessageDecoded):
            # a message is only ever emitted with a valid check symbol, and re-encodes to
            # exactly the symbols it was read from
            assert lvus_of(encode_message(g, e.message)) == list(e.lvus)
            body = list(e.lvus[:-1])
            assert e.lvus[-1] == g.integrity.symbol(body)


def _corruptions(lvus):
    for i in range(len(lvus)):
        for d in (-1, 1):
            if lvus[i] + d >= 1:
                bad = list(lvus)
                bad[i] += d
                yield i, bad


@SETTINGS
@given(data=st.data())
def test_off_by_one_that_keeps_the_structure_is_always_detected(default_grammar, session_strategy,
                                                                 data):
    """The check symbol's guarantee: any single symbol changed by +-1 while the message keeps
    its length is caught (weights are non-zero modulo a prime)."""
    g = default_grammar
    messages = data.draw(session_strategy(g))
    lvus = lvus_of(encode_session(g, messages))
    bounds, pos = [], 0
    for m in messages:
        n = len(encode_message(g, m))
        bounds.append((pos, pos + n))
        pos += n
    for i, bad in _corruptions(lvus):
        start, end = next(b for b in bounds if b[0] <= i < b[1])
        body, check = bad[start:end - 1], bad[end - 1]
        assert g.integrity.symbol(body) != check


@settings(SETTINGS, max_examples=30)
@given(data=st.data())
def test_off_by_one_never_passes_as_the_sent_session(default_grammar, session_strategy, data):
    """Any single off-by-one error is detected: the parser reports an error, or (rarely, when
    the error changes the message's structure) decodes something else — it never silently
    returns the sent session with a wrong symbol in it, and never fails to flag a change that
    keeps every message's structure."""
    g = default_grammar
    messages = data.draw(session_strategy(g))
    lvus = lvus_of(encode_session(g, messages))
    for _, bad in _corruptions(lvus):
        events = parse_lvus(g, bad)
        errors = [e for e in events if isinstance(e, ParseError)]
        decoded = [e.message for e in events if isinstance(e, MessageDecoded)]
        assert errors or decoded != messages


def test_undetected_structure_changing_errors_are_rare(default_grammar):
    """Measured on 60 seeded random sessions: errors that change a message's structure and
    still read as valid messages stay rare (0.013% over 1,500 sessions when measured)."""
    g = default_grammar
    rng = random.Random(2024)
    total = undetected = 0
    for _ in range(60):
        lvus = lvus_of(encode_session(g, random_session(g, rng)))
        for _, bad in _corruptions(lvus):
            total += 1
            if not any(isinstance(e, ParseError) for e in parse_lvus(g, bad)):
                undetected += 1
    assert total > 1200
    assert undetected / total < 0.002


def _soft_read(g, messages, errors: int, rng: random.Random, **options) -> list[str]:
    """What a parser reads from ``messages`` sent once with ``errors`` symbols read one LVU
    off: the texts of its corrected messages, then all its texts joined by "|". Each wrong
    symbol was measured on the wrong side of the rounding midpoint (0.5-0.74 LVU from the
    truth: doubtful), the others within 0.2 LVU (sure)."""
    lvus = lvus_of(encode_session(g, messages))
    wrong = set(rng.sample(range(len(lvus)), min(errors, len(lvus))))
    p = Parser(g, **options)
    out = p.feed(Toggle())
    for i, k in enumerate(lvus):
        if i in wrong:
            d = 1 if k == 1 else rng.choice((-1, 1))
            raw = k + d * rng.uniform(0.51, 0.74)
            out += p.feed(Symbol(k + d, raw=raw, confidence=1 - 2 * abs(raw - k - d)))
        else:
            raw = k + rng.uniform(-0.2, 0.2)
            out += p.feed(Symbol(k, raw=raw, confidence=1 - 2 * abs(raw - k)))
    out += p.feed(Toggle())
    return [e.text for e in out if isinstance(e, MessageDecoded) and e.corrections] + [
        "|".join(e.text for e in out if isinstance(e, MessageDecoded))]


def test_soft_decoding_mends_one_doubtful_symbol_and_rarely_guesses(default_grammar):
    """Seeded random sessions of one or two messages read with doubtful off-by-one symbols
    (docs/protocol.md, section 6, has the figures over 3,000 sessions each). One error:
    about 98 % read as sent, the rest structure-changing errors whose check matched by
    chance, never a wrong correction. Two errors: refused far more often than mended, and a
    wrong correction stays rare (0.07 % measured); allowing two corrections reads most of
    them but guesses wrong in about 1 %. Any wrong message at all (mostly a reading as
    measured whose check matched by chance) stays under the bounds the parser of session 26
    brought: here 2, 9 and 13 of 400, where taking every message as measured at once gave
    6, 16 and 23."""
    g = default_grammar
    rng = random.Random(7)
    cases = ((1, {}, 0.96, 0.0, 0.01), (2, {}, 0.12, 0.01, 0.03),
             (2, {"max_corrections": 2}, 0.84, 0.025, 0.04))
    for errors, options, want_ok, max_wrong_fix, max_wrong in cases:
        ok = wrong_fix = wrong = 0
        n = 400
        for _ in range(n):
            messages = random_session(g, rng, 2)
            texts = [m.text() for m in messages]
            *fixed, read = _soft_read(g, messages, errors, rng, **options)
            ok += read == "|".join(texts)
            wrong_fix += any(t not in texts for t in fixed)
            wrong += any(t not in texts for t in read.split("|") if t)
        assert ok / n >= want_ok, (errors, options, ok)
        assert wrong_fix / n <= max_wrong_fix, (errors, options, wrong_fix)
        assert wrong / n <= max_wrong, (errors, options, wrong)


@settings(max_examples=300, deadline=None)
@given(value=st.integers(min_value=-(2**16 - 1), max_value=2**16 - 1))
def test_binary_integer_round_trip(value):
    c = BinaryInteger("Integer", 16, True)
    assert c.decode(c.encode(value)) == value
    assert all(k >= 1 for k in c.encode(value))


@settings(max_examples=200, deadline=None)
@given(value=st.lists(st.integers(0, 30), min_size=3, max_size=3))
def test_vector_round_trip(value):
    c = Vector("V", UnaryInteger("D", 0, 30), 3)
    assert c.decode(c.encode(value)) == value


@settings(max_examples=200, deadline=None)
@given(text=st.text(alphabet="abcdefghijklmnopqrstuvwxyz0123456789 .-_", max_size=16))
def test_string_round_trip(text):
    c = String("S")
    assert c.decode(c.encode(text)) == text


def test_documented_codec_examples():
    """The examples in docs/protocol.md section 4."""
    assert BinaryInteger("I").encode(20) == [6, 1, 1, 2, 1, 1]
    assert BinaryInteger("I").encode(-7) == [4, 2, 2, 2]
    assert BinaryInteger("I").encode(0) == [1]
    assert UnaryInteger("D", 0, 30).encode(5) == [6]
    assert UnaryInteger("R", 1, 16).encode(3) == [3]
    assert Vector("V", BinaryInteger("I"), 3).encode([90, 0, 0]) == [8, 1, 1, 2, 2, 1, 2, 1, 1, 1]
    assert String("S").encode("hi") == [3, 2, 1, 2, 2]
