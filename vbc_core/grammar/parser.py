"""The incremental session parser: LVU events in, parse events out. No I/O (the h11 shape).

Feed it :mod:`vbc_core.lvu` events one at a time (``feed``). It opens a session on a
ToggleCommunications, reads symbols through the ATN (``vbc_core.grammar.atn``), emits each
message the moment it is complete, chains messages within the session, and closes on the next
ToggleCommunications. On an impossible symbol it emits a :class:`ParseError` (position, expected
group, LVU received) and ignores symbols until the next ToggleCommunications; messages already
emitted are never retracted. A :class:`~vbc_core.lvu.Gap` (symbols the decoder could not read)
does the same: the message it interrupts is reported as ``symbols_missing`` and nothing after it
in the session is read, since no one knows where the next message would start.

Soft information: when the grammar declares a check symbol, the parser also follows, for every
*doubtful* symbol of the current message (decoder confidence below ``trust``), the readings one
LVU up or down (ranked by the decoder's raw value and confidence). If the reading as measured
fails, the likeliest correction that completes a message with a valid check is taken and
reported in :attr:`MessageDecoded.corrections`, but only when it is safe to:

- a symbol the decoder was sure of is never changed (a 2 measured as 2.02 does not become a 1
  because that happens to complete a message);
- a message with more than ``max_corrections`` doubtful symbols is refused, not guessed;
- the chosen reading must be ``margin`` times likelier than any other complete reading that
  gives a different message: when two mended messages are about as likely, neither is taken;
- a reading that ends the message before the measured one did is only taken if the symbols
  after it read as the next message(s), once they complete one (until then it waits).

The reading as measured is not above suspicion either: the check cannot tell apart two
readings that take different paths through the grammar. When it completes a message while a
reading with one of its doubtful symbols changed is still alive and within ``margin`` of it
(a 2 measured 1.45 completes ``Atomic -> Halt`` as 1, 1, 1, its check matching by chance,
while the 2 starts a longer message), it waits in reserve like a correction: it is taken once
that rival dies and the symbols after it read, the margin decides if both complete, and it is
refused (``ambiguous``) if neither can be confirmed (``hold_contested``).

Exact symbols (confidence 1.0) are never corrected.

Without a check symbol nothing can confirm a count, so a symbol whose raw reading lies
further than ``max_offset`` LVU from the whole count it was rounded to (a 3 measured 3.59
and rounded to 4) is not read at all: the message it belongs to is refused
(``uncertain_symbol``) and, as after an impossible symbol, nothing more of the session is
read (had it been the other count, the message would have taken another path through the
grammar). A 1 measured below 1 is exempt: no count lies on that side of it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

from ..lvu import Gap, LVUEvent, SignalLost, Symbol, Toggle
from . import atn
from .message import Message
from .model import CHECK, EA, VA, VALUE, Grammar
from .sentence import render

#: The default ``Parser.max_offset`` (LVU). A raw reading is at most 0.5 from the count it
#: rounds to; 0.5 means it is as close to the next count, so past some distance the count
#: is a guess that only a check symbol could confirm. The value is chosen on the benchmark's
#: dev split, between the farthest reading of a symbol in a message read right and the
#: nearest of the misreads it must stop (docs/protocol.md, section 6, has the measurement).
MAX_OFFSET = 0.4


class ParserState(Enum):
    IDLE = "idle"  # waiting for a ToggleCommunications
    SESSION = "session"  # reading messages
    LOST = "lost"  # after an error: waiting for the closing ToggleCommunications


@dataclass(frozen=True)
class SessionStarted:
    t: float
    frame: int | None
    channel: str
    info: dict = field(default_factory=dict, compare=False)
    #: The sender the session came from (``vbc_core.lvu.Toggle.sender``; "" for one sender).
    sender: str = ""


@dataclass(frozen=True)
class SymbolRead:
    """A symbol accepted by the likeliest reading so far."""

    position: int  # index of the symbol in the session
    group: str
    meaning: str
    lvu: int
    symbol: Symbol
    sender: str = ""


@dataclass(frozen=True)
class Correction:
    position: int  # index in the session of the corrected symbol
    measured: int
    corrected: int
    score: float


@dataclass(frozen=True)
class MessageDecoded:
    message: Message
    text: str
    sentence: str
    lvus: tuple[int, ...]  # as read (after correction), check symbol included
    symbols: tuple[Symbol, ...]  # as measured
    position: int  # session index of the first symbol
    corrections: tuple[Correction, ...]
    channel: str
    sender: str = ""

    @property
    def correction(self) -> Correction | None:
        """The first correction (None when the message was read as measured)."""
        return self.corrections[0] if self.corrections else None

    @property
    def t_start(self) -> float:
        return self.symbols[0].t_start

    @property
    def t_end(self) -> float:
        return self.symbols[-1].t_end

    @property
    def frame_start(self) -> int | None:
        return self.symbols[0].frame_start

    @property
    def frame_end(self) -> int | None:
        return self.symbols[-1].frame_end

    @property
    def confidence(self) -> float:
        return min(s.confidence for s in self.symbols)


@dataclass(frozen=True)
class ParseError:
    """Something the grammar could not accept. ``kind`` is one of ``impossible_symbol``,
    ``check_failed``, ``incomplete`` (session closed mid-message), ``symbols_missing`` (the
    decoder reported a gap), ``signal_lost``, ``ambiguous`` (a message read as measured
    refused: a doubtful symbol read another way made a different message as likely, and
    what followed it did not read) or ``uncertain_symbol`` (no check symbol in the grammar,
    and a symbol's raw reading lies more than ``Parser.max_offset`` from its count)."""

    kind: str
    reason: str
    position: int | None
    expected: str
    lvu: int | None
    t: float
    frame: int | None
    channel: str
    sender: str = ""


@dataclass(frozen=True)
class SessionEnded:
    t: float
    frame: int | None
    channel: str
    messages: int
    clean: bool
    sender: str = ""


ParseEvent = SessionStarted | SymbolRead | MessageDecoded | ParseError | SessionEnded


@dataclass(frozen=True)
class _Hyp:
    state: atn.State
    corrections: tuple[Correction, ...]
    score: float
    end: int = -1  # buffer index after the last symbol, once complete


def _meaning(exp: atn.Expect, lvu: int) -> str:
    if exp.choice is not None and lvu in exp.choice.by_lvu:
        name = exp.choice.by_lvu[lvu]
        return f"{exp.group}={name}" if exp.group in (EA, VA) else name
    if exp.group == CHECK:
        return "check"
    if exp.group == VALUE:
        return exp.what.split(" ")[0] + " literal"
    return str(lvu)


class Parser:
    """One receiver's parser for one channel. ``feed`` events in; get parse events out."""

    def __init__(self, grammar: Grammar, channel: str = "", correct: bool = True,
                 min_score: float = 1e-6, trust: float = 0.5, max_corrections: int = 1,
                 margin: float = 4.0, hold_contested: bool = True,
                 max_offset: float | None = MAX_OFFSET):
        self.g = grammar
        self.channel = channel
        self.correct = correct and grammar.integrity is not None
        self.min_score = min_score
        #: a symbol read with a confidence below this is doubtful: only doubtful symbols are
        #: ever corrected
        self.trust = trust
        #: a message with more doubtful symbols than this is refused when its reading as
        #: measured fails: a few doubtful symbols can be mended, a doubtful message not
        self.max_corrections = max_corrections
        #: the correction taken must be this many times likelier than any other complete
        #: reading that gives a different message
        self.margin = margin
        #: a message read as measured waits while a reading with one of its doubtful
        #: symbols changed is alive and within ``margin`` of it (``_contested``); off: it is
        #: taken the moment it completes
        self.hold_contested = hold_contested
        #: grammars without a check symbol only: a symbol whose raw reading lies further
        #: than this (LVU) from the count it was rounded to refuses its message
        #: (``uncertain_symbol``; see :data:`MAX_OFFSET`); None: every reading is taken
        if max_offset is not None and not 0.0 < max_offset <= 0.5:
            raise ValueError(f"max_offset must be in (0, 0.5] LVU or None, got {max_offset!r}")
        self.max_offset = max_offset if grammar.integrity is None else None
        self.state = ParserState.IDLE
        self._position = 0
        self._messages = 0
        self._errors = 0
        self._reset_message()

    # -- public ---------------------------------------------------------------------------
    @property
    def expecting(self) -> atn.Expect | None:
        """What the likeliest reading expects next (None when not in a session)."""
        if self.state is not ParserState.SESSION:
            return None
        best = self._best_alive()
        return atn.expect(self.g, best.state if best else atn.start())

    def feed(self, event: LVUEvent) -> list[ParseEvent]:
        if isinstance(event, Toggle):
            return self._toggle(event)
        if isinstance(event, SignalLost):
            return self._lost(event)
        if isinstance(event, Gap):
            return self._gap(event) if self.state is ParserState.SESSION else []
        if isinstance(event, Symbol):
            if self.state is ParserState.SESSION:
                return self._symbol(event)
            return []
        raise TypeError(f"not an LVU event: {event!r}")

    def feed_all(self, events: list[LVUEvent]) -> list[ParseEvent]:
        out: list[ParseEvent] = []
        for ev in events:
            out.extend(self.feed(ev))
        return out

    def close(self, t: float = 0.0, frame: int | None = None) -> list[ParseEvent]:
        """End of the stream: an open session ends as incomplete."""
        if self.state is ParserState.IDLE:
            return []
        return self._end_session(t, frame, "the stream ended before the closing "
                                              "ToggleCommunications")

    # -- internals ------------------------------------------------------------------------
    def _reset_message(self) -> None:
        self._buffer: list[Symbol] = []
        self._start_position = self._position
        self._hyps: list[_Hyp] = [_Hyp(atn.start(), (), 1.0)]
        self._done: list[_Hyp] = []  # corrected readings that completed, kept in reserve

    def _best_alive(self) -> _Hyp | None:
        return max(self._hyps, key=lambda h: (h.score, -len(h.corrections)), default=None)

    def _toggle(self, ev: Toggle) -> list[ParseEvent]:
        if self.state is ParserState.IDLE:
            self.state = ParserState.SESSION
            self._position = 0
            self._messages = 0
            self._errors = 0
            self._reset_message()
            return [SessionStarted(ev.t, ev.frame, self.channel, dict(ev.info))]
        return self._end_session(ev.t, ev.frame, "the session closed in the middle of a message")

    def _lost(self, ev: SignalLost) -> list[ParseEvent]:
        if self.state is ParserState.IDLE:
            return []
        out = self._take_held()
        out.append(ParseError("signal_lost", ev.reason, self._position, self._expect_text(),
                              None, ev.t, ev.frame, self.channel))
        self._errors += 1
        self.state = ParserState.IDLE
        out.append(SessionEnded(ev.t, ev.frame, self.channel, self._messages, False))
        return out

    def _gap(self, ev: Gap) -> list[ParseEvent]:
        """Symbols may be missing: the message in progress (if any) and every symbol up to
        the closing ToggleCommunications are refused. Messages already read stand."""
        out = self._take_held()
        out.append(ParseError("symbols_missing", ev.reason, self._position,
                              self._expect_text(), None, ev.t_end, ev.frame_end, self.channel))
        self._errors += 1
        self.state = ParserState.LOST
        self._reset_message()
        return out

    def _take_held(self) -> list[ParseEvent]:
        """Before a gap or a lost sender ends the reading: the message read as measured and
        held while contested (``_contested``) is taken as at the session's end, since its
        rival can no longer complete; nothing else held is."""
        if self.state is not ParserState.SESSION or all(h.corrections for h in self._done):
            return []
        best, _ = self._correction_to_take(final=True)
        if best is None or best.corrections:
            return []
        return self._emit(best)

    def _end_session(self, t: float, frame: int | None, why: str) -> list[ParseEvent]:
        out: list[ParseEvent] = []
        if self.state is ParserState.SESSION and self._buffer:
            while True:
                got = self._settle(final=True)
                out.extend(got)
                # A message taken here may leave symbols after it: they are settled too.
                if not (self._buffer and self.state is ParserState.SESSION
                        and any(isinstance(e, MessageDecoded) for e in got)):
                    break
            if self._buffer:
                exp = self._expect_text()
                out.append(ParseError("incomplete", why, self._position, exp, None, t, frame,
                                      self.channel))
                self._errors += 1
        self.state = ParserState.IDLE
        out.append(SessionEnded(t, frame, self.channel, self._messages, self._errors == 0))
        return out

    def _expect_text(self) -> str:
        exp = self.expecting
        return exp.describe() if exp else ""

    def _symbol(self, s: Symbol) -> list[ParseEvent]:
        if self._uncertain(s):
            return self._refuse_uncertain(s)
        out: list[ParseEvent] = []
        pos = self._position
        self._position += 1
        before = self._best_alive()
        self._buffer.append(s)
        new: list[_Hyp] = []
        for h in self._hyps:
            nxt = atn.step(self.g, h.state, s.lvu)
            if isinstance(nxt, atn.State):
                new.append(_Hyp(nxt, h.corrections, h.score, len(self._buffer)))
            if (self.correct and len(h.corrections) < self.max_corrections
                    and self._doubtful(s)):
                for alt in s.alternatives():
                    score = h.score * s.neighbour_likelihood(alt)
                    if score < self.min_score:
                        continue
                    nxt = atn.step(self.g, h.state, alt)
                    if isinstance(nxt, atn.State):
                        corr = Correction(pos, s.lvu, alt, score)
                        new.append(_Hyp(nxt, (*h.corrections, corr), score,
                                        len(self._buffer)))
        if before is not None:
            exp = atn.expect(self.g, before.state)
            lvu = s.lvu
            chosen = next((h for h in new if h.corrections == before.corrections), None)
            if chosen is not None and chosen.corrections and chosen.corrections[-1].position == pos:
                lvu = chosen.corrections[-1].corrected
            out.append(SymbolRead(pos, exp.group, _meaning(exp, lvu), lvu, s))
        self._done.extend(h for h in new if h.state.complete and h.corrections)
        self._hyps = [h for h in new if not h.state.complete]
        exact = next((h for h in new if h.state.complete and not h.corrections), None)
        if exact is not None:
            if not self._contested(exact):
                out.extend(self._emit(exact))
                return out
            # A doubtful symbol read another way is still a likely start of a different
            # message: the reading as measured waits in reserve like a correction.
            self._done.append(exact)
        primary_alive = any(not h.corrections for h in self._hyps)
        if not primary_alive:
            out.extend(self._settle(final=False))
        return out

    def _settle(self, final: bool) -> list[ParseEvent]:
        """The measured reading is dead (or the session ends): take the best completed
        correction, keep waiting for one, or report the error."""
        best, waiting = self._correction_to_take(final)
        if best is not None:
            return self._emit_and_continue(best)
        if (self._hyps or waiting) and not final:
            return []  # a correction may still complete the message, or be confirmed
        error = self._measured_error(final) if self._buffer else None
        if error is None:
            return []
        self._errors += 1
        self.state = ParserState.LOST
        self._reset_message()
        return [error]

    def _correction_to_take(self, final: bool) -> tuple[_Hyp | None, bool]:
        """The likeliest trusted completed correction, unless the session goes on and a
        likelier reading is still alive (a longer correction must not be cut short), or
        another complete reading of a different message is nearly as likely (ambiguous);
        and whether a correction still waits for the symbols after it to complete a
        message (see ``_rest_verdict``)."""
        verdicts = [(h, self._rest_verdict(h, final)) for h in self._done if self._trusted(h)]
        self._done = [h for h, v in verdicts if v != "fails"]
        ready = [h for h, v in verdicts if v == "fits"]
        waiting = max((h.score for h, v in verdicts if v == "pending"), default=0.0)
        pending = waiting > 0.0
        if not ready:
            return None, pending
        best = max(ready, key=lambda h: h.score)
        if waiting > best.score:
            return None, pending  # a likelier correction still waits for its confirmation
        rival = max((h.score for h in self._hyps), default=0.0)
        if not best.corrections:
            rival *= self.margin  # the reading as measured, contested (``_contested``)
        if not (final or not self._hyps or rival <= best.score):
            return None, pending
        text = best.state.message().text()
        other = max((h.score for h in self._done if h.state.message().text() != text),
                    default=0.0)
        if other * self.margin > best.score:
            return None, pending
        return best, pending

    def _emit_and_continue(self, best: _Hyp) -> list[ParseEvent]:
        """Emit the corrected message; symbols read past its end start the next one."""
        rest = self._buffer[best.end :]
        out = self._emit(best)
        for sym in rest:
            out.extend(e for e in self._symbol(sym) if not isinstance(e, SymbolRead))
        return out

    def _measured_error(self, final: bool) -> ParseError | None:
        """Why the symbols as measured fail: the first one the grammar rejects. None when they
        are merely incomplete at the end of the session (the caller reports that)."""
        last = self._buffer[-1]
        st, consumed, before = self._replay_measured()
        if isinstance(st, atn.Reject) and before.complete:
            # A message read as measured, held while contested, that nothing confirmed.
            return ParseError("ambiguous",
                              f"{before.message().text()!r} as measured rests on a doubtful "
                              "symbol that read another way starts a different message, and "
                              "the symbols after it do not read as one: refused",
                              self._start_position, "", None, last.t_end, last.frame_end,
                              self.channel)
        if isinstance(st, atn.Reject):
            kind = "check_failed" if st.expected.group == CHECK else "impossible_symbol"
            lvu = self._buffer[consumed].lvu if consumed < len(self._buffer) else last.lvu
            return ParseError(kind, st.reason, self._start_position + consumed,
                              st.expected.describe(), lvu, last.t_end, last.frame_end,
                              self.channel)
        if final:
            return None
        return ParseError("impossible_symbol", "no reading of the symbols fits the grammar",
                          self._position - 1, "", last.lvu, last.t_end, last.frame_end,
                          self.channel)

    def _rest_verdict(self, h: _Hyp, final: bool) -> str:
        """Whether the symbols read after the end of ``h`` read as the next message(s):
        ``fits``, ``fails``, or ``pending`` (no error yet, but no message completed either,
        and the session goes on).

        A correction that ends a message early leaves the rest of the buffer to the next
        message. If the rest fails the grammar, the reading as measured, which ran on past it,
        was the better explanation: a 2 measured as 1.73 that a correction turns into a 1 to
        end a three-symbol message must not be taken while ten symbols after it make no sense.
        Nor while they merely have not failed yet: bench M13 at 4 m dim (two lanes) had a
        misread symbol kill its second message, and a doubtful 2 at that message's start
        "corrected" to 1 read it as ``Atomic -> Halt``, the eleven symbols after it a prefix
        of a message that never completed. Such a correction waits until the rest completes
        a message (taken), fails, or the session closes.
        """
        rest = self._buffer[h.end :]
        if not rest:
            return "fits"
        sub = Parser(self.g, channel=self.channel, correct=self.correct,
                     min_score=self.min_score, trust=self.trust,
                     max_corrections=self.max_corrections, margin=self.margin,
                     hold_contested=self.hold_contested, max_offset=self.max_offset)
        out = sub.feed(Toggle(channel=self.channel))
        for sym in rest:
            out.extend(sub.feed(sym))
        if final:
            out.extend(sub.close())
        if any(isinstance(e, ParseError) for e in out):
            return "fails"
        if final or any(isinstance(e, MessageDecoded) for e in out):
            return "fits"
        return "pending"

    def _contested(self, exact: _Hyp) -> bool:
        """Whether the message read as measured must wait: a reading with a doubtful
        symbol changed is still alive and within ``margin`` of it.

        The check symbol cannot tell such readings apart when the changed symbol is one
        that chooses the message's path: a 2 measured as 1.5 that ends ``Atomic -> Halt``
        passes its check by chance (one in five) while the 2 was the start of a longer
        message. The measured reading is then taken only once that rival dies or the
        symbols after it read as the next message; when both complete, the margin
        decides (``_correction_to_take``), and an ambiguous pair is refused."""
        if not (self.correct and self.hold_contested):
            return False
        rival = max((h.score for h in self._hyps), default=0.0)
        return rival * self.margin > exact.score

    def _uncertain(self, s: Symbol) -> bool:
        """Whether ``s`` is too far from a whole count to be read without a check symbol
        (``max_offset``); a 1 measured below 1 has no other count on that side."""
        if self.max_offset is None or s.raw is None:
            return False
        if s.lvu == 1 and s.raw < 1.0:
            return False
        return abs(s.raw - s.lvu) > self.max_offset

    def _refuse_uncertain(self, s: Symbol) -> list[ParseEvent]:
        """The symbol as measured, then the error: the message in progress and the rest of
        the session are not read (as after an impossible symbol)."""
        pos = self._position
        self._position += 1
        best = self._best_alive()
        exp = atn.expect(self.g, best.state if best else atn.start())
        raw = float(s.raw if s.raw is not None else s.lvu)
        error = ParseError(
            "uncertain_symbol",
            f"symbol read {raw:.2f} LVU, {abs(raw - s.lvu):.2f} from the count {s.lvu} it "
            f"rounds to (more than {self.max_offset:g}), and the grammar has no check "
            "symbol to confirm it: refused", pos, exp.describe(), s.lvu, s.t_end,
            s.frame_end, self.channel)
        self._errors += 1
        self.state = ParserState.LOST
        self._reset_message()
        return [SymbolRead(pos, exp.group, _meaning(exp, s.lvu), s.lvu, s), error]

    def _doubtful(self, s: Symbol) -> bool:
        """Whether ``s`` may have been another count: its confidence is below ``trust``,
        unless it is a 1 measured below 1, which has no neighbour on that side (the
        decoder's confidence is symmetric; a 2 is 1.5 LVU or more away)."""
        if s.confidence >= self.trust:
            return False
        return not (s.lvu == 1 and s.raw is not None and s.raw < 1.0)

    def _trusted(self, h: _Hyp) -> bool:
        """At most ``max_corrections`` doubtful symbols in the message ``h`` reads (the
        reading as measured, held while contested, is not a correction)."""
        if not h.corrections:
            return True
        doubtful = sum(1 for s in self._buffer[: h.end] if self._doubtful(s))
        return doubtful <= self.max_corrections

    def _replay_measured(self) -> tuple[atn.State | atn.Reject, int, atn.State]:
        """The symbols as measured through the ATN: where they end (a state, or the first
        rejection), how many were taken, and the last state reached before that."""
        st: atn.State = atn.start()
        for i, s in enumerate(self._buffer):
            nxt = atn.step(self.g, st, s.lvu)
            if isinstance(nxt, atn.Reject):
                return nxt, i, st
            st = nxt
        return st, len(self._buffer), st

    def _emit(self, h: _Hyp) -> list[ParseEvent]:
        symbols = tuple(self._buffer[: h.end])
        lvus = [s.lvu for s in symbols]
        for c in h.corrections:
            lvus[c.position - self._start_position] = c.corrected
        msg = h.state.message()
        self._messages += 1
        ev = MessageDecoded(msg, msg.text(), render(self.g, msg), tuple(lvus), symbols,
                            self._start_position, h.corrections, self.channel)
        self._position = self._start_position + h.end
        self._reset_message()
        return [ev]


def read_messages(grammar: Grammar, events: list[LVUEvent], channel: str = ""
                  ) -> list[MessageDecoded]:
    """The messages a receiver reads from one channel's whole event stream (a decoded
    clip), as ``vbc decode`` would: a session still open at the end is closed."""
    p = Parser(grammar, channel=channel)
    return [e for e in p.feed_all(events) + p.close() if isinstance(e, MessageDecoded)]


def parse_lvus(grammar: Grammar, lvus: list[int], channel: str = "") -> list[ParseEvent]:
    """Parse one whole session given as exact LVU counts (no ToggleCommunications needed)."""
    p = Parser(grammar, channel=channel)
    events: list[ParseEvent] = list(p.feed(Toggle(channel=channel)))
    for i, k in enumerate(lvus):
        events.extend(p.feed(Symbol(k, t_start=float(i), t_end=float(i), channel=channel)))
    events.extend(p.feed(Toggle(t=float(len(lvus)), channel=channel)))
    return events
