"""The incremental parser, fed one LVU event at a time (the h11 way)."""

from __future__ import annotations

import pytest

from vbc_core.grammar import (
    MessageDecoded,
    ParseError,
    Parser,
    SessionEnded,
    SessionStarted,
    SymbolRead,
    encode_session,
    lvus_of,
    parse_session,
)
from vbc_core.lvu import Gap, SignalLost, Symbol, Toggle

M13 = ("Manipulation -> Handling -> Tool -> Nearest ; Movement -> TCPMovement -> Obstacle -> "
       "Nearest ; Manipulation -> Activate -> HeldS")


def lvus(g, text):
    return lvus_of(encode_session(g, parse_session(g, text)))


def kinds(events):
    return [type(e).__name__ for e in events if not isinstance(e, SymbolRead)]


def test_messages_are_emitted_as_soon_as_complete(default_grammar):
    g = default_grammar
    p = Parser(g, channel="mbc")
    assert p.expecting is None
    assert kinds(p.feed(Toggle(t=0.0, frame=0))) == ["SessionStarted"]
    assert p.expecting.group == "CategoryType"
    seq = lvus(g, M13)
    first_len = len(lvus(g, "Manipulation -> Handling -> Tool -> Nearest"))
    emitted_at = []
    for i, k in enumerate(seq):
        out = p.feed(Symbol(k, t_start=i, t_end=i + 0.5, frame_start=i, frame_end=i,
                            channel="mbc"))
        if any(isinstance(e, MessageDecoded) for e in out):
            emitted_at.append(i)
    assert emitted_at[0] == first_len - 1
    assert len(emitted_at) == 3
    end = p.feed(Toggle(t=99.0, frame=99))
    assert isinstance(end[-1], SessionEnded) and end[-1].clean and end[-1].messages == 3


def test_parser_always_knows_what_comes_next(default_grammar):
    g = default_grammar
    p = Parser(g)
    p.feed(Toggle())
    groups = []
    for k in lvus(g, "Movement -> Navigate -> Agent -> Register -> 2 -> Integer -> 50"):
        groups.append(p.expecting.group)
        p.feed(Symbol(k))
    assert groups[:6] == ["CategoryType", "ActionType", "EA", "VA", "EntityType", "ValueType"]
    assert groups[-1] == "Check"
    assert p.expecting.group == "CategoryType"  # ready for the next message


def test_symbol_events_say_what_they_mean(default_grammar):
    g = default_grammar
    p = Parser(g)
    p.feed(Toggle())
    reads = []
    for k in lvus(g, "Manipulation -> Handling -> Tool -> Nearest"):
        reads += [e for e in p.feed(Symbol(k, raw=k + 0.1, confidence=0.9)) if
                  isinstance(e, SymbolRead)]
    assert [r.meaning for r in reads] == ["Manipulation", "Handling", "EA=1", "VA=0", "Tool",
                                          "Nearest", "check"]
    assert reads[0].symbol.raw == 3.1 and reads[0].symbol.confidence == 0.9


def test_impossible_symbol_reports_and_resynchronises(default_grammar):
    g = default_grammar
    p = Parser(g)
    events = p.feed(Toggle())
    good = lvus(g, "Atomic -> Halt")
    for k in good:
        events += p.feed(Symbol(k))
    events += p.feed(Symbol(9, t_end=5.0, frame_end=150))  # no category has 9 LVU
    err = [e for e in events if isinstance(e, ParseError)]
    assert len(err) == 1
    assert err[0].kind == "impossible_symbol" and err[0].lvu == 9
    assert err[0].position == len(good) and "CategoryType" in err[0].expected
    assert err[0].frame == 150
    # symbols after the error are ignored until the closing toggle...
    for k in good:
        events += p.feed(Symbol(k))
    events += p.feed(Toggle())
    assert [e.text for e in events if isinstance(e, MessageDecoded)] == ["Atomic -> Halt"]
    assert isinstance(events[-1], SessionEnded) and not events[-1].clean
    # ...and the next session decodes normally
    out = p.feed(Toggle())
    for k in good:
        out += p.feed(Symbol(k))
    assert [e.text for e in out if isinstance(e, MessageDecoded)] == ["Atomic -> Halt"]


