"""The receiving end of the link layer, a pure state machine: LVU events in, events out.

:class:`LinkReceiver` wraps the grammar :class:`~vbc_core.grammar.parser.Parser`. In each
session it reads the header (counter digits, tag digits; :mod:`.frame`), hands the symbols
after it to the parser, and holds every message the parser decodes. When the session closes:

* the tag verifies and the counter is new: the counter is recorded (:class:`StateChanged`,
  which the caller must persist *before* acting on the messages), the held messages are given
  out, then :class:`Accepted` and an ACK :class:`Answer`;
* the tag verifies but the counter is not above the last accepted one: a ``replayed`` error,
  no message, and an ACK again (a retransmission of a session that had arrived: its sender
  missed the first ACK); the run of failures is not reset;
* the tag does not verify: an ``unauthenticated`` error, no message, a NACK; after
  ``max_failures`` such failures in a row the receiver is locked for ``lockout_s`` seconds,
  doubled at each further lockout until a session verifies (``locked_out``: sessions are
  refused unread, so a forger gets ``max_failures`` guesses per lockout); a genuine session
  undoes one doubling, a replayed one nothing;
* the session did not read whole (a grammar error, a gap, a lost sender, an unreadable
  header): an ``unauthenticated`` error ("nothing verified"), no message, a NACK when the
  counter digits were read. Not counted as a forgery attempt: no tag was checked.

Errors are :class:`~vbc_core.grammar.parser.ParseError` events with those kinds, so every
tool that prints parse errors prints them. The key never appears in an event.
"""

from __future__ import annotations

import hmac
from dataclasses import dataclass, replace

from ..grammar.model import Grammar
from ..grammar.parser import MessageDecoded, ParseError, Parser, SessionEnded
from ..lvu import Gap, LVUEvent, SignalLost, Symbol, Toggle
from . import frame as fr
from .frame import ACK, NACK, LinkKey


@dataclass(frozen=True)
class ReceiverState:
    """What a receiver remembers about one sender (persisted in ``--link-state``)."""

    last: int = 0  # highest counter accepted (senders start at 1)
    failures: int = 0  # tags that failed in a row
    lockouts: int = 0  # lockouts since the last verified session
    locked_until: float = 0.0  # session time (s) before which sessions are refused

    def to_json(self) -> dict:
        return {"last": self.last, "failures": self.failures, "lockouts": self.lockouts,
                "locked_until": self.locked_until}

    @classmethod
    def from_json(cls, data: dict) -> ReceiverState:
        return cls(int(data.get("last", 0)), int(data.get("failures", 0)),
                   int(data.get("lockouts", 0)), float(data.get("locked_until", 0.0)))


@dataclass(frozen=True)
class Accepted:
    counter: int
    messages: int
    t: float
    channel: str = ""


@dataclass(frozen=True)
class Answer:
    """What the receiver's actuator must show now: an ACK or NACK session's symbols."""

    kind: str  # ack | nack
    counter: int
    lvus: tuple[int, ...]
    t: float
    channel: str = ""


@dataclass(frozen=True)
class StateChanged:
    """The receiver's state for one sender changed: persist it under ``slot`` (the sender id,
    or ``sender@channel`` for one channel of a receiver reading several) before acting."""

    sender: str
    state: ReceiverState
    slot: str = ""

    def __post_init__(self) -> None:
        if not self.slot:
            object.__setattr__(self, "slot", self.sender)


LinkEvent = Accepted | Answer | StateChanged


