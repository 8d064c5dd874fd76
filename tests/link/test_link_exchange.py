"""The receiver's lockout, the state it persists, and seeded exchanges over the channel model."""

from __future__ import annotations

import random

from vbc_core.grammar import MessageDecoded, ParseError
from vbc_core.link import (
    Accepted,
    ChannelModel,
    LinkReceiver,
    ModelChannel,
    ReceiverState,
    StateChanged,
    Timing,
    exchange,
    session_frame,
)
from vbc_core.lvu import Symbol, Toggle


def shown(lvus, t):
    return [Toggle(t=t), *(Symbol(k) for k in lvus), Toggle(t=t)]


def kinds(events):
    return [e.kind for e in events if isinstance(e, ParseError)]


def test_lockout_after_repeated_failures_doubles_until_a_session_verifies(
        default_grammar, key, sessions):
    g = default_grammar
    recv = LinkReceiver(g, key, max_failures=3, lockout_s=10.0)
    forged = [1] * g.link.header_len + sessions[0]
    for t in (0.0, 1.0):
        assert kinds(recv.feed_all(shown(forged, t))) == ["unauthenticated"]
    assert kinds(recv.feed_all(shown(forged, 2.0))) == ["unauthenticated", "locked_out"]
    good = session_frame(g, key, 1, sessions[1])
    locked = recv.feed_all(shown(good, 5.0))  # a genuine session, refused unread
    assert kinds(locked) == ["locked_out"] and not any(isinstance(e, Accepted) for e in locked)
    assert recv.state.locked_until == 12.0
    for t in (13.0, 14.0, 15.0):
        recv.feed_all(shown(forged, t))
    assert recv.state.locked_until == 15.0 + 20.0  # the second lockout is twice as long
    later = recv.feed_all(shown(good, 36.0))
    assert [e.counter for e in later if isinstance(e, Accepted)] == [1]
    assert recv.state == ReceiverState(last=1, lockouts=1)  # one doubling undone


def test_replays_do_not_reset_the_run_of_failures(default_grammar, key, sessions):
    g = default_grammar
    recv = LinkReceiver(g, key, max_failures=3, lockout_s=10.0)
    genuine = session_frame(g, key, 1, sessions[0])
    recv.feed_all(shown(genuine, 0.0))
    forged = [1] * g.link.header_len + sessions[0]
    out = []
    for t in range(6):  # a guess, a replay of the genuine session, a guess, ...
        out += recv.feed_all(shown(forged if t % 2 == 0 else genuine, float(t)))
    assert kinds(out).count("replayed") == 2 and "locked_out" in kinds(out)


def test_state_survives_a_restart(default_grammar, key, sessions):
    g = default_grammar
    first = LinkReceiver(g, key)
    events = first.feed_all(shown(session_frame(g, key, 4, sessions[2]), 0.0))
    saved = [e.state for e in events if isinstance(e, StateChanged)][-1]
    # the state is announced before the messages are given out: persist, then act
    first_change = next(i for i, e in enumerate(events) if isinstance(e, StateChanged))
    assert first_change < min(i for i, e in enumerate(events) if isinstance(e, MessageDecoded))
    restarted = LinkReceiver(g, key, ReceiverState.from_json(saved.to_json()))
    again = restarted.feed_all(shown(session_frame(g, key, 4, sessions[2]), 1.0))
    assert kinds(again) == ["replayed"] and not any(isinstance(e, MessageDecoded) for e in again)


def test_a_doubtful_message_symbol_mended_by_the_parser_still_verifies(default_grammar, key,
                                                                       sessions):
    g = default_grammar
    framed = session_frame(g, key, 1, sessions[1])
    pos = g.link.header_len  # the category symbol, 3, read 2.45 -> 2 with low confidence
    events = [Toggle(), *(Symbol(k) for k in framed[:pos]), Symbol(2, raw=2.45, confidence=0.2),
              *(Symbol(k) for k in framed[pos + 1:]), Toggle()]
    out = LinkReceiver(g, key).feed_all(events)
    assert [e.counter for e in out if isinstance(e, Accepted)] == [1]
    assert [list(m.lvus) for m in out if isinstance(m, MessageDecoded)] == [sessions[1]]


def test_seeded_exchanges_at_30_percent_session_loss(default_grammar, key, sessions):
    timing = Timing(lambda lvus: 0.5 * len(lvus), lambda lvus: 0.4 * len(lvus))
    model = ChannelModel(session_loss=0.3, symbol_loss=0.002, off_by_one=0.018)
    totals = {"delivered": 0, "not": 0, "executed": 0}
    for seed in range(60):
        rng = random.Random(seed)
        res = exchange(default_grammar, key, sessions[:3], ModelChannel(model, rng), timing,
                       rng=rng, forge=0.1, replay=0.1)
        assert res.accepted_wrong == 0
        assert res.executed == sorted(set(res.executed))
        for row in res.sessions:
            if row["delivered"]:
                assert res.executed.count(row["index"]) == 1
            else:
                assert row["attempts"] == 5 and "attempt" in row["reason"]
        totals["delivered"] += sum(r["delivered"] for r in res.sessions)
        totals["not"] += sum(not r["delivered"] for r in res.sessions)
        totals["executed"] += len(res.executed)
        assert res.time_s > 0 and res.attempts >= 3
    # the channel is bad but not hopeless: most messages get through
    assert totals["delivered"] > totals["not"]
