"""The link layer's frame: keys, MAC tags as digit symbols, counters, answer sessions.

Pure code (no I/O). An authenticated session on the wire is

    TC  counter digits  tag digits  message symbols ...  TC

and the receiver's answer (on its own actuator) is

    TC  kind  counter digits  answer-tag digits  TC

Every digit ``d`` (0 <= d < ``LinkSpec.digit_base``) is sent as ``d + 1`` LVU; the grammar's
``[link]`` table (:class:`~vbc_core.grammar.model.LinkSpec`) fixes the base and the lengths.
The tag is HMAC-SHA256 under the pair's shared key over a domain label, the grammar's name,
the sender id, the *full* counter (8 bytes; only its low digits are sent) and the session's
message symbols, truncated to ``tag_digits`` base-``digit_base`` digits: a guess is right with
probability ``digit_base ** -tag_digits`` per attempt (2^-20 for the default 10 base-4 digits).
The key never appears in a ``repr``, a log line or an event.
"""

from __future__ import annotations

import hashlib
import hmac
from collections.abc import Sequence
from dataclasses import dataclass, field

from ..grammar.model import Grammar, LinkSpec
from ..lvu import Gap, LVUEvent, SignalLost, Symbol, Toggle

_SESSION = b"vbc-link/1/session\0"
_ANSWER = b"vbc-link/1/answer\0"
ACK, NACK = "ack", "nack"


class LinkError(ValueError):
    """A link-layer misuse: a grammar without ``[link]``, a bad key, a bad counter."""


@dataclass(frozen=True)
class LinkKey:
    """The shared secret of one sender-receiver pair and the sender's id (both ends know it)."""

    secret: bytes = field(repr=False)
    sender: str = "sender"

    def __post_init__(self) -> None:
        if len(self.secret) < 16:
            raise LinkError("a link key needs at least 16 bytes of secret")
        if not self.sender or "\0" in self.sender:
            raise LinkError("a sender id must be a non-empty string without NUL")

    def __repr__(self) -> str:  # the secret never shows
        return f"LinkKey(sender={self.sender!r}, secret=<{len(self.secret)} bytes>)"


def link_spec(g: Grammar) -> LinkSpec:
    """The grammar's link frame, or a :class:`LinkError` saying the grammar has none."""
    if g.link is None:
        raise LinkError(f"grammar {g.name!r} has no [link] table: it cannot carry "
                        "authenticated sessions (docs/link.md)")
    return g.link


def _digits(value: int, base: int, n: int) -> list[int]:
    """``n`` base-``base`` digits of ``value``, most significant first."""
    out = []
    for _ in range(n):
        out.append(value % base)
        value //= base
    return out[::-1]


def _mac_digits(key: LinkKey, label: bytes, body: bytes, base: int, n: int) -> list[int]:
    digest = hmac.digest(key.secret, label + body, hashlib.sha256)
    return _digits(int.from_bytes(digest, "big"), base, n)


def _context(g: Grammar, key: LinkKey, counter: int) -> bytes:
    if counter < 0 or counter >= 2 ** 64:
        raise LinkError(f"counter {counter} is outside 0..2^64-1")
    return (g.name.encode() + b"\0" + key.sender.encode() + b"\0"
            + counter.to_bytes(8, "big"))


def session_tag(g: Grammar, key: LinkKey, counter: int, lvus: Sequence[int]) -> list[int]:
    """The tag digits of a session carrying message symbols ``lvus`` under ``counter``."""
    spec = link_spec(g)
    body = _context(g, key, counter) + ",".join(str(int(k)) for k in lvus).encode()
    return _mac_digits(key, _SESSION, body, spec.digit_base, spec.tag_digits)


def answer_tag(g: Grammar, key: LinkKey, counter: int, kind: str) -> list[int]:
    spec = link_spec(g)
    body = _context(g, key, counter) + kind.encode()
    return _mac_digits(key, _ANSWER, body, spec.digit_base, spec.ack_tag_digits)


def counter_digits(spec: LinkSpec, counter: int) -> list[int]:
    return _digits(counter % spec.window, spec.digit_base, spec.counter_digits)


def to_lvus(digits: Sequence[int]) -> list[int]:
    return [d + 1 for d in digits]


def from_lvus(spec: LinkSpec, lvus: Sequence[int]) -> list[int] | None:
    """Digits of LVU symbols, or None when one is not a digit (0 or above the base)."""
    digits = [k - 1 for k in lvus]
    if any(d < 0 or d >= spec.digit_base for d in digits):
        return None
    return digits


def session_frame(g: Grammar, key: LinkKey, counter: int, lvus: Sequence[int]) -> list[int]:
    """The LVU symbols of an authenticated session: header, then the message symbols."""
    spec = link_spec(g)
    tag = session_tag(g, key, counter, lvus)
    return to_lvus(counter_digits(spec, counter)) + to_lvus(tag) + [int(k) for k in lvus]


def answer_frame(g: Grammar, key: LinkKey, counter: int, kind: str) -> list[int]:
    """The LVU symbols of an ACK or NACK for ``counter``."""
    spec = link_spec(g)
    head = spec.ack if kind == ACK else spec.nack
    return [head] + to_lvus(counter_digits(spec, counter)) + to_lvus(answer_tag(g, key, counter,
                                                                                 kind))


def residue(spec: LinkSpec, digits: Sequence[int]) -> int:
    value = 0
    for d in digits:
        value = value * spec.digit_base + d
    return value


def reconstruct(spec: LinkSpec, last: int, r: int) -> int:
    """The full counter whose low digits are ``r``, nearest above the receiver's ``last``:
    the one in ``[last - W/2 + 1, last + W/2]`` (W = the window). Recent replays therefore
    land at or below ``last`` (``replayed``); a sender may run at most W/2 sessions ahead of
    the last one the receiver accepted."""
    w = spec.window
    low = last - w // 2 + 1
    c = low + ((r - low) % w)
    return c


@dataclass(frozen=True)
class AnswerFrame:
    kind: str  # ack | nack
    residue: int
    tag: tuple[int, ...]


def read_answer(spec: LinkSpec, lvus: Sequence[int]) -> AnswerFrame | None:
    """An answer session's symbols as a frame, or None if they are not one."""
    n = 1 + spec.counter_digits + spec.ack_tag_digits
    if len(lvus) != n or lvus[0] not in (spec.ack, spec.nack):
        return None
    digits = from_lvus(spec, lvus[1:])
    if digits is None:
        return None
    kind = ACK if lvus[0] == spec.ack else NACK
    cd = spec.counter_digits
    return AnswerFrame(kind, residue(spec, digits[:cd]), tuple(digits[cd:]))


class SessionCollector:
    """LVU events -> the symbol lists of whole sessions (TC ... TC). A session broken by a
    gap or a lost sender is dropped: nothing in it can be trusted to be complete."""

    def __init__(self) -> None:
        self._open = False
        self._broken = False
        self._lvus: list[int] = []

    def feed(self, ev: LVUEvent) -> list[list[int]]:
        if isinstance(ev, Toggle):
            if not self._open:
                self._open, self._broken, self._lvus = True, False, []
                return []
            self._open = False
            return [] if self._broken else [self._lvus]
        if isinstance(ev, Symbol) and self._open:
            self._lvus.append(ev.lvu)
        elif isinstance(ev, Gap):
            self._broken = True
        elif isinstance(ev, SignalLost):
            self._open = False
        return []