def test_check_failure_is_an_error_without_soft_information(default_grammar):
    g = default_grammar
    seq = lvus(g, "Manipulation -> Handling -> Tool -> Nearest")
    seq[-1] = seq[-1] % 5 + 1  # wrong check symbol, reported exactly (confidence 1)
    p = Parser(g)
    events = p.feed(Toggle())
    for k in seq:
        events += p.feed(Symbol(k))
    err = [e for e in events if isinstance(e, ParseError)]
    assert err and err[0].kind == "check_failed"
    assert not [e for e in events if isinstance(e, MessageDecoded)]


def test_soft_information_picks_the_likeliest_single_correction(default_grammar):
    g = default_grammar
    text = "Movement -> TCPMovement -> Self -> Integer -> 20"
    seq = lvus(g, text)
    i = 8  # a bit symbol inside the integer
    measured = list(seq)
    measured[i] = seq[i] + 1
    p = Parser(g)
    events = p.feed(Toggle())
    for j, k in enumerate(measured):
        raw = seq[i] + 0.55 if j == i else float(k)  # the decoder was unsure about this one
        conf = 0.3 if j == i else 0.97
        events += p.feed(Symbol(k, raw=raw, confidence=conf))
    events += p.feed(Toggle())
    msgs = [e for e in events if isinstance(e, MessageDecoded)]
    assert [m.text for m in msgs] == [text]
    assert msgs[0].correction.position == i
    assert msgs[0].correction.measured == seq[i] + 1 and msgs[0].correction.corrected == seq[i]
    assert list(msgs[0].lvus) == seq


def test_exact_symbols_are_never_corrected(default_grammar):
    g = default_grammar
    seq = lvus(g, "Movement -> TCPMovement -> Self -> Integer -> 20")
    seq[8] += 1
    p = Parser(g)
    events = p.feed(Toggle())
    for k in seq:
        events += p.feed(Symbol(k))  # confidence 1.0
    assert not [e for e in events if isinstance(e, MessageDecoded)]


def test_session_closed_mid_message_keeps_earlier_messages(default_grammar):
    g = default_grammar
    p = Parser(g)
    events = p.feed(Toggle())
    for k in lvus(g, "Atomic -> Yes") + [2, 1]:
        events += p.feed(Symbol(k))
    events += p.feed(Toggle(t=3.0))
    assert [e.text for e in events if isinstance(e, MessageDecoded)] == ["Atomic -> Yes"]
    err = [e for e in events if isinstance(e, ParseError)]
    assert err[0].kind == "incomplete" and "EA" in err[0].expected
    assert not events[-1].clean


def test_sender_lost_ends_the_session_with_an_error(default_grammar):
    g = default_grammar
    p = Parser(g, channel="mbc")
    events = p.feed(Toggle())
    for k in lvus(g, "Atomic -> No")[:1]:
        events += p.feed(Symbol(k))
    events += p.feed(SignalLost("the sender left the view", t=4.0, frame=120))
    err = [e for e in events if isinstance(e, ParseError)]
    assert err[0].kind == "signal_lost" and err[0].frame == 120
    assert isinstance(events[-1], SessionEnded) and not events[-1].clean
    assert p.expecting is None


