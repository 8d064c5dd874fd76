"""A cross measured stretched along one axis (its strokes along x measured short, as dim light
and passers-by at 5 m do to strokes of 3 px): the arcs, not the cross, fix the plane's shape,
so the symbols still read exactly (stage interfaces: calibrate_cross, StrokeReader)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from vbc_mbc.params import MotionParams
from vbc_mbc.stages.calibration import calibrate_cross
from vbc_mbc.stages.reader import StrokeReader
from vbc_mbc.stages.synthetic import View, session_strokes

from vbc_core.lvu import Gap, Symbol

P = MotionParams()


def squeezed(cross, centre, factor):
    """The cross's strokes with every point's x offset from ``centre`` times ``factor``."""
    c = np.asarray(centre, float)
    out = []
    for s in cross:
        pts = s.points.copy()
        pts[:, 0] = c[0] + factor * (pts[:, 0] - c[0])
        out.append(replace(s, points=pts))
    return out


def read_squeezed(lvus, view, seed, factor):
    cross, rest = session_strokes(lvus, view=view, seed=seed)
    cal = calibrate_cross(squeezed(cross, view.at, factor), P)
    assert cal is not None
    nx, ny = np.hypot(*cal.axes[:, 0]), np.hypot(*cal.axes[:, 1])
    reader = StrokeReader(cal, P)
    events = []
    for s in rest:
        events += reader.update(s)
    events += reader.finish()
    return nx / ny, reader, events


def test_a_cross_stretched_along_x_still_reads_the_symbols_exactly():
    # dev clip "M08 5 m dim, passers-by": all four x strokes measured 0.7 of the y ones
    lvus = [3, 5, 1, 1, 1, 1, 5]
    ratio, reader, events = read_squeezed(lvus, View(distance=5.0, noise_px=0.2), 2, 0.7)
    assert ratio < 0.8  # the cross alone gives a stretched plane
    assert [e.lvu for e in events if isinstance(e, Symbol)] == lvus
    assert not any(isinstance(e, Gap) for e in events)
    assert reader.closed
    cal = reader.calibration
    assert np.hypot(*cal.axes[:, 0]) / np.hypot(*cal.axes[:, 1]) > 0.9


@settings(max_examples=8, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(lvus=st.lists(st.integers(1, 6), min_size=2, max_size=4), seed=st.integers(0, 1000),
       distance=st.floats(3.0, 5.0), factor=st.floats(0.65, 0.8))
def test_property_a_stretched_cross_never_gives_a_wrong_symbol(lvus, seed, distance, factor):
    _, reader, events = read_squeezed(lvus, View(distance=distance, noise_px=0.2), seed, factor)
    got = [e.lvu for e in events if isinstance(e, Symbol)]
    if not any(isinstance(e, Gap) for e in events):
        assert got == lvus
    assert reader.closed
