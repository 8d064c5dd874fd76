"""Property tests of both link state machines against arbitrary loss, duplication,
reordering and tampering of sessions (hypothesis)."""

from __future__ import annotations

import random

from hypothesis import given, settings
from hypothesis import strategies as st

from vbc_core.grammar import MessageDecoded, ParseError
from vbc_core.link import (
    Accepted,
    Answer,
    Delivered,
    Ignored,
    LinkReceiver,
    LinkSender,
    NotDelivered,
    Timing,
    Transmit,
    answer_frame,
    exchange,
    session_frame,
)
from vbc_core.lvu import Symbol, Toggle, session

SLOW = settings.get_profile("properties")  # tests/conftest.py: PROPERTIES

#: one item shown to the receiver: an intact session, one with a symbol changed, one cut
#: short, or a forgery (a guessed header on real messages)
item = st.one_of(
    st.tuples(st.just("intact"), st.integers(0, 11)),
    st.tuples(st.just("flip"), st.integers(0, 11), st.integers(0, 40), st.sampled_from([-1, 1, 2])),
    st.tuples(st.just("cut"), st.integers(0, 11), st.integers(0, 40)),
    st.tuples(st.just("forge"), st.integers(0, 11), st.lists(st.integers(1, 4), min_size=12,
                                                             max_size=12)),
)


@SLOW
@given(order=st.lists(item, max_size=30), picks=st.lists(st.integers(0, 4), min_size=12,
                                                          max_size=12))
def test_receiver_gives_each_session_once_in_order_and_only_if_it_verifies(
        default_grammar, key, sessions, order, picks):
    g = default_grammar
    frames = [session_frame(g, key, c + 1, sessions[picks[c]]) for c in range(12)]
    recv = LinkReceiver(g, key, max_failures=10 ** 6)
    last, released = 0, []
    for what, i, *rest in order:
        lvus = list(frames[i])
        if what == "flip":
            pos = rest[0] % len(lvus)
            lvus[pos] = max(1, lvus[pos] + rest[1]) if lvus[pos] + rest[1] >= 1 else lvus[pos] + 1
        elif what == "cut":
            lvus = lvus[:rest[0] % len(lvus)]
        elif what == "forge":
            lvus = rest[0] + sessions[picks[i]]
        events = recv.feed_all(session(lvus))
        got = [e for e in events if isinstance(e, MessageDecoded)]
        accepted = [e for e in events if isinstance(e, Accepted)]
        kinds = {e.kind for e in events if isinstance(e, ParseError)}
        acks = [e for e in events if isinstance(e, Answer) and e.kind == "ack"]
        c = i + 1
        intact = lvus == frames[i]
        if intact and last < c <= last + 8:
            assert [a.counter for a in accepted] == [c]
            assert [k for m in got for k in m.lvus] == sessions[picks[i]]
            assert [a.counter for a in acks] == [c]
            released.append(c)
            last = c
        elif intact and last - 8 < c <= last:
            assert not got and not accepted and "replayed" in kinds
            assert [a.counter for a in acks] == [c]  # acknowledged again
        else:
            # out of the window, changed, cut or forged: nothing given out, nothing ACKed
            # (a forgery or a change verifies with probability 2^-20)
            assert not got and not accepted and not acks
            assert kinds & {"unauthenticated"} or (intact and kinds)
        assert recv.state.last == last
    assert released == sorted(set(released))


answer_item = st.one_of(
    st.tuples(st.just("ack"), st.integers(-20, 20)),
    st.tuples(st.just("nack"), st.integers(-20, 20)),
    st.tuples(st.just("forged"), st.lists(st.integers(1, 4), min_size=13, max_size=13)),
    st.tuples(st.just("timeout"), st.just(0)),
)


@SLOW
@given(script=st.lists(st.lists(answer_item, max_size=12), min_size=1, max_size=6),
       max_attempts=st.integers(1, 5))
def test_sender_concludes_each_session_once_and_only_on_a_valid_ack(
        default_grammar, key, sessions, script, max_attempts):
    g = default_grammar
    sender = LinkSender(g, key, max_attempts=max_attempts)
    used = []
    for n, answers in enumerate(script):
        tx = sender.send(sessions[n % len(sessions)])
        assert tx.counter not in used and tx.attempt == 1
        used.append(tx.counter)
        transmits, outcome = 1, None
        for what, arg in answers:
            if what == "timeout":
                events = sender.timeout()
            elif what == "forged":
                events = sender.answer(arg)
            elif tx.counter + arg >= 1:
                events = sender.answer(answer_frame(g, key, tx.counter + arg, what))
            else:
                continue
            for e in events:
                if outcome is not None:
                    assert isinstance(e, Ignored) or e is None
                    continue
                if isinstance(e, Transmit):
                    transmits += 1
                    assert e.counter == tx.counter and e.lvus == tx.lvus
                elif isinstance(e, Delivered):
                    assert what == "ack" and arg == 0
                    outcome = e
                elif isinstance(e, NotDelivered):
                    assert transmits == max_attempts
                    outcome = e
                else:
                    assert isinstance(e, Ignored)
                    # the one answer that must never be ignored in flight
                    assert not (what in ("ack", "nack") and arg == 0)
        assert transmits <= max_attempts
        if outcome is None:  # conclude it: time out until the bound
            while outcome is None:
                for e in sender.timeout():
                    if isinstance(e, Transmit):
                        transmits += 1
                    else:
                        outcome = e
            assert isinstance(outcome, NotDelivered) and transmits == max_attempts
        assert outcome.attempts == transmits
    assert used == sorted(used)


class ScriptedChannel:
    """A channel hypothesis drives: each session dropped, shown once, shown twice, or
    replaced by (or preceded by) one recorded earlier."""

    def __init__(self, data):
        self.data = data
        self.seen: dict[str, list[list[int]]] = {"f": [], "b": []}

    def _show(self, way: str, lvus):
        past = self.seen[way]
        past.append(list(lvus))
        what = self.data.draw(st.sampled_from(["drop", "once", "twice", "old", "old_then"]))
        old = past[self.data.draw(st.integers(0, len(past) - 1))]
        shown = {"drop": [], "once": [lvus], "twice": [lvus, lvus], "old": [old],
                 "old_then": [old, lvus]}[what]
        events: list = []
        for s in shown:
            events += [Toggle(), *(Symbol(k) for k in s), Toggle()]
        return events

    def forward(self, lvus):
        return self._show("f", lvus)

    def backward(self, lvus):
        return self._show("b", lvus)


@SLOW
@given(data=st.data(), n=st.integers(1, 5), max_attempts=st.integers(1, 4))
def test_exchange_never_executes_twice_nor_out_of_order(default_grammar, key, sessions, data,
                                                        n, max_attempts):
    timing = Timing(lambda lvus: float(len(lvus)), lambda lvus: float(len(lvus)))
    res = exchange(default_grammar, key, sessions[:n], ScriptedChannel(data), timing,
                   max_attempts=max_attempts, rng=random.Random(0))
    assert res.accepted_wrong == 0
    assert res.executed == sorted(set(res.executed))  # each at most once, in order
    for row in res.sessions:
        assert 1 <= row["attempts"] <= max_attempts
        if row["delivered"]:
            assert res.executed.count(row["index"]) == 1
    assert [r["index"] for r in res.sessions] == list(range(n))
