"""Parse events as JSON lines (machine output) and as human-readable lines."""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, TextIO

from .grammar.parser import (
    MessageDecoded,
    ParseError,
    ParseEvent,
    SessionEnded,
    SessionStarted,
    SymbolRead,
)
from .link.receiver import Accepted, Answer, StateChanged


@dataclass(frozen=True)
class FramesLost:
    """Frames of the stream that could not be read (damage in a file) and were skipped:
    ``count`` frames, ``frame_start``..``frame_end``, ``t_start``..``t_end`` seconds. The
    decoding goes on after them; a session open across them is read as having a gap."""

    count: int
    frame_start: int
    frame_end: int
    t_start: float
    t_end: float
    reason: str = "unreadable frames skipped"


def _clean(value: Any) -> Any:
    if isinstance(value, float):
        return round(value, 4)
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if hasattr(value, "item"):  # numpy scalars
        return _clean(value.item())
    return value


#: The parse events that name the sender they came from (``sender``, when a decoder tells
#: several apart; the link layer's ``StateChanged.sender`` is a key's, not this).
SENDER_EVENTS = (SessionStarted, SymbolRead, MessageDecoded, ParseError, SessionEnded)


def event_to_json(ev: ParseEvent | FramesLost) -> dict[str, Any]:
    """One JSON object per event: always ``event``, ``frame``, ``t`` and ``channel``, and
    ``sender`` when the decoder told several senders apart."""
    if isinstance(ev, FramesLost):
        out = {"event": "frames_lost", "frame": ev.frame_end, "t": ev.t_end, "channel": "",
               "count": ev.count, "frame_start": ev.frame_start, "t_start": ev.t_start,
               "reason": ev.reason}
    elif isinstance(ev, SessionStarted):
        out = {"event": "session_start", "frame": ev.frame, "t": ev.t, "channel": ev.channel}
        if ev.info:
            out["info"] = ev.info
    elif isinstance(ev, SymbolRead):
        s = ev.symbol
        out = {"event": "symbol", "frame": s.frame_end, "t": s.t_end, "channel": ev.channel
               if hasattr(ev, "channel") else s.channel, "position": ev.position,
               "group": ev.group, "meaning": ev.meaning, "lvu": ev.lvu, "raw": s.raw,
               "confidence": s.confidence, "frame_start": s.frame_start, "t_start": s.t_start}
        out["channel"] = s.channel
    elif isinstance(ev, MessageDecoded):
        out = {"event": "message", "frame": ev.frame_end, "t": ev.t_end, "channel": ev.channel,
               "text": ev.text, "sentence": ev.sentence, "lvu": list(ev.lvus),
               "position": ev.position, "frame_start": ev.frame_start, "t_start": ev.t_start,
               "confidence": ev.confidence}
        if ev.corrections:
            fixes = [{"position": c.position, "measured": c.measured, "corrected": c.corrected}
                     for c in ev.corrections]
            out["corrections"] = fixes
            out["correction"] = fixes[0]  # the first, as before several were allowed
    elif isinstance(ev, ParseError):
        out = {"event": "error", "frame": ev.frame, "t": ev.t, "channel": ev.channel,
               "kind": ev.kind, "reason": ev.reason, "position": ev.position,
               "expected": ev.expected, "lvu": ev.lvu}
    elif isinstance(ev, SessionEnded):
        out = {"event": "session_end", "frame": ev.frame, "t": ev.t, "channel": ev.channel,
               "messages": ev.messages, "clean": ev.clean}
    elif isinstance(ev, Accepted):
        out = {"event": "authenticated", "frame": None, "t": ev.t, "channel": ev.channel,
               "counter": ev.counter, "messages": ev.messages}
    elif isinstance(ev, Answer):
        out = {"event": "answer", "frame": None, "t": ev.t, "channel": ev.channel,
               "kind": ev.kind, "counter": ev.counter, "lvu": list(ev.lvus)}
    else:  # pragma: no cover - all events handled above
        raise TypeError(f"unknown event {ev!r}")
    if getattr(ev, "sender", "") and isinstance(ev, SENDER_EVENTS):
        out["sender"] = ev.sender
    return _clean(out)


