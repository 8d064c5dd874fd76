"""A lead-in that runs into the first arc without a visible stop is split, not calibrated on;
so is a last arc that runs into the lead-out."""

from __future__ import annotations

import math

import numpy as np
import pytest
from vbc_mbc.config import MBCDecoderConfig
from vbc_mbc.decoder import MBCDecoder, lead_in_corner, lead_out_corner
from vbc_mbc.shifts import ShiftDetector, ShiftParams, Stroke, path_length, split_stroke
from vbc_mbc.toggle import roi_radius

from vbc_core.lvu import Symbol

D = 12.0  # cross stroke d (px); the circle radius is d / alpha = 36 px, one LVU 18 px

#: Synthetic strokes take whatever time a test gives them, not the protocol's: read their
#: arcs from the flow alone (the duration reading has its own tests in test_lock.py).
FLOW_ONLY = MBCDecoderConfig(duration_weight=0.0)


def _path(radius: float, arc_lvu: float, lvu_px: float, step: float = 1.2) -> np.ndarray:
    """Positions (px, image axes, origin at the circle centre): out along +x, then CCW.

    CCW in the window plane (y up) is towards -y in the image. The per-frame motion is
    smoothed over 5 frames, as the measured flow is: the turn onto the circle is spread
    over several frames, so the angle-shift test does not fire and no stop shows — the
    situation in which the detector hands over lead-in and first arc as one stroke.
    """
    radial = [(x, 0.0) for x in np.arange(0.0, radius, step)] + [(radius, 0.0)]
    sweep = arc_lvu * lvu_px / radius
    n = max(1, int(math.ceil(arc_lvu * lvu_px / step)))
    arc = [(radius * math.cos(a), -radius * math.sin(a))
           for a in np.linspace(0.0, sweep, n + 1)[1:]] if arc_lvu > 0 else []
    sharp = np.asarray(radial + arc, np.float64)
    v = np.diff(sharp, axis=0)
    k = np.ones(5) / 5.0
    v = np.stack([np.convolve(np.pad(v[:, j], 2, mode="edge"), k, "valid") for j in (0, 1)], 1)
    return np.vstack([sharp[:1], sharp[:1] + np.cumsum(v, axis=0)])


def _stroke(path: np.ndarray) -> Stroke:
    """The one stroke a ShiftDetector makes of ``path`` driven without a stop, then still."""
    det = ShiftDetector(ShiftParams(v_stop=0.12, stop_frames=2))
    out = []
    for i in range(1, len(path)):
        v = path[i] - path[i - 1]
        s = det.update(v[0], v[1], path[i, 0], path[i, 1], i / 30.0, i)
        out += [s] if s is not None else []
    for j in range(len(path), len(path) + 3):
        s = det.update(0.0, 0.0, path[-1, 0], path[-1, 1], j / 30.0, j)
        out += [s] if s is not None else []
    assert len(out) == 1, "the detector was expected to merge lead-in and arc"
    return out[0]


def test_corner_found_only_when_an_arc_follows() -> None:
    r = roi_radius(D, 1 / 3)
    merged = _path(r, 2.0, 18.0)
    k = lead_in_corner(merged, 0.5 * 18.0, 3)
    assert k is not None
    assert np.hypot(*(merged[k] - (r, 0.0))) < 1.5
    assert lead_in_corner(_path(r, 0.0, 18.0), 0.5 * 18.0, 3) is None
    # A short wobble at the circle (under half an LVU) is still a lead-in alone.
    assert lead_in_corner(_path(r, 0.3, 18.0), 0.5 * 18.0, 3) is None


def test_split_halves_measure_like_strokes() -> None:
    s = _stroke(_path(36.0, 3.0, 18.0))
    k = lead_in_corner(s.points, 9.0, 3)
    assert k is not None
    a, b = split_stroke(s, k, 3)
    assert a.rho == pytest.approx(36.0, rel=0.05)
    assert b.rho == pytest.approx(54.0, rel=0.05)
    assert a.frame_start == s.frame_start and b.frame_end == s.frame_end
    assert a.frame_end < b.frame_start and a.t_end <= b.t_start
    assert np.array_equal(a.stop, b.start)
    assert b.rho == pytest.approx(path_length(s.points[k:], 3))
    with pytest.raises(ValueError):
        split_stroke(s, 0, 3)


@pytest.mark.parametrize("lvu", [1, 2, 5])
def test_decoder_reads_the_swallowed_first_arc(lvu: int) -> None:
    dec = MBCDecoder(FLOW_ONLY)
    dec._shape = (480, 640)
    lock = dec._make_lock(1, np.array([320.0, 240.0]), D, 4.0)
    dec._lock = lock
    unit = lock.unit
    stroke = _stroke(_path(lock.radius, float(lvu), unit))
    events: list = []
    dec._on_stroke(stroke, events)
    assert [type(e) for e in events] == [Symbol]
    assert events[0].lvu == lvu and abs(events[0].raw - lvu) < 0.15
    assert [r["kind"] for r in dec.trace()] == ["lead_in", "arc"]
    # The merged stroke did not calibrate the unit.
    assert lock.unit == unit and lock.phase == "symbols"


