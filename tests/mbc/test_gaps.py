"""Odd strokes among the symbols: junk long enough to have carried a symbol is a gap in the
session; junk or an inward arc that the closing cross follows was the lead-out, misread."""

from __future__ import annotations

import numpy as np
import pytest
from vbc_mbc.config import MBCDecoderConfig
from vbc_mbc.decoder import MBCDecoder
from vbc_mbc.params import MotionParams
from vbc_mbc.shifts import Stroke
from vbc_mbc.toggle import CROSS_DIRECTIONS

from vbc_core.lvu import Gap, Symbol, Toggle

FPS = 30.0


def _stroke(pts: np.ndarray, t0: float) -> Stroke:
    f = int(round(t0 * FPS))
    n = len(pts)
    d = pts[-1] - pts[0]
    return Stroke(frame_start=f, frame_end=f + n - 1, t_start=t0, t_end=t0 + (n - 1) / FPS,
                  rho=float(np.sum(np.hypot(*np.diff(pts, axis=0).T))), dx=float(d[0]),
                  dy=float(d[1]), points=pts)


def _arc(r: float, a0: float, sweep: float, t0: float, seconds: float) -> Stroke:
    a = np.linspace(a0, a0 + sweep, max(2, int(round(seconds * FPS)) + 1))
    return _stroke(r * np.stack([np.cos(a), np.sin(a)], axis=1), t0)


def _outward(r: float, a: float, t0: float, seconds: float) -> Stroke:
    """Straight out from the circle to 2 R: a passer-by's flow, not the sender's."""
    k = np.linspace(1.0, 2.0, max(2, int(round(seconds * FPS)) + 1))
    return _stroke(np.stack([k * r * np.cos(a), k * r * np.sin(a)], axis=1), t0)


def _inward(r: float, t0: float, seconds: float) -> Stroke:
    """From the circle inwards along a circle of R whose centre is 0.74 R off: curved, so
    read as an arc the position drifted off, yet it ends by the cross's top tip like the
    lead-out (a misread lead-out, or a last arc bent inwards)."""
    a = np.linspace(np.radians(201.7), np.radians(302.7), max(2, int(round(seconds * FPS)) + 1))
    return _stroke(r * np.stack([np.cos(a), 0.74 + np.sin(a)], axis=1), t0)


def _cross(d: float, t0: float, tip: np.ndarray | None = None) -> list[Stroke]:
    """The closing cross's seven strokes, from its top tip (by default (0, -d)) to its
    centre, 9 frames each."""
    out, p, t = [], np.array([0.0, -d]) if tip is None else tip, t0
    for ux, uy in CROSS_DIRECTIONS:
        q = p + d * np.array([ux, uy])
        out.append(_stroke(np.linspace(p, q, 10), t))
        p, t = q, t + 14 / FPS
    return out


def _session(junk_seconds: float | None, then: str = "arcs", junk: str = "outward",
             **cfg: float) -> list:
    """A locked decoder fed arcs 2, 1, a junk (or inward) stroke, then more arcs (or the
    closing cross)."""
    p = MotionParams()
    dec = MBCDecoder(MBCDecoderConfig(**cfg))
    dec._shape = (480, 640)
    lock = dec._make_lock(1, np.array([320.0, 240.0]), 12.0, 4.0)
    lock.phase = "symbols"
    dec._lock = lock
    r, unit = lock.radius, lock.unit
    events: list = []
    a, sign, t = 0.0, 1.0, 0.0

    def arc(k: int) -> None:
        nonlocal a, sign, t
        seconds = k * p.lvu_length / p.speed + 0.033
        sweep = sign * k * unit / r
        dec._on_stroke(_arc(r, a, sweep, t, seconds), events)
        a, sign, t = a + sweep, -sign, t + seconds + 0.2

    arc(2)
    arc(1)
    if junk_seconds is not None:
        odd = _outward(r, a, t, junk_seconds) if junk == "outward" else \
            _inward(r, t, junk_seconds)
        dec._on_stroke(odd, events)
        t += junk_seconds + 0.2
        sign = -sign  # the symbol it hid reversed the sense
    if then == "arcs":
        arc(2)
        arc(3)
    else:
        # "drifted": the lead-out was read as an arc that ended on the circle, so the
        # integrated position puts the cross there rather than at the centre.
        tip = r * np.array([np.cos(a), np.sin(a)]) if then == "drifted" else None
        for s in _cross(lock.d, t, tip):
            dec._on_stroke(s, events)
    return events


def _kinds(events: list) -> list[str]:
    return [f"{type(e).__name__}{e.lvu if isinstance(e, Symbol) else ''}" for e in events]


def test_a_long_junk_stroke_among_the_symbols_is_a_gap() -> None:
    events = _session(1.2)
    assert _kinds(events) == ["Symbol2", "Symbol1", "Gap", "Symbol2", "Symbol3"]
    (gap,) = [e for e in events if isinstance(e, Gap)]
    assert gap.channel == "mbc" and gap.t_end - gap.t_start == pytest.approx(1.2, abs=0.04)
    assert "symbols may be missing" in gap.reason


def test_a_short_junk_stroke_hides_no_symbol() -> None:
    # 0.2 s: less than a 1-LVU arc (0.2 s of travel plus the slow ends) could take
    assert _kinds(_session(0.2)) == ["Symbol2", "Symbol1", "Symbol2", "Symbol3"]


def test_gaps_can_be_switched_off() -> None:
    assert "Gap" not in _kinds(_session(1.2, gap_lvu=0.0))


def test_a_junk_stroke_that_was_the_lead_out_is_no_gap() -> None:
    """The strokes after it are the closing cross: it was the lead-out, misread."""
    events = _session(1.2, then="cross")
    assert _kinds(events) == ["Symbol2", "Symbol1", "Toggle"]
    assert isinstance(events[-1], Toggle) and events[-1].info["opens"] is False


def test_an_inward_arc_that_the_closing_cross_follows_was_the_lead_out() -> None:
    events = _session(0.6, then="cross", junk="inward")
    assert _kinds(events) == ["Symbol2", "Symbol1", "Toggle"]
    assert events[-1].info["opens"] is False


def test_an_inward_arc_that_more_arcs_follow_is_a_symbol() -> None:
    kinds = _kinds(_session(0.6, junk="inward"))
    assert kinds[:2] == ["Symbol2", "Symbol1"] and kinds[3:] == ["Symbol2", "Symbol3"]
    assert kinds[2].startswith("Symbol")


def test_the_inward_watch_can_be_switched_off() -> None:
    # Then the stroke the closing cross follows stays a symbol: the message gets one too many.
    # (its count is the flow's and the clock's mix: the drifted stroke's length, not a symbol's)
    kinds = _kinds(_session(0.6, then="cross", junk="inward", lead_out_watch_radius=0.0))
    assert kinds[:2] == ["Symbol2", "Symbol1"] and kinds[3:] == ["Toggle"]
    assert kinds[2].startswith("Symbol")


def test_a_closing_cross_on_the_circle_closes_the_session_when_always_watched() -> None:
    events = _session(None, then="drifted", closing_watch_always=True)
    assert _kinds(events) == ["Symbol2", "Symbol1", "Toggle"]
    assert events[-1].info["opens"] is False


def test_without_the_watch_a_cross_on_the_circle_reads_as_symbols() -> None:
    kinds = _kinds(_session(None, then="drifted", closing_watch_always=False))
    # the cross's strokes read as symbols after the 2 and the 1 sent
    assert sum(k.startswith("Symbol") for k in kinds) > 2
