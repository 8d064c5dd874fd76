"""The stroke reader on motion the window's dense flow guessed beside a passer-by.

Traced on dev clip 20000:k10 (5 m, people behind the sender): the tool's corners were lost
while a passer-by walked behind it, the dense flow stood in, and its blob's motion was
partly the passer-by's: over 1.6 s the tool point went 0.5 r_c one way and then 0.5 r_c the
other, and a 1 read 2.17 (confidence 0.93). The window marks such rows ``guessed``; in the
symbols the reader takes them as unmeasured (bridged), so what the drag spoilt is a Gap,
and the closing cross is still read; a guessed lead-in is read for where it ends. Synthetic
strokes of a real session, the same drag added to the tool point.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from vbc_mbc.params import MotionParams
from vbc_mbc.stages.calibration import calibrate_cross
from vbc_mbc.stages.reader import StrokeReader
from vbc_mbc.stages.synthetic import View, session_strokes

from vbc_core.lvu import Gap, Symbol

P = MotionParams()
LVUS = [3, 2, 1, 1, 1, 1]


def _dragged(distance: float, mark: bool):
    """The session's strokes after the cross, the tool point dragged along x from the
    first 1 on (0 -> -0.5 r_c -> +0.5 r_c over 1.6 s, then held there), those rows
    marked ``guessed`` when ``mark``; and the cross's calibration."""
    cross, rest = session_strokes(LVUS, view=View(distance), seed=3)
    cal = calibrate_cross(cross, P)
    assert cal is not None
    r_px = float(np.hypot(*(cal.to_px(np.array([[cal.r_c, 0.0]]))[0] - np.asarray(cal.centre))))
    t0 = rest[3].times[0]  # rest[0] is the lead-in, rest[3] the first 1
    out = []
    for s in rest:
        dx = r_px * np.interp(s.times - t0, [0.0, 0.5, 1.6], [0.0, -0.5, 0.5])
        on = (s.times >= t0) & (s.times <= t0 + 1.6)
        out.append(dataclasses.replace(s, points=s.points + np.column_stack([dx, 0 * dx]),
                                       guessed=on if mark and on.any() else None))
    return out, cal


def _read(strokes, cal):
    reader = StrokeReader(cal, P)
    events = [e for s in strokes for e in reader.update(s)] + reader.finish()
    return [e for e in events if isinstance(e, (Symbol, Gap))], reader


@pytest.mark.parametrize("distance", [1.0, 3.0])
def test_motion_guessed_beside_a_passer_by_is_a_gap_not_a_wrong_symbol(distance):
    strokes, cal = _dragged(distance, mark=True)
    events, reader = _read(strokes, cal)
    symbols = []
    for e in events:
        if isinstance(e, Gap):
            break
        symbols.append(e.lvu)
    assert symbols == LVUS[:len(symbols)] and len(symbols) < len(LVUS)
    assert all(isinstance(e, Gap) for e in events[len(symbols):])
    assert reader.closed  # the closing cross is read by its tips
    # The same drag unmarked is read as motion: a 1 read as a 2 (the parser would try it).
    unmarked, _ = _read(_dragged(distance, mark=False)[0], cal)
    read = [e.lvu for e in unmarked if isinstance(e, Symbol)]
    assert read[:len(LVUS)] != LVUS[:len(read)]


def test_a_guessed_lead_in_still_leads_to_the_symbols():
    """A lead-in the dense flow followed beside a passer-by (dev clip 10000:k10, 5 m: its
    drag 0.1 r_c) is read for where it reaches the circle, not taken as the known point
    (r_c, 0), and the session reads on. Bridging it lost the whole session there."""
    cross, rest = session_strokes(LVUS, view=View(5.0), seed=3)
    cal = calibrate_cross(cross, P)
    lead_in = rest[0]
    marked = [dataclasses.replace(lead_in, guessed=np.ones(len(lead_in.times), bool))]
    events, reader = _read(marked + rest[1:], cal)
    assert [e.lvu for e in events if isinstance(e, Symbol)] == LVUS
    assert not any(isinstance(e, Gap) for e in events) and reader.closed
