"""The tool point is integrated motion and drifts over a session: the closing cross, drawn
where the calibration expects it less that drift, still closes the session (stage
interfaces: calibrate_cross, StrokeReader, on synthetic strokes)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from vbc_mbc.params import MotionParams
from vbc_mbc.stages.calibration import calibrate_cross
from vbc_mbc.stages.reader import StrokeReader
from vbc_mbc.stages.synthetic import View, session_strokes

from vbc_core.lvu import Symbol, Toggle

P = MotionParams()


def drifted(strokes, t0, t1, shift_px):
    """``strokes`` with every point moved by ``shift_px`` times the fraction of
    ``t0``..``t1`` elapsed (a drift that then stays)."""
    out = []
    for s in strokes:
        f = np.clip((s.times - t0) / (t1 - t0), 0.0, 1.0)[:, None]
        out.append(replace(s, points=s.points + f * np.asarray(shift_px, float)))
    return out


def read(lvus, view, drift_d, seed=4):
    cross, rest = session_strokes(lvus, view=view, seed=seed)
    cal = calibrate_cross(cross, P)
    assert cal is not None
    d_px = cal.d * cal.px_per_m
    # the drift builds up over the symbols, then stays (as traced on a dev clip: 0.43 d)
    t0, t1 = rest[0].t_start, rest[-1].t_start
    rest = drifted(rest, t0, t0 + 0.6 * (t1 - t0), (-drift_d * d_px, 0.3 * drift_d * d_px))
    reader = StrokeReader(cal, P)
    events = []
    for s in rest:
        events += reader.update(s)
    return reader, events + reader.finish()


@pytest.mark.parametrize("drift_d", [0.5, 0.65])
def test_a_closing_cross_drawn_off_by_the_drift_still_closes(drift_d):
    lvus = [3, 5, 1, 1, 1, 1, 5]
    reader, events = read(lvus, View(distance=3.0, noise_px=0.2), drift_d)
    assert reader.closed
    close = [e for e in events if isinstance(e, Toggle)]
    assert close and close[-1].info.get("closes")
    assert "position_lost" not in close[-1].info
    assert [e.lvu for e in events if isinstance(e, Symbol)] == lvus


def test_a_cross_far_from_the_session_is_not_its_close():
    # drift far beyond close_drift: the session stays open (its close is not guessed)
    reader, _ = read([3, 1], View(distance=3.0, noise_px=0.2), 2.0)
    assert not reader.closed
