"""The link layer's frame: keys, MAC tags as digit symbols, counters, answer sessions.

Pure code (no I/O). An authenticated session on the wire is

    TC  counter digits  tag digits  message symbols ...  TC

and the receiver's answer (on its own actuator) is

    TC  kind  counter digits  answer-tag digits  TC

Every counter digit ``d`` (0 <= d < ``LinkSpec.digit_base``) is sent as ``d + 1`` LVU; the
tag is sent in the lightest code (:mod:`.code`: ``tag_bits`` bits as ``tag_symbols`` symbols
of the smallest LVU sums); the grammar's ``[link]`` table
(:class:`~vbc_core.grammar.model.LinkSpec`) fixes the base and the lengths. The tag is
HMAC-SHA256 under the pair's shared key over a domain label, the grammar's name, the sender
id, the *full* counter (8 bytes; only its low digits are sent) and the session's message
symbols, truncated to its ``tag_bits`` lowest bits: a guess is right with probability
``2 ** -tag_bits`` per attempt (2^-20 by default). The key never appears in a ``repr``, a log
line or an event.
"""

from __future__ import annotations

import hashlib
import hmac
from collections.abc import Sequence
from dataclasses import dataclass, field

from ..grammar.model import Grammar, LinkSpec
from ..lvu import Gap, LVUEvent, SignalLost, Symbol, Toggle
from .code import LightestCode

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


def tag_code(spec: LinkSpec) -> LightestCode:
    """The code a session's tag is sent in."""
    return LightestCode(spec.tag_bits, spec.tag_symbols)


def answer_code(spec: LinkSpec) -> LightestCode:
    return LightestCode(spec.ack_tag_bits, spec.ack_tag_symbols)


def _mac_symbols(key: LinkKey, label: bytes, body: bytes, code: LightestCode) -> list[int]:
    digest = hmac.digest(key.secret, label + body, hashlib.sha256)
    return code.encode(int.from_bytes(digest, "big") % code.size)


def _context(g: Grammar, key: LinkKey, counter: int) -> bytes:
    if counter < 0 or counter >= 2 ** 64:
        raise LinkError(f"counter {counter} is outside 0..2^64-1")
    return (g.name.encode() + b"\0" + key.sender.encode() + b"\0"
            + counter.to_bytes(8, "big"))


def session_tag(g: Grammar, key: LinkKey, counter: int, lvus: Sequence[int]) -> list[int]:
    """The tag symbols (LVU) of a session carrying message symbols ``lvus`` under ``counter``."""
    spec = link_spec(g)
    body = _context(g, key, counter) + ",".join(str(int(k)) for k in lvus).encode()
    return _mac_symbols(key, _SESSION, body, tag_code(spec))


def answer_tag(g: Grammar, key: LinkKey, counter: int, kind: str) -> list[int]:
    """The tag symbols (LVU) of an ACK or NACK for ``counter``."""
    spec = link_spec(g)
    body = _context(g, key, counter) + kind.encode()
    return _mac_symbols(key, _ANSWER, body, answer_code(spec))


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
    return to_lvus(counter_digits(spec, counter)) + tag + [int(k) for k in lvus]


def split_frame(spec: LinkSpec, framed: Sequence[int]) -> tuple[list[int], list[int]]:
    """An authenticated session's symbols as (the link header, the message symbols): what a
    sender with a parallel channel shows on each (:mod:`.split`)."""
    return [int(k) for k in framed[:spec.header_len]], [int(k) for k in framed[spec.header_len:]]


def answer_frame(g: Grammar, key: LinkKey, counter: int, kind: str) -> list[int]:
    """The LVU symbols of an ACK or NACK for ``counter``."""
    spec = link_spec(g)
    head = spec.ack if kind == ACK else spec.nack
    return [head] + to_lvus(counter_digits(spec, counter)) + answer_tag(g, key, counter, kind)


def longest_answer(spec: LinkSpec) -> list[int]:
    """The LVU symbols of the longest answer there can be (what a sender's wait must cover)."""
    return ([max(spec.ack, spec.nack)] + [spec.digit_base] * spec.counter_digits
            + answer_code(spec).encode(answer_code(spec).size - 1))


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
    tag: tuple[int, ...]  # the tag's symbols (LVU), a word of ``answer_code``


def read_answer(spec: LinkSpec, lvus: Sequence[int]) -> AnswerFrame | None:
    """An answer session's symbols as a frame, or None if they are not one."""
    cd = spec.counter_digits
    if len(lvus) != spec.answer_len or lvus[0] not in (spec.ack, spec.nack):
        return None
    digits = from_lvus(spec, lvus[1:1 + cd])
    tag = tuple(int(k) for k in lvus[1 + cd:])
    if digits is None or answer_code(spec).decode(tag) is None:
        return None
    kind = ACK if lvus[0] == spec.ack else NACK
    return AnswerFrame(kind, residue(spec, digits), tag)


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