class LinkReceiver:
    """One receiver's link end for one sender (one key). ``feed`` LVU events, get events."""

    def __init__(self, grammar: Grammar, key: LinkKey, state: ReceiverState | None = None, *,
                 channel: str = "", max_failures: int = 8, lockout_s: float = 60.0,
                 parser: Parser | None = None, slot: str = ""):
        self.g = grammar
        self.spec = fr.link_spec(grammar)
        self._key = key
        self.state = state or ReceiverState()
        self.channel = channel
        #: where the state is persisted (``StateChanged.slot``): by default the sender id
        self.slot = slot or key.sender
        #: consecutive tag failures that lock the receiver
        self.max_failures = max_failures
        #: the first lockout's length (s); each further one doubles it
        self.lockout_s = lockout_s
        self._parser = parser or Parser(grammar, channel=channel)
        self._open = False

    # -- public ---------------------------------------------------------------------------
    def feed(self, ev: LVUEvent) -> list:
        if isinstance(ev, Toggle):
            return self._close(ev) if self._open else self._start(ev)
        if not self._open:
            return []
        if isinstance(ev, Symbol):
            if not self._header_given and len(self._header) < self.spec.header_len:
                self._header.append(ev.lvu)
                return []
            return self._inner(self._parser.feed(ev))
        if isinstance(ev, Gap):
            if not self._header_given and len(self._header) < self.spec.header_len:
                self._broken = "a gap in the header"
            return self._inner(self._parser.feed(ev))
        if isinstance(ev, SignalLost):
            self._broken = self._broken or f"sender lost: {ev.reason}"
            out = self._inner(self._parser.feed(ev))
            return out + self._verdict(ev.t, ev.frame)
        raise TypeError(f"not an LVU event: {ev!r}")

    def feed_all(self, events: list[LVUEvent]) -> list:
        out: list = []
        for ev in events:
            out.extend(self.feed(ev))
        return out

    def feed_header(self, lvus: list[int], broken: str | None = None) -> None:
        """The open session's header, read elsewhere (a parallel channel carried it: see
        :class:`~vbc_core.link.split.SplitReceiver`); every symbol after this is a message
        symbol. ``broken`` says why the header cannot be trusted (the session is then not
        verified)."""
        if not self._open:
            raise ValueError("feed_header needs an open session (feed its opening Toggle)")
        self._header, self._header_given = list(lvus), True
        if broken or len(lvus) != self.spec.header_len:
            self._broken = self._broken or broken or (
                f"the link header has {len(lvus)} symbols, not {self.spec.header_len}")

    def close(self, t: float = 0.0, frame: int | None = None) -> list:
        """End of the stream: an open session is refused as unread."""
        if not self._open:
            return []
        self._broken = self._broken or "the stream ended inside the session"
        return self._inner(self._parser.close(t, frame)) + self._verdict(t, frame)

    # -- internals ------------------------------------------------------------------------
    def _start(self, ev: Toggle) -> list:
        self._open = True
        self._header: list[int] = []
        self._header_given = False
        self._held: list[MessageDecoded] = []
        self._broken: str | None = None
        return self._parser.feed(ev)

    def _close(self, ev: Toggle) -> list:
        return self._inner(self._parser.feed(ev)) + self._verdict(ev.t, ev.frame)

    def _inner(self, events: list) -> list:
        """Parser events through: messages held, errors mark the session unverifiable."""
        out = []
        for e in events:
            if isinstance(e, MessageDecoded):
                self._held.append(e)
                continue
            if isinstance(e, ParseError):
                self._broken = self._broken or f"{e.kind} at message symbol {e.position}"
            if isinstance(e, SessionEnded) and not e.clean:
                self._broken = self._broken or "the session did not read whole"
            out.append(e)
        return out

    def _error(self, kind: str, reason: str, t: float, frame: int | None) -> ParseError:
        return ParseError(kind, reason, None, "", None, t, frame, self.channel)

    def _answer(self, kind: str, counter: int, t: float) -> Answer:
        lvus = fr.answer_frame(self.g, self._key, counter, kind)
        return Answer(kind, counter, tuple(lvus), t, self.channel)

    def _verdict(self, t: float, frame: int | None) -> list:
        self._open = False
        held, self._held = self._held, []
        n = len(held)
        withheld = f"{n} message(s) withheld" if n else "no message"
        st = self.state
        if t < st.locked_until:
            return [self._error("locked_out", f"refused unread: locked after repeated "
                                f"authentication failures until t={st.locked_until:g} s; "
                                f"{withheld}", t, frame)]
        spec = self.spec
        cd = spec.counter_digits
        digits = fr.from_lvus(spec, self._header[:cd]) if len(self._header) >= cd else None
        counter = (fr.reconstruct(spec, st.last, fr.residue(spec, digits))
                   if digits is not None else None)
        if self._broken or len(self._header) != spec.header_len:
            why = self._broken or "the session ended inside the link header"
            out: list = [self._error("unauthenticated", f"nothing verified ({why}); {withheld}",
                                     t, frame)]
            if counter is not None and counter >= 1:
                out.append(self._answer(NACK, counter, t))
            return out
        tag = self._header[cd:]
        lvus = [k for m in held for k in m.lvus]
        good = (counter is not None and counter >= 1
                and fr.tag_code(spec).decode(tag) is not None
                and hmac.compare_digest(bytes(tag),
                                        bytes(fr.session_tag(self.g, self._key, counter, lvus))))
        if not good:
            return self._failed(t, frame, counter, withheld)
        if counter <= st.last:
            # Failures are not reset: a replayed genuine session must not buy a forger more
            # guesses.
            return [self._error("replayed", f"counter {counter} was already accepted (last "
                                f"{st.last}): not executed again; {withheld}", t, frame),
                    self._answer(ACK, counter, t)]
        # A genuine session undoes one doubling of the lockout (not all: interleaved with
        # genuine traffic a forger still climbs) and ends the run of failures.
        self._set(ReceiverState(last=counter, lockouts=max(0, st.lockouts - 1)))
        return [StateChanged(self._key.sender, self.state, self.slot), *held,
                Accepted(counter, n, t, self.channel), self._answer(ACK, counter, t)]

    def _failed(self, t: float, frame: int | None, counter: int | None, withheld: str) -> list:
        st = replace(self.state, failures=self.state.failures + 1)
        out: list = [self._error("unauthenticated", f"the session's tag does not verify; "
                                 f"{withheld}", t, frame)]
        if st.failures >= self.max_failures:
            until = t + self.lockout_s * 2 ** st.lockouts
            st = replace(st, failures=0, lockouts=st.lockouts + 1, locked_until=until)
            out.append(self._error("locked_out", f"{self.max_failures} failed tags in a row: "
                                   f"sessions refused unread until t={until:g} s", t, frame))
        self._set(st)
        out.insert(0, StateChanged(self._key.sender, st, self.slot))
        if counter is not None and counter >= 1:
            out.append(self._answer(NACK, counter, t))
        return out

    def _set(self, st: ReceiverState) -> None:
        self.state = st
