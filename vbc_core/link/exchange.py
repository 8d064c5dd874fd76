"""A two-way exchange, sender and receiver state machines driven against a channel. Pure:
the channel and the timings are passed in (a seeded model here; the CLI also has one that
renders and decodes video through the camera simulator both ways).

Time is accounted from the encoders' durations the caller gives (``Timing``): each attempt
costs the session's duration; then either the answer's duration (after ``turnaround_s``) when
the sender read an answer, or the sender's whole wait (``timeout_s``) when it did not.
"""

from __future__ import annotations

import dataclasses
import random
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

from ..grammar.model import Grammar
from ..grammar.parser import MessageDecoded
from ..lvu import LVUEvent, Symbol, Toggle
from .frame import LinkKey, SessionCollector, longest_answer, split_frame, tag_code
from .receiver import Accepted, Answer, LinkReceiver
from .sender import Delivered, LinkSender, NotDelivered, Transmit
from .split import SplitReceiver


class Channel(Protocol):
    """What each end's camera reads of the other's actuator showing ``lvus``, as LVU events
    (an empty list: the session was missed). A channel for split sessions (the header on a
    parallel channel, :mod:`.split`) also has ``forward_split(message, header, channels)``:
    both shown at once, the events tagged with ``channels`` = (message's, header's)."""

    def forward(self, lvus: Sequence[int]) -> list[LVUEvent]: ...

    def backward(self, lvus: Sequence[int]) -> list[LVUEvent]: ...


@dataclass(frozen=True)
class ChannelModel:
    """Seeded faults per session and per symbol."""

    session_loss: float = 0.3  # a whole session missed (its ToggleCommunications not seen)
    symbol_loss: float = 0.0  # a symbol missed without a trace (the worst case: no Gap)
    off_by_one: float = 0.0  # a symbol read one LVU up or down (doubtful, as decoders say)

    def __post_init__(self) -> None:
        for name in ("session_loss", "symbol_loss", "off_by_one"):
            p = getattr(self, name)
            if not 0.0 <= p <= 1.0:
                raise ValueError(f"{name} must be a probability in [0, 1], got {p}")


class ModelChannel:
    """The sender's sessions read with ``model``'s faults, the answers with ``answers``'s
    (default the same)."""

    def __init__(self, model: ChannelModel, rng: random.Random,
                 answers: ChannelModel | None = None, parallel: ChannelModel | None = None):
        self.model = model
        self.answers = answers or model
        #: the faults of a header shown on a parallel channel (default: the answers', an LED)
        self.parallel = parallel or self.answers
        self.rng = rng

    def _read(self, m: ChannelModel, lvus: Sequence[int]) -> list[LVUEvent]:
        rng = self.rng
        if rng.random() < m.session_loss:
            return []
        out: list[LVUEvent] = [Toggle()]
        for k in lvus:
            if rng.random() < m.symbol_loss:
                continue
            if rng.random() < m.off_by_one:
                step = 1 if k == 1 or rng.random() < 0.5 else -1
                out.append(Symbol(k + step, raw=k + 0.55 * step, confidence=0.2))
            else:
                out.append(Symbol(k))
        out.append(Toggle())
        return out

    def forward(self, lvus: Sequence[int]) -> list[LVUEvent]:
        return self._read(self.model, lvus)

    def backward(self, lvus: Sequence[int]) -> list[LVUEvent]:
        return self._read(self.answers, lvus)

    def forward_split(self, message: Sequence[int], header: Sequence[int],
                      channels: tuple[str, str]) -> list[LVUEvent]:
        """Each part read (or missed) on its own channel, with its own faults."""
        return ([dataclasses.replace(e, channel=channels[1])
                 for e in self._read(self.parallel, header)]
                + [dataclasses.replace(e, channel=channels[0])
                   for e in self._read(self.model, message)])


@dataclass(frozen=True)
class Timing:
    send_s: Callable[[Sequence[int]], float]  # the sender's session duration
    answer_s: Callable[[Sequence[int]], float]  # the receiver's answer duration
    turnaround_s: float = 1.0  # from a session's end to the answer's start


@dataclass
class ExchangeResult:
    sessions: list[dict] = field(default_factory=list)  # per message, in order
    executed: list[int] = field(default_factory=list)  # message indices the receiver acted on
    accepted_wrong: int = 0  # accepted content that no session with that counter carried
    attempts: int = 0
    time_s: float = 0.0
    forgeries: int = 0  # attacker sessions injected
    replays: int = 0

    def to_json(self) -> dict:
        delivered = [s for s in self.sessions if s["delivered"]]
        return {"messages": len(self.sessions), "delivered": len(delivered),
                "not_delivered": len(self.sessions) - len(delivered),
                "attempts": self.attempts, "time_s": round(self.time_s, 3),
                "executed": self.executed, "accepted_wrong": self.accepted_wrong,
                "forgeries": self.forgeries, "replays": self.replays,
                "sessions": self.sessions}


