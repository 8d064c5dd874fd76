"""The link header on a parallel channel (vbc_core.link.split) and its model exchange."""

from __future__ import annotations

import random

from hypothesis import given, settings
from hypothesis import strategies as st

from vbc_core.grammar import MessageDecoded, ParseError
from vbc_core.link import (
    Accepted,
    Answer,
    ChannelModel,
    ModelChannel,
    SplitReceiver,
    Timing,
    exchange,
    session_frame,
)
from vbc_core.link.frame import split_frame
from vbc_core.lvu import Symbol, Toggle

ARM, LED = "mbc", "lbc"


def part(lvus, channel, t0, t1):
    return [Toggle(t=t0, channel=channel),
            *(Symbol(k, t_start=t0, t_end=t0, channel=channel) for k in lvus),
            Toggle(t=t1, channel=channel)]


def receiver(g, key, **kw):
    return SplitReceiver(g, key, message_channel=ARM, header_channel=LED, **kw)


def test_header_on_the_led_and_message_on_the_arm_verify_together(default_grammar, key,
                                                                  sessions):
    g = default_grammar
    header, message = split_frame(g.link, session_frame(g, key, 3, sessions[1]))
    recv = receiver(g, key)
    events = []
    led, arm = part(header, LED, 0.5, 9.0), part(message, ARM, 3.3, 19.0)
    # fed event by event, interleaved as a decoder reports them; the LED's session ends first
    for ev in [arm[0], led[0], *led[1:], *arm[1:]]:
        events += recv.feed(ev)
    assert [e.counter for e in events if isinstance(e, Accepted)] == [3]
    assert [m.lvus for m in events if isinstance(m, MessageDecoded)] == [tuple(message)]
    assert [a.kind for a in events if isinstance(a, Answer)] == ["ack"]
    assert recv.state.last == 3


def test_a_message_without_its_header_is_withheld(default_grammar, key, sessions):
    g = default_grammar
    header, message = split_frame(g.link, session_frame(g, key, 1, sessions[0]))
    recv = receiver(g, key)
    events = []
    for ev in part(message, ARM, 0.0, 10.0) + part(header, LED, 40.0, 48.0):
        events += recv.feed(ev)
    events += recv.close(50.0)
    errors = [e for e in events if isinstance(e, ParseError)]
    assert [e.kind for e in errors] == ["unauthenticated", "unauthenticated"]
    assert "no header on lbc" in errors[0].reason
    assert not any(isinstance(e, (MessageDecoded, Accepted)) for e in events)
    # the lone header names its counter: a NACK, so the sender retransmits at once
    assert [(a.kind, a.counter) for a in events if isinstance(a, Answer)] == [("nack", 1)]


def test_a_header_for_other_messages_fails_the_tag(default_grammar, key, sessions):
    g = default_grammar
    header, _ = split_frame(g.link, session_frame(g, key, 1, sessions[0]))
    recv = receiver(g, key)
    events = []
    for ev in part(header, LED, 0.0, 8.0) + part(sessions[2], ARM, 0.0, 12.0):
        events += recv.feed(ev)
    assert [e.kind for e in events if isinstance(e, ParseError)] == ["unauthenticated"]
    assert not any(isinstance(e, MessageDecoded) for e in events)


def timing(g):
    # seconds proportional to the symbols (the CLI gives the encoders' real durations)
    def split_s(framed):
        header, message = split_frame(g.link, framed)
        return max(len(header), len(message) + 1.0)
    return Timing(split_s, lambda lvus: float(len(lvus)), 1.0)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10 ** 6), loss=st.floats(0.0, 0.6), header_loss=st.floats(0.0, 0.6),
       forge=st.floats(0.0, 0.3), replay=st.floats(0.0, 0.3))
def test_split_exchanges_deliver_at_most_once_and_never_a_forgery(
        default_grammar, key, sessions, seed, loss, header_loss, forge, replay):
    g = default_grammar
    rng = random.Random(seed)
    channel = ModelChannel(ChannelModel(loss, 0.0, 0.02), rng, ChannelModel(loss, 0.0, 0.0),
                           parallel=ChannelModel(header_loss, 0.0, 0.001))
    res = exchange(g, key, sessions[:3], channel, timing(g), rng=rng, forge=forge,
                   replay=replay, split=(ARM, LED))
    assert res.accepted_wrong == 0
    assert len(res.executed) == len(set(res.executed)) and res.executed == sorted(res.executed)
    for row in res.sessions:
        if row["delivered"]:
            assert row["index"] in res.executed


def test_a_clean_split_exchange_takes_one_attempt_each(default_grammar, key, sessions):
    g = default_grammar
    rng = random.Random(1)
    channel = ModelChannel(ChannelModel(0.0), rng)
    res = exchange(g, key, sessions, channel, timing(g), rng=rng, split=(ARM, LED))
    assert res.executed == list(range(len(sessions))) and res.attempts == len(sessions)
