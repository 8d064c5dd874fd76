"""The link header on a parallel channel: a pure state machine combining two channels' sessions.

A sender with two actuators on one clock (an arm and an LED on it) can
show the message session on one channel (``message_channel``, the arm) and, at the same time,
the link header -- counter digits and tag, :func:`~vbc_core.link.frame.split_frame` -- as a
session of its own on the other (``header_channel``, the LED). The session then takes as long
as the longer of the two instead of their sum.

:class:`SplitReceiver` buffers each channel's sessions (opening Toggle to closing Toggle or
SignalLost) and pairs a header session with the message session whose time span it overlaps
(within ``slack_s``): both were started together. A pair goes through one
:class:`~vbc_core.link.receiver.LinkReceiver` as one authenticated session, so the rules,
lockout, counters and answers are exactly those of a single-channel session. A session with
no partner (the other channel missed it: their spans do not overlap, or the stream ended) is
judged alone: a message alone is ``unauthenticated`` (nothing verified, its messages
withheld), a header alone is ``unauthenticated`` with a NACK for its counter, so the sender
retransmits at once. Other channels (a decoder's fused channel) are ignored: a session is
judged once. The verdict comes when both parts have closed, so messages are given out after
the later of the two ends.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from ..grammar.model import Grammar
from ..lvu import Gap, LVUEvent, SignalLost, Symbol, Toggle
from .frame import LinkKey
from .receiver import LinkReceiver, ReceiverState


@dataclass
class _Part:
    """One channel's session, buffered until its partner is known."""

    opening: Toggle
    events: list[LVUEvent] = field(default_factory=list)  # after the opening Toggle
    t1: float | None = None  # when it closed (None: still open)
    broken: str | None = None

    @property
    def t0(self) -> float:
        return self.opening.t

    def symbols(self) -> list[int]:
        return [e.lvu for e in self.events if isinstance(e, Symbol)]