def exchange(g: Grammar, key: LinkKey, sessions: Sequence[Sequence[int]], channel: Channel,
             timing: Timing, *, max_attempts: int = 5, rng: random.Random | None = None,
             forge: float = 0.0, replay: float = 0.0,
             receiver: LinkReceiver | SplitReceiver | None = None,
             split: tuple[str, str] | None = None) -> ExchangeResult:
    """Send each session's message symbols in turn, stop-and-wait, and record what happened.

    ``forge`` / ``replay``: before each attempt, with these probabilities an attacker shows
    the receiver a session with a guessed tag, or one it recorded earlier. ``split`` =
    (message channel, header channel): the header is shown on a parallel channel at the same
    time as the messages (``channel.forward_split``; a :class:`SplitReceiver` reads them;
    ``timing.send_s`` gets the whole frame and accounts for both)."""
    rng = rng or random.Random(0)
    sender = LinkSender(g, key, max_attempts=max_attempts)
    recv: LinkReceiver | SplitReceiver = receiver or (
        SplitReceiver(g, key, message_channel=split[0], header_channel=split[1])
        if split else LinkReceiver(g, key))
    collector = SessionCollector()
    res = ExchangeResult()
    sent_by_counter: dict[int, tuple[int, tuple[int, ...]]] = {}
    recorded: list[tuple[int, ...]] = []
    spec = sender.spec
    # The sender waits for the longest answer there can be, and a turnaround either side.
    timeout_s = 2 * timing.turnaround_s + timing.answer_s(longest_answer(spec))

    held: list[MessageDecoded] = []

    def at_receiver(events: list[LVUEvent]) -> list[Answer]:
        answers = []
        for ev in events:
            answers += at_receiver_out(recv.feed(_at(ev, res.time_s)))
        return answers

    def at_receiver_out(events: list) -> list[Answer]:
        """The receiver's events: what it executed recorded, its answers returned."""
        answers = []
        for out in events:
            if isinstance(out, MessageDecoded):
                held.append(out)
            elif isinstance(out, Accepted):
                got = tuple(k for m in held for k in m.lvus)
                index, want = sent_by_counter.get(out.counter, (-1, None))
                if want != got:
                    res.accepted_wrong += 1
                else:
                    res.executed.append(index)
                held.clear()
            elif isinstance(out, Answer):
                answers.append(out)
        return answers

    def attacker(lvus: Sequence[int]) -> None:
        if forge and rng.random() < forge:
            res.forgeries += 1
            code = tag_code(spec)
            fake = ([rng.randrange(spec.digit_base) + 1 for _ in range(spec.counter_digits)]
                    + code.encode(rng.randrange(code.size)))
            at_receiver(_shown(fake + list(lvus)))
        if replay and recorded and rng.random() < replay:
            res.replays += 1
            at_receiver(_shown(rng.choice(recorded)))

    def _shown(framed: Sequence[int]) -> list[LVUEvent]:
        """A session shown to the receiver as is (split: on both channels at once)."""
        if not split:
            return [Toggle(), *(Symbol(k) for k in framed), Toggle()]
        header, message = split_frame(spec, framed)
        return [*_session(header, split[1]), *_session(message, split[0])]

    for index, lvus in enumerate(sessions):
        tx: Transmit | None = sender.send(lvus)
        sent_by_counter[tx.counter] = (index, tuple(lvus))
        row: dict = {"index": index, "counter": tx.counter}
        while tx is not None:
            res.attempts += 1
            attacker(lvus)
            recorded.append(tx.lvus)
            res.time_s += timing.send_s(tx.lvus)
            if split:
                header, message = split_frame(spec, tx.lvus)
                shown = channel.forward_split(message, header, split)  # type: ignore[attr-defined]
            else:
                shown = channel.forward(tx.lvus)
            answers = at_receiver(shown)
            if isinstance(recv, SplitReceiver):  # a part whose partner was missed: judged now
                answers += at_receiver_out(recv.expire(res.time_s + 2 * recv.slack_s + 1.0))
            verdict: list = []
            for ans in answers:
                wait = timing.turnaround_s + timing.answer_s(ans.lvus)
                for ev in channel.backward(ans.lvus):
                    for lv in collector.feed(ev):
                        verdict.extend(sender.answer(lv))
                if any(isinstance(v, (Transmit, Delivered, NotDelivered)) for v in verdict):
                    res.time_s += wait
                    break
            else:
                res.time_s += timeout_s
                verdict = sender.timeout()
            tx = None
            for v in verdict:
                if isinstance(v, Transmit):
                    tx = v
                elif isinstance(v, Delivered):
                    row.update(delivered=True, attempts=v.attempts)
                elif isinstance(v, NotDelivered):
                    row.update(delivered=False, attempts=v.attempts, reason=v.reason)
        res.sessions.append(row)
    return res


def _session(lvus: Sequence[int], channel: str) -> list[LVUEvent]:
    return [Toggle(channel=channel), *(Symbol(k, channel=channel) for k in lvus),
            Toggle(channel=channel)]


def _at(ev: LVUEvent, t: float) -> LVUEvent:
    if isinstance(ev, Toggle):
        return Toggle(t=t, frame=ev.frame, channel=ev.channel, info=ev.info)
    return ev
