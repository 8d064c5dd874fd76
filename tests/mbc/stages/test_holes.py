"""Holes and pauses inside a staged session.

A hole in the video (frames the caller lost): the damaged session is a Gap (never a wrong
symbol), it still ends on its own closing cross, and the next session is read whole (once, it
swallowed the next copy: the tool point, integrated motion, was off by what the tool did in
the hole, so the closing cross was never where the reader looked).

A session released long before its end (the sender stopped mid-message): its closing cross
opens no session (once it opened one that ended lost, or read the next copy under the wrong
cross)."""

from __future__ import annotations

import pytest
from vbc_mbc.stages.pipeline import StagedDecoder

from vbc_core.grammar.parser import ParseError, Parser, SessionEnded, SessionStarted
from vbc_core.lvu import Gap, SignalLost, Symbol, Toggle


def _two_copies(clip, hole: range):
    """The clip twice in a row (one stream, frame numbers and times going on), without the
    first copy's frames ``hole``."""
    n = len(clip.frames)
    dt = 1.0 / clip.truth.fps
    for k in range(2):
        for i, _, f in clip.frames:
            if k == 0 and i in hole:
                continue
            yield k * n + i, (k * n + i) * dt, f


def _sessions(events):
    """The events split at each opening Toggle (what came before the first is dropped)."""
    out: list[list] = []
    for e in events:
        if isinstance(e, Toggle) and e.info.get("opens"):
            out.append([])
        if out:
            out[-1].append(e)
    return out


def _decode(clip, hole: range):
    dec = StagedDecoder()
    events = []
    for i, t, f in _two_copies(clip, hole):
        events.extend(dec.process(f, t, i))
    return dec, events + dec.finish()


def _hole(clip, where: str) -> range:
    if where == "symbol":  # half a second of the first arc
        seg = clip.segments("symbol")[0]
        return range(seg["frame_start"] + 4, seg["frame_start"] + 19)
    # most of the closing cross's first two strokes: the tool is next seen at its left tip
    down, left = clip.segments("tc_close")[:2]
    return range(down["frame_start"] + 2, left["frame_end"] - 1)


@pytest.mark.parametrize("where", ["symbol", "tc_close"])
def test_a_hole_in_a_session_is_a_gap_and_its_closing_cross_still_ends_it(session_clip,
                                                                           where):
    """Half a second lost in the first arc, or in the closing cross: the first copy reads
    no wrong symbol, is refused with a Gap when symbols were lost, and closes on its own
    cross; the second copy opens its own session and is read whole."""
    hole = _hole(session_clip, where)
    dec, events = _decode(session_clip, hole)
    truth = session_clip.truth.lvus
    assert not [e for e in events if isinstance(e, SignalLost)]
    first, second = _sessions(events)
    close = first[-1]
    assert isinstance(close, Toggle) and close.info.get("closes")
    assert close.info.get("position_lost") is True
    # the first copy's own closing cross, not the second copy's opening one
    closing = session_clip.segments("tc_close")
    assert closing[-1]["frame_start"] <= close.frame <= closing[-1]["frame_end"] + 2
    read = [e.lvu for e in first if isinstance(e, Symbol)]
    assert read == truth[:len(read)]
    if where == "symbol":
        assert read == [] and [e for e in first if isinstance(e, Gap)]
        gap = next(e for e in first if isinstance(e, Gap))
        assert "position is lost" in gap.reason and gap.frame_end >= hole[-1]
    else:
        assert read == truth and not [e for e in first if isinstance(e, Gap)]
    assert [e.lvu for e in second if isinstance(e, Symbol)] == truth
    assert not [e for e in second if isinstance(e, Gap)]
    assert isinstance(second[-1], Toggle) and second[-1].info.get("closes")
    assert "position_lost" not in second[-1].info
    assert dec.sessions_opened == 2 and not dec.locked


def test_the_parser_refuses_the_damaged_copy_and_reads_the_next(session_clip,
                                                                default_grammar):
    """Through the grammar parser, as ``vbc decode`` runs it: the damaged copy is one
    ``symbols_missing`` error, never a message, and its session ends on its own cross;
    the next copy's session is its own (its two symbols are no whole message of the
    grammar: ``incomplete``, at its end)."""
    _, events = _decode(session_clip, _hole(session_clip, "symbol"))
    parser = Parser(default_grammar, channel="mbc")
    out = [p for e in events for p in parser.feed(e)]
    started = [p for p in out if isinstance(p, SessionStarted)]
    ended = [p for p in out if isinstance(p, SessionEnded)]
    assert len(started) == len(ended) == 2
    n = len(session_clip.frames)
    errors = [(e.kind, e.frame is not None and e.frame >= n) for e in out
              if isinstance(e, ParseError)]
    assert errors == [("symbols_missing", False), ("incomplete", True)]
    assert ended[0].frame is not None and ended[0].frame < n <= started[1].frame
    assert not [p for p in out if type(p).__name__ == "MessageDecoded"]


def _frozen(clip, at: int, seconds: float, copies: int):
    """The clip ``copies`` times in a row, the first copy's frame ``at`` shown for
    ``seconds`` more (the sender stops mid-arc, then goes on): one stream."""
    dt = 1.0 / clip.truth.fps
    extra = int(round(seconds / dt))
    k = 0
    for c in range(copies):
        for i, _, f in clip.frames:
            for _ in range(1 + (extra if c == 0 and i == at else 0)):
                yield k, k * dt, f
                k += 1


@pytest.mark.parametrize("copies", [1, 2])
def test_a_session_released_long_before_its_closing_cross_opens_none_there(session_clip,
                                                                           copies):
    """The sender stops for 2.5 s in its first arc: the session is released (lost). Its
    closing cross, drawn later, looks like an opening one, but no lead-in follows it: no
    session opens there (once one did, ending lost). When the next copy follows, its own
    opening cross opens the next session, which reads it whole."""
    at = session_clip.segments("symbol")[0]["frame_start"] + 5
    dec = StagedDecoder()
    events = []
    frames = list(_frozen(session_clip, at, 2.5, copies))
    for i, t, f in frames:
        events.extend(dec.process(f, t, i))
    events += dec.finish()
    opens = [e for e in events if isinstance(e, Toggle) and e.info.get("opens")]
    lost = [e for e in events if isinstance(e, SignalLost)]
    assert len(lost) == 1 and "no motion" in lost[0].reason
    assert len(opens) == copies
    if copies == 2:
        # at the second copy's own opening cross, not at the first copy's closing one
        start = len(frames) - len(session_clip.frames)
        cross_end = start + session_clip.segments("tc_open")[-1]["frame_end"]
        assert cross_end - 2 <= opens[1].frame <= cross_end + 2
        assert opens[1].info["d_source"] == "later cross"
        second = _sessions(events)[1]
        assert [e.lvu for e in second if isinstance(e, Symbol)] == session_clip.truth.lvus
        assert isinstance(second[-1], Toggle) and second[-1].info.get("closes")
