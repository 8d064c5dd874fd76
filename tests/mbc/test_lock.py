"""Locking on the sender's cross, not on a part of the arm that follows it."""

from __future__ import annotations

import math
from collections import deque
from pathlib import Path

import cv2
import numpy as np
import pytest
from vbc_mbc.config import MBCDecoderConfig
from vbc_mbc.decoder import MBCDecoder, _sense
from vbc_mbc.encoder import encode
from vbc_mbc.ofc import Blob, OFCTracker
from vbc_mbc.params import MotionParams
from vbc_mbc.shifts import ShiftDetector, ShiftParams, Stroke, path_length, stroke_from_points
from vbc_mbc.toggle import CROSS_DIRECTIONS, match_cross
from vbc_sim.render import GroundTruth, render

from vbc_core.lvu import Symbol, Toggle


def _cross_strokes(d: float, x0: float, y0: float, f0: int) -> list[Stroke]:
    """The seven strokes of a cross of size d from its top tip (x0, y0), 9 frames each."""
    out, p, f = [], np.array([x0, y0]), f0
    for ux, uy in CROSS_DIRECTIONS:
        q = p + d * np.array([ux, uy])
        pts = np.linspace(p, q, 10)
        out.append(Stroke(frame_start=f, frame_end=f + 8, t_start=f / 30, t_end=(f + 8) / 30,
                          rho=d, dx=float(q[0] - p[0]), dy=float(q[1] - p[1]), points=pts))
        p, f = q, f + 14
    return out


def _track(tr: OFCTracker, x: float, strokes: list[Stroke]) -> None:
    b = Blob(cx=x, cy=100, area=100, magnitude=1, angle=0, vx=0, vy=0,
             bbox=(int(x) - 5, 95, 10, 10), n=100)
    t = tr.update([b], 0.0, 0)[0][0]
    t.state.update(det=ShiftDetector(ShiftParams()), strokes=deque(strokes, maxlen=7),
                   pos=np.zeros(2), off=np.zeros(2))


def test_of_two_crosses_at_the_same_time_the_larger_is_the_sender() -> None:
    dec = MBCDecoder()
    tool, elbow = _cross_strokes(9.0, 100, 100, 30), _cross_strokes(3.0, 190, 100, 29)
    _track(dec._tracker, 100, tool)
    _track(dec._tracker, 190, elbow)
    t_tool, t_elbow = list(dec._tracker.tracks.values())
    fit = match_cross(elbow, dec._cross_params)
    assert fit is not None and fit.d == pytest.approx(3.0)
    chosen, best = dec._largest_cross(t_elbow, fit)
    assert chosen is t_tool and best.d == pytest.approx(9.0)
    # A larger cross at another time is another session, not this one's sender.
    dec2 = MBCDecoder()
    _track(dec2._tracker, 100, _cross_strokes(9.0, 100, 100, 300))
    _track(dec2._tracker, 190, elbow)
    t2 = list(dec2._tracker.tracks.values())[1]
    assert dec2._largest_cross(t2, fit)[0] is t2


@pytest.mark.parametrize("seed", [1, 5])
def test_lock_at_1m_measures_the_tool_cross_in_the_roi(tmp_path: Path, seed: int) -> None:
    # Through an mp4 at 1 m these seeds used to lock on the elbow's cross (1/3 of the size,
    # 200 px beside the tool), seed 5 even on the search's coarse measurement.
    out = tmp_path / "clip.mp4"
    render(encode([2]), out, distance=1.0, seed=seed, lead_s=0.4, tail_s=0.4)
    truth = GroundTruth.load(out.with_suffix(".json"))
    cap = cv2.VideoCapture(str(out))
    dec, opening, i = MBCDecoder(), None, 0
    try:
        while opening is None:
            ok, frame = cap.read()
            assert ok, "no session opened"
            opening = next((e for e in dec.process(frame, i / 30.0, i)
                            if isinstance(e, Toggle) and e.info["opens"]), None)
            i += 1
    finally:
        cap.release()
    # measured in a window (the search's own cross, or a probe's that saw it first)
    assert opening.info["d_source"] in ("roi", "probe")
    assert opening.info["d_px"] == pytest.approx(truth.d_px, rel=0.1)
    centre = np.array(opening.info["roi_centre_px"])
    # The tool, not the elbow (about 200 px away): the tool blob's centroid sits 27-61 px
    # from the TCP at 1 m (measured, seeds 1-5), so the circle it traces is offset as much.
    assert np.hypot(*(centre - truth.roi_centre_px)) < 1.5 * truth.r_c_px