def event_to_text(ev: ParseEvent | FramesLost, senders: bool = False) -> str | None:
    """A line for people; symbols are left out (use --json or --verbose for them).

    ``senders``: name the sender after the channel (``[CHANNEL s2 t=...]``), as when more than
    one was seen."""
    line = _text(ev)
    sender = getattr(ev, "sender", "")
    if senders and sender and line and line.startswith("[") and isinstance(ev, SENDER_EVENTS):
        channel, _, rest = line[1:].partition(" ")
        line = f"[{channel} {sender} {rest}"
    return line


def _text(ev: ParseEvent | FramesLost) -> str | None:
    where = ""
    if isinstance(ev, FramesLost):
        return (f"[- t={ev.t_start:.2f}-{ev.t_end:.2f}s frames={ev.frame_start}-{ev.frame_end}]"
                f" {ev.count} frame(s) lost: {ev.reason}")
    if isinstance(ev, SessionStarted):
        where = f"[{ev.channel or '-'} t={ev.t:.2f}s frame={ev.frame}]"
        return f"{where} session started"
    if isinstance(ev, MessageDecoded):
        where = f"[{ev.channel or '-'} t={ev.t_end:.2f}s frame={ev.frame_end}]"
        fix = ""
        if ev.corrections:
            what = ", ".join(f"{c.position}: {c.measured} -> {c.corrected}"
                             for c in ev.corrections)
            noun = "symbol" if len(ev.corrections) == 1 else "symbols"
            fix = f"  (corrected {noun} {what} LVU)"
        return f"{where} message: {ev.text}\n    {ev.sentence}{fix}"
    if isinstance(ev, ParseError):
        where = f"[{ev.channel or '-'} t={ev.t:.2f}s frame={ev.frame}]"
        got = f", received {ev.lvu} LVU" if ev.lvu is not None else ""
        exp = f", expected {ev.expected}" if ev.expected else ""
        pos = f" at symbol {ev.position}" if ev.position is not None else ""
        return f"{where} error ({ev.kind}){pos}: {ev.reason}{exp}{got}"
    if isinstance(ev, SessionEnded):
        where = f"[{ev.channel or '-'} t={ev.t:.2f}s frame={ev.frame}]"
        state = "cleanly" if ev.clean else "with errors"
        return f"{where} session ended {state} ({ev.messages} message(s))"
    if isinstance(ev, SymbolRead):
        s = ev.symbol
        return (f"    symbol {ev.position}: {ev.lvu} LVU ({s.raw:.2f} measured, "
                f"confidence {s.confidence:.2f}) = {ev.group} {ev.meaning}")
    if isinstance(ev, Accepted):
        return (f"[{ev.channel or '-'} t={ev.t:.2f}s] authenticated: counter {ev.counter}, "
                f"{ev.messages} message(s)")
    if isinstance(ev, Answer):
        return (f"[{ev.channel or '-'} t={ev.t:.2f}s] answer {ev.kind.upper()} for counter "
                f"{ev.counter}: {','.join(map(str, ev.lvus))}")
    return None


class EventWriter:
    """Writes parse events as JSON lines or text, flushing each line (for live use)."""

    def __init__(self, stream: TextIO, as_json: bool, verbose: bool = False):
        self.stream = stream
        self.as_json = as_json
        self.verbose = verbose
        #: Senders seen so far: once there are two, text lines name theirs.
        self.senders: set[str] = set()

    def write(self, ev: ParseEvent | FramesLost) -> None:
        if isinstance(ev, StateChanged):  # for the caller to persist, not to show
            return
        if getattr(ev, "sender", "") and isinstance(ev, SENDER_EVENTS):
            self.senders.add(ev.sender)
        if self.as_json:
            self.stream.write(json.dumps(event_to_json(ev)) + "\n")
        else:
            if isinstance(ev, SymbolRead) and not self.verbose:
                return
            line = event_to_text(ev, senders=len(self.senders) > 1)
            if line:
                self.stream.write(line + "\n")
        self.stream.flush()