def test_a_gap_refuses_what_follows_but_keeps_what_was_read(default_grammar):
    """M08 at 2 m behind a passer-by: its first two symbols hidden, the next three 1-LVU
    ones read as a valid Atomic -> Halt. After a gap nothing is read until the close."""
    g = default_grammar
    m08 = lvus(g, "Manipulation -> Open -> Portal -> Nearest")
    assert m08[2:5] == lvus(g, "Atomic -> Halt")
    # Without the gap the rest reads as a message that was never sent.
    p = Parser(g, channel="mbc")
    blind = p.feed(Toggle()) + [e for k in m08[2:] for e in p.feed(Symbol(k))]
    assert [e.text for e in blind if isinstance(e, MessageDecoded)] == ["Atomic -> Halt"]
    # With it, a message read before the gap stands; the one it cut and the rest do not.
    p = Parser(g, channel="mbc")
    events = p.feed(Toggle(t=0.0, frame=0))
    for k in lvus(g, "Atomic -> Yes") + m08[:1]:
        events += p.feed(Symbol(k))
    events += p.feed(Gap("a passer-by hid the sender", t_start=4.2, t_end=8.2,
                         frame_start=125, frame_end=246, channel="mbc"))
    assert p.state.value == "lost" and p.expecting is None
    for k in m08[2:]:
        events += p.feed(Symbol(k))
    events += p.feed(Toggle(t=16.4, frame=492))
    assert [e.text for e in events if isinstance(e, MessageDecoded)] == ["Atomic -> Yes"]
    (err,) = [e for e in events if isinstance(e, ParseError)]
    at = len(lvus(g, "Atomic -> Yes")) + 1
    assert err.kind == "symbols_missing" and err.frame == 246 and err.position == at
    assert "hid the sender" in err.reason and err.expected
    assert isinstance(events[-1], SessionEnded) and not events[-1].clean
    assert events[-1].messages == 1
    # The session is over: the next cross opens a new one, read as usual.
    assert kinds(p.feed(Toggle(t=20.0))) == ["SessionStarted"]
    out = [e for k in lvus(g, "Atomic -> No") for e in p.feed(Symbol(k))]
    assert [e.text for e in out if isinstance(e, MessageDecoded)] == ["Atomic -> No"]
    # Outside a session a gap means nothing.
    assert Parser(g).feed(Gap("stray")) == []


def test_symbols_outside_a_session_are_ignored_and_close_flushes(default_grammar):
    g = default_grammar
    p = Parser(g)
    assert p.feed(Symbol(3)) == []
    p.feed(Toggle())
    p.feed(Symbol(1))
    out = p.close(t=9.0, frame=9)
    assert kinds(out) == ["ParseError", "SessionEnded"]


def test_phase1_has_no_correction(phase1_grammar):
    p = Parser(phase1_grammar)
    assert not p.correct
    assert kinds(p.feed(Toggle())) == ["SessionStarted"]
    out = []
    for k in lvus(phase1_grammar, "Atomic -> Halt"):
        out += p.feed(Symbol(k, confidence=0.2))
    assert [e.text for e in out if isinstance(e, MessageDecoded)] == ["Atomic -> Halt"]
    assert isinstance(SessionStarted(0.0, None, ""), SessionStarted)


def test_a_doubtful_message_is_not_mended(default_grammar):
    """One doubtful symbol may be corrected; when the other symbols are doubtful too the
    message is refused (an error), never guessed."""
    g = default_grammar
    seq = lvus(g, "Atomic -> Halt")
    measured = [seq[0], seq[1] + 1, seq[2]]
    p = Parser(g)
    events = p.feed(Toggle())
    for k in measured:
        # (Measured above: a 1 measured below 1 has no neighbour there and is not doubtful.)
        events += p.feed(Symbol(k, raw=k + 0.4, confidence=0.2))
    events += p.feed(Toggle())
    assert not [e for e in events if isinstance(e, MessageDecoded)]
    assert [e for e in events if isinstance(e, ParseError)]


def test_a_1_measured_below_1_is_not_doubtful(default_grammar):
    """Bench M10 at 5 m with passers-by, as decoded: a 3 read 2.444 (confidence 0.11) and,
    in the same message, a 1 read 0.731 (confidence 0.46). Only the 3 could have been
    another count (there is no 0; a 2 is 1.27 LVU away), so the message has one doubtful
    symbol and the check mends it."""
    g = default_grammar
    raws = [3.981, 0.822, 1.049, 2.069, 1.06, 1.066, 1.02, 5.92, 1.009, 3.07, 2.972, 3.897,
            1.021, 1.024, 0.731, 2.444, 1.996, 3.968, 1.052]
    readings = [(round(r), r, max(0.0, 1 - 2 * abs(r - round(r)))) for r in raws]
    events = _feed(Parser(g), readings)
    read = [e for e in events if isinstance(e, MessageDecoded)]
    assert [e.text for e in read] == ['Perception -> Analyze -> Location -> Nearest -> '
                                      'String -> "crack"']
    assert [(c.position, c.measured, c.corrected) for c in read[0].corrections] == [(15, 2, 3)]


