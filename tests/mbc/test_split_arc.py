"""An arc cut in two by an occluder (the legacy MBC decoder): the sender reverses at every
symbol, so two strokes running the same way round the circle are one arc, joined, or a Gap,
never two symbols; and a 1 read well short of 1 waits for the next stroke's verdict.

Found by session 30's validation run: a passer-by cut a 2 into pieces read 0.586 and 1.496,
and the first piece, a 1 the parser never doubts, completed a message whose check symbol
matched by chance. The strokes here go through the decoder's stroke entry (as the other
legacy stroke tests do); ``docs/reliability.md`` names the rendered dev clip.
"""

from __future__ import annotations

import numpy as np
import pytest
from vbc_mbc.config import MBCDecoderConfig
from vbc_mbc.decoder import MBCDecoder
from vbc_mbc.shifts import Stroke

from vbc_core.lvu import Symbol

D = 12.0  # the cross's stroke (px): circle radius 36 px, one LVU 18 px
FLOW_ONLY = MBCDecoderConfig(duration_weight=0.0)  # the strokes' times are the test's


def locked(config: MBCDecoderConfig = FLOW_ONLY) -> tuple[MBCDecoder, object]:
    dec = MBCDecoder(config)
    dec._shape = (480, 640)
    lock = dec._make_lock(1, np.array([320.0, 240.0]), D, 4.0)
    lock.phase = "symbols"
    lock.rate = 10.0 / 30.0  # 10 frames per LVU, the protocol's cruise
    dec._lock = lock
    return dec, lock


def arc(lock: object, a0: float, lvu: float, f: int, frames: int = 12) -> Stroke:
    """An arc on the session's circle from angle ``a0`` (rad), ``lvu`` long (signed: the
    way round), starting at frame ``f``."""
    r = lock.radius
    a = np.linspace(a0, a0 + lvu * lock.unit / r, frames + 1)
    pts = r * np.stack([np.cos(a), np.sin(a)], axis=1)
    d = pts[-1] - pts[0]
    rho = float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
    return Stroke(frame_start=f, frame_end=f + frames - 1, t_start=f / 30,
                  t_end=(f + frames - 1) / 30, rho=rho, dx=float(d[0]), dy=float(d[1]),
                  points=pts)


def end_angle(lock: object, s: Stroke) -> float:
    return float(np.arctan2(s.points[-1, 1], s.points[-1, 0]))


def feed(dec: MBCDecoder, strokes: list[Stroke]) -> list:
    events: list = []
    for s in strokes:
        dec._on_stroke(s, events)
    return events


def kinds(events: list) -> list:
    return [e.lvu if isinstance(e, Symbol) else type(e).__name__ for e in events]


def test_two_arcs_the_same_way_round_after_a_long_pause_are_a_gap_not_two_symbols() -> None:
    dec, lock = locked()
    first = arc(lock, 0.0, 1.0, 0)
    # Resumes the same way round 0.6 s later (a reversal may have happened unseen).
    second = arc(lock, end_angle(lock, first), 1.0, 30)
    events = feed(dec, [first, second])
    assert kinds(events) == [1, "Gap"]
    assert "same way round" in events[-1].reason
    # The next arc must reverse from the second: it is a symbol again.
    third = arc(lock, end_angle(lock, second), -2.0, 46, frames=22)
    assert kinds(feed(dec, [third])) == [2]


def test_a_short_piece_and_its_rest_the_same_way_round_are_one_symbol() -> None:
    dec, lock = locked()
    before = arc(lock, 1.3, -1.0, 0)  # the symbol before: the other way round
    piece = arc(lock, end_angle(lock, before), 0.7, 14, 7)
    events = feed(dec, [before, piece])
    assert kinds(events) == [1]  # a 1 read 0.7 waits: it may be a piece
    # The occluder hid 4 frames (~0.4 LVU at the sender's pace), then the arc goes on.
    rest = arc(lock, end_angle(lock, piece) + 0.4 * lock.unit / lock.radius, 0.9, 24, 10)
    events += feed(dec, [rest])
    assert kinds(events) == [1, 2]
    assert events[-1].frame_start == piece.frame_start