def test_a_probe_opens_the_same_window_as_the_search() -> None:
    """One sender, one window size, whichever way its session opens (a probe's used to be
    2.6x the area: the largest blob while the TCP translated, forearm and all)."""
    from vbc_mbc.config import MBCDecoderConfig
    from vbc_sim.render import iter_frames

    frames = list(iter_frames(encode([2, 1, 3]), distance=3.0, seed=5))
    opened = {}
    for probes in (2, 0):  # (in-place probes off: a search-opened session, without probes)
        dec = MBCDecoder(MBCDecoderConfig(probe_strokes=probes, in_place_seconds=0.0))
        events = [e for i, t, f in frames for e in dec.process(f, t, i)] + dec.finish()
        toggles = [e for e in events if isinstance(e, Toggle)]
        assert [e.info["opens"] for e in toggles] == [True, False]
        opened[probes] = toggles[0].info
    assert opened[2]["d_source"] == "probe" and opened[0]["d_source"] != "probe"
    (ax0, ay0, ax1, ay1), (bx0, by0, bx1, by1) = opened[2]["window_px"], opened[0]["window_px"]
    assert abs((ax1 - ax0) - (bx1 - bx0)) <= 4 and abs((ay1 - ay0) - (by1 - by0)) <= 4
    # the padding is the sender's size, well under the circle's radius at 3 m
    for info in opened.values():
        assert 0 < info["sender_size_px"] < info["roi_radius_px"]


@pytest.mark.parametrize("lvus", [1, 3, 6, 8, 11])
def test_an_arcs_sense_round_the_circle_holds_past_half_a_turn(lvus: int) -> None:
    # One LVU is 5 cm of a 10 cm circle: from 7 LVU on an arc ends on the far side of
    # where it began, and its end points alone would read it running the other way (a
    # 2 then an 8 were joined into one 10 when short arcs were held for joining).
    m = MotionParams()
    r = 30.0
    span = lvus * m.lvu_length / m.r_c  # radians
    for sign in (1, -1):
        a = np.linspace(-math.pi / 2, -math.pi / 2 + sign * span, 8 * lvus + 2)
        pts = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
        s = stroke_from_points(pts, 0, len(a) - 1, 0.0, 1.0, path_length(pts, 1), "stop")
        assert _sense(s) == sign


def _timed_arc(radius: float, a0: float, sweep: float, t0: float, seconds: float) -> Stroke:
    """An arc of the circle swept in ``seconds`` (30 fps), from angle ``a0``."""
    n = max(2, int(round(seconds * 30)) + 1)
    a = np.linspace(a0, a0 + sweep, n)
    pts = radius * np.stack([np.cos(a), np.sin(a)], axis=1)
    d = pts[-1] - pts[0]
    f = int(round(t0 * 30))
    return Stroke(frame_start=f, frame_end=f + n - 1, t_start=t0, t_end=t0 + (n - 1) / 30,
                  rho=float(np.sum(np.hypot(*np.diff(pts, axis=0).T))), dx=float(d[0]),
                  dy=float(d[1]), points=pts)


@pytest.mark.parametrize("weight", [0.7, 0.0])
def test_an_arc_is_read_from_its_duration_too(weight: float) -> None:
    """A passer-by behind the sender adds its flow to the blob's: arcs read long in the
    flow (here 1.4x), not in time. Each arc takes k * lvu_length / speed seconds plus the
    slow ends the detector sees (0.03 s: 10 frames per LVU and 1 frame, as measured on
    the bench's clean clips at 3 m); read from both, the arcs come out right."""
    p = MotionParams()
    dec = MBCDecoder(MBCDecoderConfig(duration_weight=weight))
    dec._shape = (480, 640)
    lock = dec._make_lock(1, np.array([320.0, 240.0]), 12.0, 4.0)
    lock.phase = "symbols"
    dec._lock = lock
    r, unit = lock.radius, lock.unit
    lvus = [1, 2, 1, 3, 2, 1, 2]
    events: list = []
    a, sign, t = 0.0, 1.0, 0.0
    for i, k in enumerate(lvus):
        flow = 1.0 if i < 3 else 1.4  # the passer-by arrives at the fourth arc
        if i == 3:  # and the window leaves its fastest flow out from then on
            lock.intruded_index = 10**6
        sweep = sign * flow * k * unit / r
        seconds = k * p.lvu_length / p.speed + 0.033
        dec._on_stroke(_timed_arc(r, a, sweep, t, seconds), events)
        a, sign, t = a + sweep, -sign, t + seconds + 0.2
    got = [e.lvu for e in events if isinstance(e, Symbol)]
    if weight:
        assert got == lvus
        assert lock.rate == pytest.approx(p.lvu_length / p.speed, rel=0.05)
    else:
        assert got == [1, 2, 1, 4, 3, 1, 3]  # the flow alone: the 3 and both 2s read long