def _feed(p: Parser, readings: list[tuple[int, float, float]]) -> list:
    """Feed one session of (lvu, raw, confidence) readings; return every parse event."""
    events = p.feed(Toggle())
    for k, raw, conf in readings:
        events += p.feed(Symbol(k, raw=raw, confidence=conf))
    return events + p.feed(Toggle())


def test_a_confident_symbol_is_never_corrected(default_grammar):
    """"Atomic -> Yes" is 1, 4, 2. A 2 measured as 2.02 is not turned into a 1 because that
    happens to complete a message: the session is refused instead."""
    events = _feed(Parser(default_grammar), [(2, 2.02, 0.96), (4, 4.0, 1.0), (2, 2.0, 1.0)])
    assert not [e for e in events if isinstance(e, MessageDecoded)]
    assert [e for e in events if isinstance(e, ParseError)]


def test_two_doubtful_symbols_are_mended_only_when_allowed(default_grammar):
    """Two symbols read one LVU off, each leaning toward the truth: refused by default (one
    doubtful symbol per message), both corrected with ``max_corrections`` 2."""
    g = default_grammar
    text = "Movement -> TCPMovement -> Self -> Integer -> 20"
    seq = lvus(g, text)
    measured = [(k, float(k), 0.97) for k in seq]
    for i in (8, 10):  # two bit symbols of 20, read 1 -> 2 and 1 -> 2: the check fails
        measured[i] = (seq[i] + 1, seq[i] + 0.6, 0.2)
    assert not [e for e in _feed(Parser(g), measured) if isinstance(e, MessageDecoded)]
    msgs = [e for e in _feed(Parser(g, max_corrections=2), measured)
            if isinstance(e, MessageDecoded)]
    assert [m.text for m in msgs] == [text]
    assert [(c.position, c.measured, c.corrected) for c in msgs[0].corrections] == [
        (8, seq[8] + 1, seq[8]), (10, seq[10] + 1, seq[10])]
    assert list(msgs[0].lvus) == seq


def test_two_corrections_guess_wrong_on_real_decoder_output(default_grammar):
    """Why one doubtful symbol per message is the default: M11 at 5 m dim, no passer-by
    (the MBC bench), read its 11 as 11.94 (a confident 12), its first symbol 4 as 4.36 and
    its check 3 as 3.28 (both doubtful). Allowed two doubtful symbols, the parser mends the
    check to 2, which makes a valid message, the wrong one (IntegerD 11, not 10); by
    default it refuses the message."""
    g = default_grammar
    raws = [4.362, 2.131, 0.886, 2.046, 1.001, 1.048, 1.025, 11.935, 3.28]
    readings = [(round(r), r, max(0.0, 1 - 2 * abs(r - round(r)))) for r in raws]
    assert not [e for e in _feed(Parser(g), readings) if isinstance(e, MessageDecoded)]
    two = [e.text for e in _feed(Parser(g, max_corrections=2), readings)
           if isinstance(e, MessageDecoded)]
    assert two == ["Perception -> Track -> Agent -> Nearest -> IntegerD -> 11"]