def test_a_piece_and_a_stroke_that_starts_elsewhere_are_a_gap() -> None:
    dec, lock = locked()
    feed(dec, [arc(lock, 1.3, -1.0, 0)])
    piece = arc(lock, 1.3 - lock.unit / lock.radius, 0.7, 14, 7)
    # Same way round, soon after, but 2 LVU further on: motion nobody saw.
    far = arc(lock, end_angle(lock, piece) + 2.0 * lock.unit / lock.radius, 1.0, 24, 10)
    events = feed(dec, [piece, far])
    assert kinds(events) == ["Gap"]
    assert events[0].frame_start == piece.frame_start and events[0].frame_end == far.frame_end


@pytest.mark.parametrize("intruded, back_at, want", [
    (False, 36, [1, 1, 1]),  # nothing hid it: a 1 read short
    (True, 24, [1, 1, 1]),  # a passer-by, but the next arc came at once: no room for more
    (True, 36, [1, "Gap", 1]),  # 0.5 s unseen after it: it may have been a 2
])
def test_a_short_one_then_a_reversal_is_a_symbol_unless_its_rest_may_have_been_hidden(
        intruded: bool, back_at: int, want: list) -> None:
    dec, lock = locked()
    before = arc(lock, 1.3, -1.0, 0)
    piece = arc(lock, end_angle(lock, before), 0.7, 14, 7)
    back = arc(lock, end_angle(lock, piece), -1.0, back_at)
    events = feed(dec, [before])
    if intruded:  # a passer-by's flow was left out of the window during the piece
        lock.intruded_index = piece.frame_start + 2
    events += feed(dec, [piece, back])
    assert kinds(events) == want


def test_the_rules_can_be_switched_off() -> None:
    dec, lock = locked(MBCDecoderConfig(duration_weight=0.0, piece_doubt_lvu=0.0))
    before = arc(lock, 1.3, -1.0, 0)
    piece = arc(lock, end_angle(lock, before), 0.7, 14, 7)
    assert kinds(feed(dec, [before, piece])) == [1, 1]  # not held: read at once


def arc_into_lead_out(lock: object, a0: float, lvu: float, f: int, frames: int = 14,
                      lead: int = 10) -> Stroke:
    """One stroke: an arc from angle ``a0``, ``lvu`` long, that runs with no stop into the
    lead-out, a straight line to the closing cross's top tip."""
    r = lock.radius
    a = np.linspace(a0, a0 + lvu * lock.unit / r, frames + 1)
    pts = r * np.stack([np.cos(a), np.sin(a)], axis=1)
    tip = np.array([0.0, -lock.d])
    pts = np.vstack([pts, pts[-1] + (tip - pts[-1]) * np.linspace(0, 1, lead + 1)[1:, None]])
    d = pts[-1] - pts[0]
    n = len(pts) - 1
    return Stroke(frame_start=f, frame_end=f + n - 1, t_start=f / 30, t_end=(f + n - 1) / 30,
                  rho=float(np.sum(np.hypot(*np.diff(pts, axis=0).T))), dx=float(d[0]),
                  dy=float(d[1]), points=pts)


def test_a_piece_of_the_last_arc_joins_the_rest_that_ran_into_the_lead_out() -> None:
    # Session 30's wrong message: the last arc, a 2, was cut by a passer-by; its first piece
    # (read 0.6) was flushed as a sure 1 when the lead-out came, before the rest of the arc
    # was split off the lead-out, and completed a message whose check matched by chance.
    dec, lock = locked()
    before = arc(lock, 1.3, -1.0, 0)
    piece = arc(lock, end_angle(lock, before), 0.6, 14, 6)
    events = feed(dec, [before, piece])
    assert kinds(events) == [1]  # the piece waits
    lock.intruded_index = piece.frame_start + 2
    rest = arc_into_lead_out(lock, end_angle(lock, piece) + 0.13 * lock.unit / lock.radius,
                             1.3, 24)
    events += feed(dec, [rest])
    assert kinds(events) == [1, 2]  # never [1, 1, ...]
    assert events[-1].frame_start == piece.frame_start
    assert lock.phase == "closing"