def test_lead_in_alone_still_calibrates() -> None:
    dec = MBCDecoder(FLOW_ONLY)
    dec._shape = (480, 640)
    lock = dec._make_lock(1, np.array([320.0, 240.0]), D, 4.0)
    dec._lock = lock
    unit = lock.unit
    events: list = []
    dec._on_stroke(_stroke(_path(lock.radius * 1.05, 0.0, lock.unit)), events)
    assert events == [] and [r["kind"] for r in dec.trace()] == ["lead_in"]
    # A lead-in 5 % longer than the cross predicts refines one LVU upwards.
    assert lock.unit > unit


def _out_path(radius: float, arc_lvu: float, lvu_px: float, step: float = 1.2) -> np.ndarray:
    """An arc (CW, ending at 45 degrees) then straight to the cross's top tip (0, -d), d =
    radius / 3: the last symbol and the lead-out with no stop between them, smoothed."""
    a_end, tip = math.pi / 4, np.array([0.0, -radius / 3])
    sweep = arc_lvu * lvu_px / radius
    n = max(1, int(math.ceil(arc_lvu * lvu_px / step)))
    arc = [(radius * math.cos(a), -radius * math.sin(a))
           for a in np.linspace(a_end + sweep, a_end, n + 1)] if arc_lvu > 0 else \
        [(radius * math.cos(a_end), -radius * math.sin(a_end))]
    corner = np.array(arc[-1])
    m = int(math.ceil(np.hypot(*(tip - corner)) / step))
    line = [tuple(corner + (tip - corner) * f) for f in np.linspace(0.0, 1.0, m + 1)[1:]]
    sharp = np.asarray(arc + line, np.float64)
    v = np.diff(sharp, axis=0)
    k = np.ones(5) / 5.0
    v = np.stack([np.convolve(np.pad(v[:, j], 2, mode="edge"), k, "valid") for j in (0, 1)], 1)
    return np.vstack([sharp[:1], sharp[:1] + np.cumsum(v, axis=0)])


def test_lead_out_corner_found_only_when_an_arc_precedes() -> None:
    r = roi_radius(D, 1 / 3)
    merged = _out_path(r, 2.0, 18.0)
    k = lead_out_corner(merged, 0.5 * 18.0, 3)
    assert k is not None
    corner = r * np.array([math.cos(math.pi / 4), -math.sin(math.pi / 4)])
    assert np.hypot(*(merged[k] - corner)) < 1.5
    assert lead_out_corner(_out_path(r, 0.0, 18.0), 0.5 * 18.0, 3) is None
    assert lead_out_corner(_out_path(r, 0.3, 18.0), 0.5 * 18.0, 3) is None


def _locked_with_one_arc(cfg: MBCDecoderConfig) -> tuple[MBCDecoder, list]:
    dec = MBCDecoder(cfg)
    dec._shape = (480, 640)
    lock = dec._make_lock(1, np.array([320.0, 240.0]), D, 4.0)
    lock.phase = "symbols"
    dec._lock = lock
    events: list = []
    # one 2-LVU arc first (CCW from 0 degrees to 57): no session ends before its first symbol
    a = np.linspace(0.0, 2 * lock.unit / lock.radius, 31)
    dec._on_stroke(_stroke(lock.radius * np.stack([np.cos(a), -np.sin(a)], 1)), events)
    return dec, events


@pytest.mark.parametrize("lvu", [1, 3])
def test_decoder_reads_the_last_arc_the_lead_out_swallowed(lvu: int) -> None:
    dec, events = _locked_with_one_arc(FLOW_ONLY)
    lock = dec._lock
    stroke = _stroke(_out_path(lock.radius, float(lvu), lock.unit))
    dec._on_stroke(stroke, events)
    assert [e.lvu for e in events if isinstance(e, Symbol)] == [2, lvu]
    assert abs(events[-1].raw - lvu) < 0.2
    assert [r["kind"] for r in dec.trace()] == ["arc", "arc", "lead_out"]
    assert lock.phase == "closing"


def test_the_lead_out_split_can_be_switched_off() -> None:
    dec, events = _locked_with_one_arc(MBCDecoderConfig(duration_weight=0.0,
                                                        lead_out_split=False))
    dec._on_stroke(_stroke(_out_path(dec._lock.radius, 3.0, dec._lock.unit)), events)
    assert [e.lvu for e in events if isinstance(e, Symbol)] == [2]
    assert [r["kind"] for r in dec.trace()] == ["arc", "lead_out"]


def _timed(points: np.ndarray, frame0: int) -> Stroke:
    """The stroke a ShiftDetector makes of ``points`` (one a frame from ``frame0``, 30 fps)
    driven without a stop, then still."""
    det = ShiftDetector(ShiftParams(v_stop=0.12, stop_frames=2))
    out = []
    for i in range(1, len(points) + 3):
        p = points[min(i, len(points) - 1)]
        v = p - points[min(i - 1, len(points) - 1)]
        f = frame0 + i
        s = det.update(v[0], v[1], p[0], p[1], f / 30.0, f)
        out += [s] if s is not None else []
    assert len(out) == 1
    return out[0]