def test_two_about_as_likely_corrections_are_refused(default_grammar):
    """Two doubtful symbols whose corrections give two different valid messages: neither
    is taken (with ``margin`` 0 the parser would pick one, here the wrong one)."""
    g = default_grammar
    sent = lvus(g, "Perception -> Analyze -> Container -> IntegerD -> 4")
    measured = [(k, float(k), 0.97) for k in sent]
    measured[1] = (sent[1] + 1, sent[1] + 0.55, 0.1)
    measured[5] = (sent[5], sent[5] - 0.45, 0.1)
    events = _feed(Parser(g, max_corrections=2), measured)
    assert not [e for e in events if isinstance(e, MessageDecoded)]
    assert [e for e in events if isinstance(e, ParseError)]
    guessed = [e.text for e in _feed(Parser(g, max_corrections=2, margin=0.0), measured)
               if isinstance(e, MessageDecoded)]
    assert guessed and guessed != ["Perception -> Analyze -> Container -> IntegerD -> 4"]


def test_a_correction_must_leave_a_rest_that_reads(default_grammar):
    """M01 at 3 m with passers-by (13 symbols measured). Turning the first symbol, a 2 read
    1.73, into a 1 completes "Atomic -> Halt" (1, 1, 1) after three symbols, but the ten
    symbols after it make no message: the reading as measured ran on past it, so the
    correction is not taken and no message comes out."""
    g = default_grammar
    raws = [1.729, 1.235, 1.119, 2.113, 0.959, 2.101, 6.745, 0.971, 0.892, 2.197, 1.007,
            1.028, 2.549]
    readings = [(round(r), r, max(0.0, 1 - 2 * abs(r - round(r)))) for r in raws]
    events = _feed(Parser(g), readings)
    assert not [e for e in events if isinstance(e, MessageDecoded)]
    assert [e for e in events if isinstance(e, ParseError)]


def test_a_correction_waits_until_the_rest_completes_a_message(default_grammar):
    """M13 at 4 m dim with passers-by, as decoded (lvu, raw, confidence). The second
    message's fourth symbol, a 1 read 1.57, read as 2 and the check failed. Turning the
    doubtful 2 at that message's start (2.35) into a 1 completes "Atomic -> Halt", and the
    eleven symbols after it are a valid start of a message, but they never complete one:
    the session closes first. That correction must not be taken on their promise.

    Nor, since session 26, the first message as measured: its doubtful 1 read 1.44
    (confidence 0.12) read as 2 makes ``Manipulation -> Activate -> HeldS``, a different
    valid message 0.78 times as likely, and with the second message broken nothing after
    either reading reads. It was the message sent, but the symbols cannot show it."""
    g = default_grammar
    readings = [(3, 3.093, 0.814), (1, 1.440, 0.119), (1, 0.844, 0.688), (1, 1.066, 0.868),
                (1, 1.047, 0.906), (1, 1.407, 0.186), (2, 1.903, 0.805),
                (2, 2.351, 0.299), (1, 1.050, 0.900), (1, 0.974, 0.948), (2, 1.573, 0.145),
                (2, 2.056, 0.888), (1, 1.034, 0.931), (2, 1.958, 0.916), (3, 3.057, 0.887),
                (2, 1.934, 0.869), (1, 0.810, 0.620), (1, 0.882, 0.765), (1, 0.968, 0.936),
                (3, 2.992, 0.983)]
    events = _feed(Parser(g), readings)
    assert not [e for e in events if isinstance(e, MessageDecoded)]
    errors = [e for e in events if isinstance(e, ParseError)]
    assert [e.kind for e in errors] == ["ambiguous"]
    assert "Manipulation -> Handling -> Tool -> Nearest" in errors[0].reason


def test_a_doubtful_symbol_that_ends_a_message_early_waits_for_its_rival(default_grammar):
    """M01's first symbol, a 2, measured 1.45 (confidence 0.1): as measured the first
    three symbols read ``Atomic -> Halt`` (1, 1, 1) and its check matches by chance. The
    reading with that 1 as 2 is still alive, so Halt waits; that reading completes M01 with
    every later symbol sure, and Halt's rest (ten symbols) reads as no message: M01 is
    taken, as a correction."""
    g = default_grammar
    m01 = [2, 1, 1, 2, 1, 2, 6, 1, 1, 2, 1, 1, 2]
    readings = [(1, 1.45, 0.1)] + [(k, k + 0.03, 0.94) for k in m01[1:]]
    events = _feed(Parser(g), readings)
    read = [e for e in events if isinstance(e, MessageDecoded)]
    assert [e.text for e in read] == ["Movement -> TCPMovement -> Self -> Integer -> 20"]
    assert [(c.position, c.measured, c.corrected) for c in read[0].corrections] == [(0, 1, 2)]
    assert not [e for e in events if isinstance(e, ParseError)]
    # Without corrections the parser reads as measured, at once, as before.
    plain = [e.text for e in _feed(Parser(g, correct=False), readings)
             if isinstance(e, MessageDecoded)]
    assert plain == ["Atomic -> Halt"]


