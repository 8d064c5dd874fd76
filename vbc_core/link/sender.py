"""The sending end of the link layer, a pure state machine (stop-and-wait ARQ).

``send`` a session's message symbols: it returns a :class:`Transmit` (the authenticated
frame, :mod:`.frame`) and waits. Feed it what the sender's camera read back (``answer``, the
symbols of one answer session) or tell it that the wait ran out (``timeout``):

* an ACK whose counter digits and tag match the session in flight: :class:`Delivered`;
* a NACK for it, or a timeout: the same frame again (:class:`Transmit`, the next attempt),
  until ``max_attempts``; then :class:`NotDelivered`. The receiver tells a retransmission of
  a session it already accepted by its counter and only acknowledges it again;
* anything else (a forged or misread answer, one for another counter): :class:`Ignored`.

Every session gets a fresh counter, delivered or not, so a counter is never reused for other
messages. The caller persists ``next_counter`` (``--link-state``).
"""

from __future__ import annotations

import hmac
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

from ..grammar.model import Grammar
from . import frame as fr
from .frame import ACK, LinkError, LinkKey


class SenderPhase(Enum):
    IDLE = "idle"
    WAITING = "waiting"  # a session is in flight, waiting for its answer


@dataclass(frozen=True)
class Transmit:
    counter: int
    attempt: int
    lvus: tuple[int, ...]


@dataclass(frozen=True)
class Delivered:
    counter: int
    attempts: int


@dataclass(frozen=True)
class NotDelivered:
    counter: int
    attempts: int
    reason: str


@dataclass(frozen=True)
class Ignored:
    reason: str


SenderEvent = Transmit | Delivered | NotDelivered | Ignored


class LinkSender:
    def __init__(self, grammar: Grammar, key: LinkKey, next_counter: int = 1,
                 max_attempts: int = 5, acked: int = 0):
        if next_counter < 1:
            raise LinkError(f"counters start at 1, got {next_counter}")
        if max_attempts < 1:
            raise LinkError(f"max_attempts must be >= 1, got {max_attempts}")
        self.g = grammar
        self.spec = fr.link_spec(grammar)
        self._key = key
        self.next_counter = next_counter
        #: the highest counter the receiver acknowledged (0: none yet)
        self.acked = acked
        self.max_attempts = max_attempts
        self.phase = SenderPhase.IDLE
        self._frame: tuple[int, ...] = ()
        self._attempt = 0
        self._counter = 0

    @property
    def in_flight(self) -> int | None:
        return self._counter if self.phase is SenderPhase.WAITING else None

    @property
    def ahead(self) -> int:
        """How far the next session's counter runs ahead of the last acknowledged one. The
        receiver places counters within half the window of its own (``frame.reconstruct``)."""
        return self.next_counter - self.acked

    def send(self, lvus: Sequence[int]) -> Transmit:
        if self.phase is SenderPhase.WAITING:
            raise LinkError(f"session {self._counter} is still in flight")
        self._counter = self.next_counter
        self.next_counter += 1
        self._frame = tuple(fr.session_frame(self.g, self._key, self._counter, lvus))
        self._attempt = 1
        self.phase = SenderPhase.WAITING
        return Transmit(self._counter, 1, self._frame)

    def answer(self, lvus: Sequence[int]) -> list[SenderEvent]:
        if self.phase is not SenderPhase.WAITING:
            return [Ignored("no session in flight")]
        frame = fr.read_answer(self.spec, lvus)
        if frame is None:
            return [Ignored("not an answer frame")]
        if frame.residue != self._counter % self.spec.window:
            return [Ignored(f"an answer for another counter (residue {frame.residue})")]
        want = fr.answer_tag(self.g, self._key, self._counter, frame.kind)
        if not hmac.compare_digest(bytes(frame.tag), bytes(want)):
            return [Ignored("the answer's tag does not verify")]
        if frame.kind == ACK:
            self.phase = SenderPhase.IDLE
            self.acked = max(self.acked, self._counter)
            return [Delivered(self._counter, self._attempt)]
        return self._again("NACK")

    def timeout(self) -> list[SenderEvent]:
        if self.phase is not SenderPhase.WAITING:
            return []
        return self._again("no answer")

    def _again(self, why: str) -> list[SenderEvent]:
        if self._attempt >= self.max_attempts:
            self.phase = SenderPhase.IDLE
            return [NotDelivered(self._counter, self._attempt,
                                 f"{why} after {self._attempt} attempt(s)")]
        self._attempt += 1
        return [Transmit(self._counter, self._attempt, self._frame)]