def _radial(x0: float, x1: float, frames: int) -> np.ndarray:
    return np.stack([np.linspace(x0, x1, frames + 1), np.zeros(frames + 1)], 1)


def _ccw_arc(radius: float, lvu: int, unit: float, frames: int, shift: float) -> np.ndarray:
    """A CCW arc of ``lvu`` from (R, 0), every position moved by ``shift`` px along x."""
    a = np.linspace(0.0, lvu * unit / radius, frames + 1)
    return np.stack([radius * np.cos(a) + shift, -radius * np.sin(a)], 1)


def _locked(cfg: MBCDecoderConfig) -> MBCDecoder:
    dec = MBCDecoder(cfg)
    dec._shape = (480, 640)
    dec._lock = dec._make_lock(1, np.array([320.0, 240.0]), D, 4.0)
    return dec


@pytest.mark.parametrize("clock", [0.25, 0.0])
def test_a_lead_in_the_flow_under_read_is_known_by_its_duration(clock: float) -> None:
    # The lead-in took its 0.8 s but the flow read it 0.47 R long (a passer-by right behind
    # the tool: bench M11 at 2 m, 2 lanes); the first arc then starts 0.53 R short of the
    # circle in the integrated positions.
    dec = _locked(MBCDecoderConfig(duration_weight=0.0, lead_in_clock=clock,
                                   lead_in_ray_tolerance=0.0))
    lock = dec._lock
    r, u = lock.radius, lock.unit
    events: list = []
    dec._on_stroke(_timed(_radial(0.0, 0.47 * r, 24), 100), events)
    assert events == [] and lock.phase == "lead_in"  # held: the rest may follow
    dec._on_stroke(_timed(_ccw_arc(r, 3, u, 40, -0.53 * r), 130), events)
    symbols = [e for e in events if isinstance(e, Symbol)]
    if clock:
        assert [s.lvu for s in symbols] == [3] and abs(symbols[0].raw - 3) < 0.15
        assert [t["kind"] for t in dec.trace()] == ["lead_in", "arc"]
        assert np.hypot(*lock.pos) == pytest.approx(r, rel=0.05)  # back on the circle
    else:  # the pieces joined as one lead-in: the first arc is misread
        assert 3 not in [s.lvu for s in symbols]
        assert dec.trace()[0]["kind"] == "lead_in" and dec.trace()[0]["rho_px"] > 1.5 * r


@pytest.mark.parametrize("ray", [0.15, 0.0])
def test_a_short_piece_of_lead_in_is_not_taken_for_the_whole(ray: float) -> None:
    # Cut by a false stop after 0.3 s: not the whole lead-in, whatever follows. The flow
    # under-read it (0.47 R), and the first arc ran on from it with no stop.
    dec = _locked(MBCDecoderConfig(duration_weight=0.0, lead_in_ray_tolerance=ray))
    lock = dec._lock
    r, u = lock.radius, lock.unit
    events: list = []
    dec._on_stroke(_timed(_radial(0.0, 0.47 * r, 9), 100), events)
    dec._on_stroke(_timed(_ccw_arc(r, 3, u, 40, -0.53 * r), 115), events)
    symbols = [e for e in events if isinstance(e, Symbol)]
    if ray:
        # Where the path leaves the first piece's ray is the corner, put on the circle:
        # the first arc is read whole (dev seed 10000 k16, k18: a 3 read as a 1 and
        # "Atomic -> Halt" parsed twice).
        assert [s.lvu for s in symbols] == [3] and abs(symbols[0].raw - 3) < 0.15
        assert [t["kind"] for t in dec.trace()] == ["lead_in", "arc"]
        assert dec.trace()[0]["rho_px"] < 0.6 * r
        assert np.hypot(*lock.pos) == pytest.approx(r, rel=0.05)  # back on the circle
    else:  # the corner placed by the circle's radius: part of the arc taken for lead-in
        assert 3 not in [s.lvu for s in symbols]
        assert dec.trace()[0]["kind"] == "lead_in" and dec.trace()[0]["rho_px"] > 1.5 * r


def test_a_jitter_at_the_centre_before_the_lead_in_is_ignored() -> None:
    dec = _locked(MBCDecoderConfig(duration_weight=0.0))
    lock = dec._lock
    r, u = lock.radius, lock.unit
    events: list = []
    # A passer-by's blob taken for a few frames: 8 px to the left and back a little.
    jitter = np.array([[0.0, 0.0], [-4.0, 0.0], [-8.0, 0.0], [-7.0, 0.0]])
    dec._on_stroke(_timed(jitter, 90), events)
    assert events == [] and lock.phase == "lead_in"
    dec._on_stroke(_timed(_radial(-7.0, r, 30), 100), events)
    dec._on_stroke(_timed(_ccw_arc(r, 2, u, 30, 0.0), 135), events)
    assert [e.lvu for e in events if isinstance(e, Symbol)] == [2]
    assert [t["kind"] for t in dec.trace()] == ["junk", "lead_in", "arc"]
