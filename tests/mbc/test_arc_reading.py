"""An arc's LVU from its length in the flow and from its duration."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from vbc_mbc.config import MBCDecoderConfig
from vbc_mbc.decoder import MBCDecoder
from vbc_mbc.shifts import Stroke

from vbc_core.lvu import Symbol

FPS = 30.0


def _arc(r: float, sweep: float, seconds: float) -> Stroke:
    a = np.linspace(0.0, sweep, max(2, int(round(seconds * FPS)) + 1))
    pts = r * np.stack([np.cos(a), np.sin(a)], axis=1)
    d = pts[-1] - pts[0]
    n = len(pts)
    return Stroke(frame_start=100, frame_end=100 + n - 1, t_start=100 / FPS,
                  t_end=(100 + n - 1) / FPS,
                  rho=float(np.sum(np.hypot(*np.diff(pts, axis=0).T))), dx=float(d[0]),
                  dy=float(d[1]), points=pts)


def _read(flow_lvu: float, clock_lvu: float, passer_by: bool = True, **cfg: float
          ) -> tuple[Symbol, float, float]:
    """A locked decoder's symbol for an arc of ``flow_lvu`` LVU of travel lasting as long
    as ``clock_lvu`` LVU take; and the two readings of the stroke as drawn. With
    ``passer_by`` the window left a passer-by's flow out during the arc."""
    dec = MBCDecoder(MBCDecoderConfig(**cfg))
    dec._shape = (480, 640)
    lock = dec._make_lock(1, np.array([320.0, 240.0]), 12.0, 4.0)
    lock.phase = "symbols"
    if passer_by:
        lock.intruded_index = 10**6
    dec._lock = lock
    seconds = clock_lvu * lock.rate + lock.slow_ends
    s = _arc(lock.radius, flow_lvu * lock.unit / lock.radius, seconds)
    flow, clock = dec._flow_reading(lock, s), dec._clock_reading(lock, s)
    events: list = []
    dec._on_stroke(s, events)
    dec._flush_piece(events)
    (sym,) = [e for e in events if isinstance(e, Symbol)]
    return sym, flow, clock


def test_readings_that_agree_on_the_count_are_mixed_toward_the_flow() -> None:
    """Both round to 2: the count is settled, the flow (finer on a clean arc) says how
    sure it is."""
    sym, flow, clock = _read(2.0, 2.3)
    assert round(flow) == round(clock) == 2
    assert sym.lvu == 2
    assert sym.raw == pytest.approx(0.7 * flow + 0.3 * clock)
    # as surely read as the mix gives it, surer than with the disagreement weight
    same, _, _ = _read(2.0, 2.3, duration_weight_agreed=0.7)
    assert same.raw == pytest.approx(0.3 * flow + 0.7 * clock)
    assert sym.confidence > same.confidence


@pytest.mark.parametrize(("flow_lvu", "clock_lvu"), [
    (1.3, 1.8),   # the flow not near a whole count
    (1.05, 2.0),  # the clock longer by more than a late stop makes it
    (1.95, 1.4),  # the clock shorter
])
def test_readings_that_disagree_are_mixed_toward_the_clock(flow_lvu, clock_lvu) -> None:
    """A passer-by's flow spoils the flow's reading, not the clock's, so where they round
    apart ``duration_weight`` decides."""
    sym, flow, clock = _read(flow_lvu, clock_lvu)
    assert round(flow) != round(clock)
    assert sym.raw == pytest.approx(0.3 * flow + 0.7 * clock)


def test_in_a_clean_window_the_geometry_reads_an_arc_the_clock_disagrees_with() -> None:
    """No passer-by in the window: a clock that disagrees with the flow by more than
    their uncertainties (a controller that re-timed the move) is soft evidence only."""
    sym, flow, clock = _read(2.0, 3.3, passer_by=False)
    assert sym.lvu == 2
    assert sym.raw == pytest.approx(0.9 * flow + 0.1 * clock)
    # closer, the clock weighs what its uncertainty against the flow's earns it (0.1-0.7
    # at an angle's uncertainty of 10 %)
    near, flow, clock = _read(1.05, 1.7, passer_by=False, late_stop_excess=0.0,
                              sweep_sigma=0.1)
    assert 0.3 * flow + 0.7 * clock > near.raw > 0.9 * flow + 0.1 * clock


def test_a_late_stop_counts_as_agreed() -> None:
    """A 1 whose flow reads 1.1 and whose clock 1.7, as 1s at 5 m in dim light did on
    the bench (the dwell's noise kept the stroke going). Mixed toward the clock it reads
    1.52, a 2; as a late stop it is mixed toward the flow and reads 1."""
    sym, flow, clock = _read(1.1, 1.7)
    assert round(flow) == 1 and round(clock) == 2
    assert sym.raw == pytest.approx(0.7 * flow + 0.3 * clock)
    assert sym.lvu == 1
    late, _, _ = _read(1.1, 1.7, late_stop_excess=0.0)
    assert late.lvu == 2


@functools.lru_cache(maxsize=1)
def _oblique_frames() -> list:
    """A session at 4 m seen from 38 degrees of azimuth (the circle an ellipse in the
    image), rendered once."""
    from vbc_mbc.encoder import encode
    from vbc_mbc.timing import SenderTiming, execute
    from vbc_sim.render import Scene, SimParams

    traj, _ = execute(encode(OBLIQUE), SenderTiming(seed=3))
    return list(Scene(traj, distance=4.0, seed=3, params=SimParams(azimuth_deg=38.0)).frames())


def _oblique(reading: str) -> list[Symbol]:
    """The oblique session's symbols, through the public process/finish."""
    dec = MBCDecoder(MBCDecoderConfig(arc_reading=reading))
    events: list = []
    for index, t, frame in _oblique_frames():
        events.extend(dec.process(frame, t, index))
    events.extend(dec.finish())
    return [e for e in events if isinstance(e, Symbol)]


OBLIQUE = [3, 5, 1, 5]


def test_an_arc_seen_obliquely_is_read_by_the_angle_it_swept_in_its_plane() -> None:
    """Foreshortened, the circle is an ellipse and the arc's path over the cross's unit
    reads long where it runs along the axis the camera does not shorten (the 5 through
    the top read 5.57, a 6); the angle it swept about the centre, with the plane's
    foreshortening measured on the cross's own strokes, reads every symbol."""
    plane = _oblique("plane")
    assert [s.lvu for s in plane] == OBLIQUE
    path = _oblique("path")
    assert [s.lvu for s in path] != OBLIQUE
    # every arc read closer to its count by the angle than by the path (3.08 vs 3.38, ...)
    assert sum(abs(s.raw - k) for s, k in zip(plane, OBLIQUE, strict=True)) < \
        sum(abs(s.raw - k) for s, k in zip(path, OBLIQUE, strict=True))
