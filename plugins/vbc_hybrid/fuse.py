"""Cross-checking two channels that carry the same session (the redundant hybrid mode).

Each channel's session (opening Toggle, symbols and gaps, closing Toggle or SignalLost) is
collected; when both have ended and overlap in time they are compared symbol by symbol. The
fused session is emitted on channel ``"hybrid"``, and it only says what the channels agree
on: a symbol both read alike is kept; where they differ, the reading of the channel that is
sure of it (``confidence >= trust``) is kept only if the other channel was not (a doubtful
reading does not vote against a sure one); where both were sure, or neither, the fused
session reports the disagreement as a :class:`~vbc_core.lvu.Gap` there, so the parser refuses
that message instead of guessing one. Every disagreement is in the fused session's Toggles'
``info["cross_check"]`` (the opening one's reaches ``vbc decode --json`` as ``session_start``).
A channel's :class:`~vbc_core.lvu.Gap` (symbols it may have missed) stays in the fused session
unless the other channel read the same number of symbols without one.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from vbc_core.lvu import Gap, LVUEvent, SignalLost, Symbol, Toggle

log = logging.getLogger(__name__)

CHANNELS = ("mbc", "lbc")
FUSED = "hybrid"
FUSE_MODES = ("auto", "redundant", "independent")


class FuseError(ValueError):
    """Bad fusion parameters (unknown mode, negative wait)."""


@dataclass
class _Session:
    channel: str
    t_open: float
    frame_open: int | None
    symbols: list[Symbol] = field(default_factory=list)
    t_end: float | None = None
    frame_end: int | None = None
    lost: str | None = None
    #: Where this channel may have missed symbols (``Gap`` events, in time order).
    gaps: list[Gap] = field(default_factory=list)


def _on_channel(g: Gap) -> Gap:
    return replace(g, channel=FUSED)


def fuse_symbols(a: Symbol, b: Symbol, trust: float = 0.5) -> tuple[Symbol | None, dict | None]:
    """One symbol seen on two channels: the fused reading (None when the channels disagree
    and it cannot be told which is right), and the disagreement (None when they agree).

    A disagreement is settled only when one channel is sure of its reading (``confidence >=
    trust``) and the other is not: the doubtful reading abstains. Two sure readings that
    differ, or two doubtful ones, leave the symbol unread: the fused channel must not turn a
    conflict into a message (issue 29: the light channel's doubtful 1 against the motion
    channel's 2).
    """
    if a.lvu == b.lvu:
        conf = 1.0 - (1.0 - a.confidence) * (1.0 - b.confidence)
        best = a if a.confidence >= b.confidence else b
        return _on_fused(best, a.lvu, conf, a, b), None
    sure = [s for s in (a, b) if s.confidence >= trust]
    report: dict[str, Any] = {a.channel: a.lvu, b.channel: b.lvu, "chosen": None,
                              "confidence": {a.channel: a.confidence, b.channel: b.confidence}}
    if len(sure) != 1:
        return None, report
    src = sure[0]
    other = b if src is a else a
    report["chosen"] = src.lvu
    # as sure as the sure channel, and no surer than the other channel's doubt
    conf = min(src.confidence, 1.0 - other.confidence)
    return _on_fused(src, src.lvu, conf, a, b), report


def _on_fused(src: Symbol, lvu: int, conf: float, a: Symbol, b: Symbol) -> Symbol:
    return Symbol(lvu=lvu, raw=src.raw, confidence=round(min(max(conf, 0.0), 1.0), 4),
                  t_start=min(a.t_start, b.t_start), t_end=max(a.t_end, b.t_end),
                  frame_start=src.frame_start, frame_end=src.frame_end, channel=FUSED)


class Fuser:
    """Watches both channels' events; emits the fused session on channel ``"hybrid"``.

    ``mode``: ``"redundant"`` always fuses (a channel that saw nothing within ``wait_s`` of
    the other's end is reported missing and the other is taken alone); ``"auto"`` fuses only
    sessions that overlap, have the same length and disagree on at most a quarter of their
    symbols (two different messages do not), and passes a lone session on as redundant does
    (one channel read it and the other stayed silent: a light channel's session beside an
    arm the motion channel never saw move, issue 29); ``"independent"`` never fuses.
    """

    def __init__(self, mode: str = "auto", wait_s: float = 10.0, trust: float = 0.5) -> None:
        if mode not in FUSE_MODES:
            raise FuseError(f"unknown hybrid mode {mode!r} (known: {', '.join(FUSE_MODES)})")
        if wait_s < 0:
            raise FuseError(f"wait_s must be >= 0, got {wait_s}")
        if not 0.0 < trust <= 1.0:
            raise FuseError(f"trust must be in (0, 1], got {trust}")
        #: a channel's reading with at least this confidence is sure (see fuse_symbols)
        self.mode, self.wait_s, self.trust = mode, float(wait_s), float(trust)
        self._open: dict[str, _Session | None] = dict.fromkeys(CHANNELS)
        self._done: dict[str, list[_Session]] = {c: [] for c in CHANNELS}
        #: Every cross-check made (for reports and benchmarks).
        self.checks: list[dict[str, Any]] = []

    def feed(self, ev: LVUEvent, t: float) -> list[LVUEvent]:
        """Consume one channel event (at stream time ``t``); returns fused events."""
        ch = ev.channel
        if self.mode == "independent" or ch not in CHANNELS:
            return []
        cur = self._open[ch]
        if isinstance(ev, Toggle):
            if cur is None:
                self._open[ch] = _Session(ch, ev.t, ev.frame)
            else:
                cur.t_end, cur.frame_end = ev.t, ev.frame
                self._done[ch].append(cur)
                self._open[ch] = None
        elif isinstance(ev, Symbol) and cur is not None:
            cur.symbols.append(ev)
        elif isinstance(ev, Gap) and cur is not None:
            cur.gaps.append(ev)
        elif isinstance(ev, SignalLost) and cur is not None:
            cur.t_end, cur.frame_end, cur.lost = ev.t, ev.frame, ev.reason
            self._done[ch].append(cur)
            self._open[ch] = None
        return self.poll(t)

    def poll(self, t: float, final: bool = False) -> list[LVUEvent]:
        """Fuse what can be fused by stream time ``t`` (``final``: the stream ended)."""
        out: list[LVUEvent] = []
        if self.mode == "independent":
            return out
        m, li = self._done["mbc"], self._done["lbc"]
        while m and li:
            a, b = m[0], li[0]
            if a.t_end is not None and a.t_end < b.t_open:  # no overlap: a is alone
                out += self._alone(m.pop(0), "lbc")
            elif b.t_end is not None and b.t_end < a.t_open:
                out += self._alone(li.pop(0), "mbc")
            else:
                out += self._pair(m.pop(0), li.pop(0))
        for ch, other in (("mbc", "lbc"), ("lbc", "mbc")):
            pending = self._done[ch]
            while pending and self._open[other] is None and (
                    final or t - float(pending[0].t_end or t) > self.wait_s):
                out += self._alone(pending.pop(0), other)
        return out

    def finish(self, t: float) -> list[LVUEvent]:
        """End of stream: sessions still open were already reported lost by their decoders."""
        return self.poll(t, final=True)

    # -- emitting --------------------------------------------------------------------------

    def _alone(self, s: _Session, missing: str) -> list[LVUEvent]:
        check = {"agree": False, "missing": missing, s.channel: [x.lvu for x in s.symbols],
                 "disagreements": [], "chosen": s.channel}
        self.checks.append(check)
        if s.lost:
            # nothing confirms it and it did not even close: its own channel already reported
            # the loss, so the fused channel stays quiet rather than repeat a broken session
            log.info("hybrid: dropped a lost %s session with no %s session beside it",
                     s.channel, missing)
            return []
        log.warning("hybrid: the %s channel saw no session next to the %s one", missing,
                    s.channel)
        symbols = [Symbol(lvu=x.lvu, raw=x.raw, confidence=x.confidence, t_start=x.t_start,
                          t_end=x.t_end, frame_start=x.frame_start, frame_end=x.frame_end,
                          channel=FUSED) for x in s.symbols]
        return self._emit(s.t_open, s.frame_open, s.t_end, s.frame_end, symbols, check, s.lost,
                          s.gaps)

    def _pair(self, a: _Session, b: _Session) -> list[LVUEvent]:
        t_open = min(a.t_open, b.t_open)
        f_open = a.frame_open if a.t_open <= b.t_open else b.frame_open
        t_end = max(float(a.t_end or 0.0), float(b.t_end or 0.0))
        f_end = a.frame_end if (a.t_end or 0.0) >= (b.t_end or 0.0) else b.frame_end
        check: dict[str, Any] = {"mbc": [x.lvu for x in a.symbols],
                                 "lbc": [x.lvu for x in b.symbols], "disagreements": []}
        conflicts: list[Gap] = []
        if len(a.symbols) == len(b.symbols):
            symbols = []
            for i, (x, y) in enumerate(zip(a.symbols, b.symbols, strict=True)):
                fused, diff = fuse_symbols(x, y, self.trust)
                if fused is not None:
                    symbols.append(fused)
                else:  # not read: reported where it is, the parser refuses its message
                    conflicts.append(Gap(
                        reason=f"the channels disagree at symbol {i}: mbc read {x.lvu} "
                               f"(confidence {x.confidence:.2f}), lbc {y.lvu} "
                               f"({y.confidence:.2f})",
                        t_start=min(x.t_start, y.t_start), t_end=max(x.t_end, y.t_end),
                        frame_start=x.frame_start, frame_end=x.frame_end, channel=FUSED))
                if diff is not None:
                    check["disagreements"].append({"position": i, **diff})
            check["agree"] = not check["disagreements"]
            check["chosen"] = "per symbol"
            # auto: at most a quarter may disagree (none in a session of under 4 symbols: two
            # different short messages, e.g. Halt and Yes, must never be fused into one)
            if self.mode == "auto" and len(check["disagreements"]) > len(symbols) // 4:
                log.info("hybrid: the channels carry different sessions; not fused")
                return []
            lost = a.lost if (a.lost and b.lost) else None
            # the same count on both: a channel's gap hid nothing the other did not read
            gaps = a.gaps + b.gaps if (a.gaps and b.gaps) else []
        else:
            # different lengths: a symbol was lost or split on one channel. Only a channel
            # that closed cleanly, without a gap, beside one that did not (lost, or with a
            # gap: it says itself it missed something) is taken; two clean sessions of
            # different lengths contradict each other and nothing is read from them.
            check["agree"] = False
            check["length_mismatch"] = True
            if self.mode == "auto":
                log.info("hybrid: sessions of different lengths; not fused")
                return []
            clean = [s for s in (a, b) if not s.lost and not s.gaps]
            if len(clean) == 1:
                best = clean[0]
                check["chosen"] = best.channel
                symbols = [Symbol(lvu=x.lvu, raw=x.raw, confidence=x.confidence * 0.5,
                                  t_start=x.t_start, t_end=x.t_end,
                                  frame_start=x.frame_start, frame_end=x.frame_end,
                                  channel=FUSED) for x in best.symbols]
                lost, gaps = best.lost, best.gaps
            else:
                check["chosen"] = None
                symbols, lost, gaps = [], (a.lost if (a.lost and b.lost) else None), []
                conflicts.append(Gap(
                    reason=f"the channels read sessions of different lengths (mbc "
                           f"{len(a.symbols)} symbols, lbc {len(b.symbols)})",
                    t_start=t_open, t_end=t_end, frame_start=f_open, frame_end=f_end,
                    channel=FUSED))
        if not check["agree"]:
            log.warning("hybrid: channels disagree: mbc %s, lbc %s", check["mbc"], check["lbc"])
        self.checks.append(check)
        return self._emit(t_open, f_open, t_end, f_end, symbols, check, lost,
                          [*gaps, *conflicts])

    def _emit(self, t_open: float, f_open: int | None, t_end: float | None,
              f_end: int | None, symbols: list[Symbol], check: dict, lost: str | None,
              gaps: Sequence[Gap] = ()) -> list[LVUEvent]:
        # the cross-check goes on the opening Toggle too: it is the one a receiver's parser
        # reports (``session_start``), and the fused session is only emitted once both ended
        events: list[LVUEvent] = [Toggle(t=t_open, frame=f_open, channel=FUSED,
                                         info={"opens": True, "cross_check": check})]
        pending = sorted(gaps, key=lambda g: g.t_start)
        for sym in symbols:
            while pending and pending[0].t_start < sym.t_start:
                events.append(_on_channel(pending.pop(0)))
            events.append(sym)
        events.extend(_on_channel(g) for g in pending)
        if lost:
            events.append(SignalLost(reason=f"both channels lost: {lost}", t=float(t_end or 0.0),
                                     frame=f_end, channel=FUSED))
        else:
            events.append(Toggle(t=float(t_end or 0.0), frame=f_end, channel=FUSED,
                                 info={"opens": False, "cross_check": check}))
        return events