class SplitReceiver:
    """A link receiver for sessions whose header rides on ``header_channel`` while the
    messages ride on ``message_channel``. ``feed`` takes both channels' LVU events (by their
    ``channel``), or use one :meth:`view` per channel where a parser per channel is expected.
    Events out are the inner :class:`LinkReceiver`'s, on ``message_channel``."""

    def __init__(self, grammar: Grammar, key: LinkKey, state: ReceiverState | None = None, *,
                 message_channel: str, header_channel: str, slack_s: float = 1.0,
                 max_failures: int = 8, lockout_s: float = 60.0, slot: str = ""):
        if message_channel == header_channel:
            raise ValueError("the header and the messages need two channels")
        self.inner = LinkReceiver(grammar, key, state, channel=message_channel,
                                  max_failures=max_failures, lockout_s=lockout_s, slot=slot)
        self.message_channel = message_channel
        self.header_channel = header_channel
        #: how far apart (s) the two parts' spans may be and still be one session
        self.slack_s = slack_s
        self._open: dict[str, _Part | None] = {message_channel: None, header_channel: None}
        self._done: dict[str, list[_Part]] = {message_channel: [], header_channel: []}
        self._views: dict[str, _View] = {}

    @property
    def state(self) -> ReceiverState:
        return self.inner.state

    @property
    def slot(self) -> str:
        return self.inner.slot

    @property
    def channel(self) -> str:
        return self.message_channel

    def view(self, channel: str) -> _View:
        """What a per-channel caller (the CLI's one parser per channel) feeds and closes."""
        if channel not in self._views:
            self._views[channel] = _View(self, channel)
        return self._views[channel]

    def views(self) -> list[_View]:
        return list(self._views.values())

    def feed(self, ev: LVUEvent) -> list:
        ch = ev.channel
        if ch not in self._open:
            return []
        out = self.expire(ev.t if isinstance(ev, (Toggle, SignalLost)) else ev.t_start)
        part = self._open[ch]
        if isinstance(ev, Toggle):
            if part is None:
                self._open[ch] = _Part(ev)
                return out
            part.events.append(ev)
            self._finish(ch, part, ev.t)
            return out + self._pair()
        if part is None:
            return out
        if isinstance(ev, SignalLost):
            part.broken = part.broken or f"sender lost: {ev.reason}"
            part.events.append(ev)
            self._finish(ch, part, ev.t)
            return out + self._pair()
        if isinstance(ev, Gap):
            part.broken = part.broken or "a gap"
        part.events.append(ev)
        return out

    def expire(self, t: float) -> list:
        """Time is ``t``: a closed part that ended more than ``slack_s`` before it, while the
        other channel has nothing open or waiting, can have no partner any more and is judged
        alone (``feed`` calls this at every event; a caller without a stream, like the model
        exchange, calls it after each attempt)."""
        out: list = []
        for ch, other in ((self.header_channel, self.message_channel),
                          (self.message_channel, self.header_channel)):
            parts = self._done[ch]
            while (parts and not self._done[other] and self._open[other] is None
                   and (parts[0].t1 or 0.0) + self.slack_s < t):
                out.extend(self._alone(parts.pop(0)))
        return out

    def close_channel(self, channel: str, t: float = 0.0) -> list:
        """One channel's stream ended: its open part ends broken (and may pair)."""
        part = self._open.get(channel)
        if part is None:
            return []
        part.broken = part.broken or "the stream ended inside the session"
        self._finish(channel, part, t)
        return self._pair()

    def close(self, t: float = 0.0, frame: int | None = None) -> list:
        """End of the stream: open parts end broken, every part still unpaired is judged."""
        for ch, part in self._open.items():
            if part is not None:
                part.broken = part.broken or "the stream ended inside the session"
                self._finish(ch, part, t)
        out = self._pair()
        pending = sorted(self._done[self.message_channel] + self._done[self.header_channel],
                         key=lambda p: p.t0)
        for part in pending:
            out.extend(self._alone(part))
        for parts in self._done.values():
            parts.clear()
        return out

    # -- internals ------------------------------------------------------------------------
    def _finish(self, ch: str, part: _Part, t: float) -> None:
        part.t1 = t
        self._open[ch] = None
        self._done[ch].append(part)

    def _overlap(self, a: _Part, b: _Part) -> bool:
        assert a.t1 is not None and b.t1 is not None
        return a.t0 <= b.t1 + self.slack_s and b.t0 <= a.t1 + self.slack_s

    def _pair(self) -> list:
        out: list = []
        heads, msgs = self._done[self.header_channel], self._done[self.message_channel]
        while heads and msgs:
            h, m = heads[0], msgs[0]
            if self._overlap(h, m):
                heads.pop(0)
                msgs.pop(0)
                out.extend(self._judge(m, h.symbols(), h.broken and
                                       f"the header on {self.header_channel}: {h.broken}"))
                continue
            # the one that ended first has no partner: the other channel missed it
            lone = heads.pop(0) if (h.t1 or 0.0) <= (m.t1 or 0.0) else msgs.pop(0)
            out.extend(self._alone(lone))
        return out

    def _alone(self, part: _Part) -> list:
        if part.opening.channel == self.header_channel:
            why = (f"a header on {self.header_channel} with no session on "
                   f"{self.message_channel} beside it")
            closing = Toggle(t=part.t1 or part.t0, channel=self.message_channel)
            message = _Part(dataclasses.replace(part.opening, channel=self.message_channel),
                            [closing], part.t1)
            return self._judge(message, part.symbols(), why)
        return self._judge(part, [], f"no header on {self.header_channel} beside it")

    def _judge(self, message: _Part, header: list[int], broken: str | None) -> list:
        inner = self.inner
        out = inner.feed(dataclasses.replace(message.opening, channel=self.message_channel))
        inner.feed_header(header, broken or message.broken)
        events = message.events
        if not events or not isinstance(events[-1], (Toggle, SignalLost)):
            events = [*events, Toggle(t=message.t1 or message.t0, channel=self.message_channel)]
        for ev in events:
            out.extend(inner.feed(ev))
        return out


class _View:
    """One channel of a :class:`SplitReceiver`, with a parser's ``feed``/``close``."""

    def __init__(self, owner: SplitReceiver, channel: str):
        self.owner = owner
        self.channel = channel
        self.closed = False

    @property
    def state(self) -> ReceiverState:
        return self.owner.state

    @property
    def slot(self) -> str:
        return self.owner.slot

    def feed(self, ev: LVUEvent) -> list:
        return self.owner.feed(dataclasses.replace(ev, channel=self.channel))

    def close(self, t: float = 0.0, frame: int | None = None) -> list:
        """Closes this channel; the last view closed ends the stream for the receiver."""
        self.closed = True
        out = self.owner.close_channel(self.channel, t)
        if all(v.closed for v in self.owner.views()):
            out.extend(self.owner.close(t, frame))
        return out