def test_a_contested_reading_is_taken_once_its_rival_dies(default_grammar):
    """M04 with its second symbol, a 1, measured 1.4: read as 2 it starts M05
    (``Manipulation -> Activate -> HeldS``, six symbols), whose rest (M04's last symbol)
    reads as nothing; the reading as measured is then taken, with its doubtful symbol."""
    g = default_grammar
    readings = [(3, 3.0, 1.0), (1, 1.4, 0.2)] + [(k, float(k), 1.0) for k in (1, 1, 1, 1, 2)]
    events = _feed(Parser(g), readings)
    read = [e for e in events if isinstance(e, MessageDecoded)]
    assert [e.text for e in read] == ["Manipulation -> Handling -> Tool -> Nearest"]
    assert read[0].corrections == ()


def test_a_correction_that_ends_a_message_early_is_taken_once_the_next_completes(
        default_grammar):
    """The same correction is taken when the symbols after it do complete a message: a 1
    of "Atomic -> Halt" read as a doubtful 2, then a message of ten symbols read exactly.
    The reading as measured dies at that message's first symbol."""
    g = default_grammar
    nxt = "Manipulation -> Handling -> Tool -> Nearest"
    halt, yes = lvus(g, "Atomic -> Halt"), lvus(g, nxt)
    readings = [(2, 1.62, 0.24)] + [(k, float(k), 0.95) for k in halt[1:] + yes]
    p = Parser(g)
    events = p.feed(Toggle())
    seen_halt_at = None
    for i, (k, raw, conf) in enumerate(readings):
        events += p.feed(Symbol(k, raw=raw, confidence=conf))
        if seen_halt_at is None and any(isinstance(e, MessageDecoded) for e in events):
            seen_halt_at = i
    events += p.feed(Toggle())
    texts = [e.text for e in events if isinstance(e, MessageDecoded)]
    assert texts == ["Atomic -> Halt", nxt]
    # Not before the symbols after it had completed that message.
    assert seen_halt_at == len(readings) - 1


@pytest.mark.parametrize("end", ["signal_lost", "symbols_missing"])
def test_a_held_message_is_given_out_when_the_sender_is_lost(default_grammar, end):
    """M09 at 5 m dim with passers-by, as decoded: every symbol right, its sixth (a 3) read
    3.363, so the reading with it as 4 stays alive and the complete message waits; the
    closing cross was never seen. A lost sender (or a gap) ends the reading as a closing
    cross would: the held message is given out, then the error."""
    g = default_grammar
    raws = [3.044, 5.847, 0.991, 0.996, 2.011, 3.363, 3.037, 2.035]
    p = Parser(g)
    events = p.feed(Toggle())
    for i, r in enumerate(raws):
        k = round(r)
        events += p.feed(Symbol(k, raw=r, confidence=1 - 2 * abs(r - k), t_start=i, t_end=i))
    assert not [e for e in events if isinstance(e, MessageDecoded)]  # held
    if end == "signal_lost":
        events += p.feed(SignalLost(reason="stream ended during a session", t=9.0))
    else:
        events += p.feed(Gap(reason="no symbol", t_start=8.5, t_end=9.0))
    kinds = [e.text if isinstance(e, MessageDecoded) else e.kind for e in events
             if isinstance(e, MessageDecoded | ParseError)]
    assert kinds == ["Manipulation -> Close -> Container -> IntegerD -> 2", end]
