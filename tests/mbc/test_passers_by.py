"""A passer-by behind the sender: probes open the session, and a session survives a cut."""

from __future__ import annotations

from collections import deque
from dataclasses import replace

import cv2
import numpy as np
import pytest
from vbc_mbc import decoder as decoder_module
from vbc_mbc.config import MBCDecoderConfig
from vbc_mbc.decoder import MBCDecoder, fit_circle
from vbc_mbc.encoder import encode
from vbc_mbc.ofc import Blob, Track
from vbc_mbc.shifts import Stroke
from vbc_mbc.toggle import CROSS_DIRECTIONS, CrossFit
from vbc_sim.render import Scene

from vbc_core.lvu import SignalLost, Symbol, Toggle

D = 12.0  # cross stroke d (px): circle radius 36 px, one LVU 18 px

#: Synthetic strokes take whatever time a test gives them, not the protocol's: read their
#: arcs from the flow alone (the duration reading has its own tests in test_lock.py).
FLOW_ONLY = MBCDecoderConfig(duration_weight=0.0)


def _line(p: np.ndarray, q: np.ndarray, f: int, frames: int = 9) -> Stroke:
    pts = np.linspace(p, q, frames + 1)
    d = q - p
    return Stroke(frame_start=f, frame_end=f + frames - 1, t_start=f / 30,
                  t_end=(f + frames - 1) / 30, rho=float(np.hypot(*d)), dx=float(d[0]),
                  dy=float(d[1]), points=pts)


def _locked(phase: str) -> tuple[MBCDecoder, object]:
    dec = MBCDecoder(FLOW_ONLY)
    dec._shape = (480, 640)
    lock = dec._make_lock(1, np.array([320.0, 240.0]), D, 4.0)
    lock.phase = phase
    dec._lock = lock
    return dec, lock


def test_the_search_misses_the_cross_a_probe_opens_the_session() -> None:
    # M05 at 3 m, 2 lanes, seed 11: a person walks right behind the sender from the
    # cross's second stroke to its fifth (frames ~48-84) and breaks the search's track.
    scene = Scene(encode([3, 2, 1, 1, 1, 1]), distance=3.0, lighting="nominal",
                  distractors=2, seed=11)
    truth = scene.ground_truth()
    cross = truth.toggles[0]
    wx = scene.window_px[0]
    behind = [c for c in scene.crossings if not c.in_front and c.crosses_window and any(
        abs(float(c.x_at(cross["t_start"] + 0.1 * k)) - wx) < c.half_width_px
        for k in range(int(10 * (cross["t_end"] - cross["t_start"]))))]
    assert behind, "the scene no longer has a person passing during the cross"
    frames = []
    for index, t, frame in scene.frames():
        frames.append((index, t, cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)))
        if index >= cross["frame_end"] + 20:
            break
    opened = {}
    for probes in (0, 2):
        dec = MBCDecoder(MBCDecoderConfig(probe_strokes=probes))
        events = [e for index, t, g in frames for e in dec.process(g, t, index)]
        opened[probes] = [e for e in events if isinstance(e, Toggle) and e.info["opens"]]
    assert opened[0] == [], "the search alone now finds this cross: pick a harder scene"
    (toggle,) = opened[2]
    assert toggle.info["d_source"] == "probe"
    assert toggle.frame <= cross["frame_end"] + 10
    assert toggle.info["d_px"] == pytest.approx(truth.d_px, rel=0.2)
    # The window sits where the search would have put it without the passer-by (the
    # tool blob's circle, offset from the TCP's: compare like with like).
    clean = Scene(encode([3, 2, 1, 1, 1, 1]), distance=3.0, lighting="nominal", seed=11)
    dec = MBCDecoder(FLOW_ONLY)
    for index, t, frame in clean.frames():
        ev = [e for e in dec.process(frame, t, index) if isinstance(e, Toggle)]
        if ev or index > cross["frame_end"] + 20:
            break
    assert ev, "the clean scene's cross was not found"
    gap = np.hypot(*np.subtract(toggle.info["roi_centre_px"], ev[0].info["roi_centre_px"]))
    # The window (margin 0.45 R plus the sender's size) still holds the whole circle, and
    # an arc whose circle is off by up to R/2 is re-anchored on it.
    assert gap < 0.5 * ev[0].info["roi_radius_px"]


def _probes_on_two_cross_strokes(frames: int, cfg: MBCDecoderConfig) -> int:
    """Probes opened on a search track whose last two strokes are the cross's first two
    (down, left; d = 12 px), each ``frames`` frames long at 30 fps."""
    dec = MBCDecoder(cfg)
    dec._shape = (480, 640)
    p = np.array([320.0, 240.0 - D])
    strokes = deque(maxlen=7)
    for k, (ux, uy) in enumerate(CROSS_DIRECTIONS[:2]):
        q = p + D * np.array([ux, uy])
        strokes.append(_line(p, q, 10 + (frames + 2) * k, frames))
        p = q
    blob = Blob(cx=p[0] / 2, cy=p[1] / 2, area=60, magnitude=0.5, angle=0.0, vx=0.0, vy=0.0,
                bbox=(155, 115, 10, 10), n=60)
    tr = Track(id=1, kf=cv2.KalmanFilter(4, 2), last_frame=0, last_t=0.0, blob=blob)
    tr.state.update(strokes=strokes, off=np.zeros(2), n_max=60)
    dec._maybe_probe(tr, strokes[-1].t_end, [])
    return dec.probes_opened


def test_no_probe_on_strokes_faster_than_a_sender() -> None:
    # A d = alpha * r_c stroke at 0.32 m/s takes 1 / 9.6 s: at 30 fps and the 1.5 margin a
    # stroke of 12 px may run 5.8 px per frame (12 px over 9 frames is a sender's pace, over
    # 2 frames a passer-by's jitter).
    assert _probes_on_two_cross_strokes(9, MBCDecoderConfig()) == 1
    assert _probes_on_two_cross_strokes(2, MBCDecoderConfig()) == 0
    assert _probes_on_two_cross_strokes(2, MBCDecoderConfig(probe_speed_margin=0.0)) == 1


def test_closing_cross_from_its_last_strokes() -> None:
    dec, lock = _locked("closing")
    events: list = []
    # A passer-by merged the first three strokes into one long stroke, then down, up,
    # right, left of d each end at the centre.
    p = np.array([0.0, -D])
    dec._on_stroke(_line(p, p + (3 * D, 0.0), 0, 30), events)
    p = np.zeros(2)
    for k, (ux, uy) in enumerate(CROSS_DIRECTIONS[3:]):
        q = p + D * np.array([ux, uy])
        dec._on_stroke(_line(p, q, 40 + 14 * k), events)
        p = q
    assert [type(e) for e in events] == [Toggle] and not events[0].info["opens"]
    assert dec._lock is None


def test_up_right_left_after_the_lead_out_close() -> None:
    dec, lock = _locked("closing")
    events: list = []
    p = np.array([0.0, D])
    for k, (ux, uy) in enumerate(CROSS_DIRECTIONS[4:]):
        q = p + D * np.array([ux, uy])
        dec._on_stroke(_line(p, q, 14 * k), events)
        p = q
    assert [type(e) for e in events] == [Toggle] and dec._lock is None


@pytest.mark.parametrize("partial", [5, 0])
def test_a_closing_cross_without_its_up_stroke_closes(partial: int) -> None:
    # M12 at 4 m, 2 lanes: a passer-by hid the closing cross's up stroke, so its last three
    # strokes (up, right, left) are not all there; the other six are.
    dec = MBCDecoder(MBCDecoderConfig(partial_cross_min_strokes=partial))
    dec._shape = (480, 640)
    lock = dec._make_lock(1, np.array([320.0, 240.0]), D, 4.0)
    lock.phase = "closing"
    dec._lock = lock
    events: list = []
    p = np.array([0.0, -D])
    for k, (ux, uy) in enumerate(CROSS_DIRECTIONS):
        q = p + D * np.array([ux, uy])
        if k != 4:
            dec._on_stroke(_line(p, q, 14 * k), events)
        p = q
    if partial:
        assert [type(e) for e in events] == [Toggle] and not events[0].info["opens"]
        assert dec._lock is None
    else:
        assert events == [] and dec._lock is lock


def test_two_strokes_do_not_close() -> None:
    dec, lock = _locked("closing")
    events: list = []
    p = np.zeros(2) + (0.0, D)
    for k, (ux, uy) in enumerate(CROSS_DIRECTIONS[5:]):
        q = p + D * np.array([ux, uy])
        dec._on_stroke(_line(p, q, 14 * k), events)
        p = q
    assert events == [] and dec._lock is lock


def _after_a_false_lead_out(dec: MBCDecoder, lock: object, arcs: int,
                            events: list) -> int:
    """The rest of a message read in the closing phase (a stroke right after a hole in the
    video looked like the lead-out): ``arcs`` 2-LVU arcs back and forth on the circle, then
    the real lead-out to the cross's top tip. Returns the next frame."""
    r, unit = lock.radius, lock.unit
    a, f = 0.0, 0
    for k in range(arcs):
        sweep = (2 * unit / r) * (1 if k % 2 == 0 else -1)
        dec._on_stroke(_arc(np.zeros(2), r, a, sweep, f), events)
        a, f = a + sweep, f + 34
    start = r * np.array([np.cos(a), np.sin(a)])
    dec._on_stroke(_line(start, np.array([0.0, -D]), f, 20), events)
    return f + 24


@pytest.mark.parametrize("arcs", [7, 4])
def test_a_closing_cross_after_the_rest_of_the_message_still_closes(arcs: int) -> None:
    # The hole fault test's seed-12 key: seven symbols, the lead-out, then the cross. The
    # closing phase once gave up on the cross's first stroke (7 + max_junk strokes) and the
    # search took its other six for an opening cross: a wrong session.
    dec, lock = _locked("closing")
    events: list = []
    f = _after_a_false_lead_out(dec, lock, arcs, events)
    assert events == [] and dec._lock is lock
    p = np.array([0.0, -D])
    for k, (ux, uy) in enumerate(CROSS_DIRECTIONS):
        q = p + D * np.array([ux, uy])
        dec._on_stroke(_line(p, q, f + 14 * k), events)
        p = q
    assert [type(e) for e in events] == [Toggle] and not events[0].info["opens"]
    assert dec._lock is None


def test_a_closing_phase_that_sees_no_cross_still_gives_up() -> None:
    # Strokes that run like no cross's first ones end the session as before: the rule waits
    # only while a cross is being drawn.
    dec, lock = _locked("closing")
    events: list = []
    _after_a_false_lead_out(dec, lock, 8, events)  # the ninth stroke: R long, no cross's
    assert [type(e) for e in events] == [SignalLost] and dec._lock is None
    assert "closing ToggleCommunications not recognised" in events[0].reason


def test_a_lead_in_cut_short_is_joined_with_its_rest() -> None:
    dec, lock = _locked("lead_in")
    unit = lock.unit
    events: list = []
    r = lock.radius
    dec._on_stroke(_line(np.zeros(2), np.array([0.4 * r, 0.0]), 0), events)
    assert events == [] and lock.phase == "lead_in"
    dec._on_stroke(_line(np.array([0.42 * r, 0.0]), np.array([r, 0.0]), 14), events)
    assert events == [] and lock.phase == "symbols"
    assert [x["kind"] for x in dec.trace()] == ["lead_in"]
    assert dec.trace()[0]["rho_px"] == pytest.approx(r, rel=0.05)
    # A pieced lead-in does not calibrate one LVU (a gap of unknown motion is inside it).
    assert lock.unit == unit


def test_a_short_inward_stroke_is_not_the_lead_out() -> None:
    dec, lock = _locked("symbols")
    events: list = []
    r = lock.radius
    lock.marks.append((np.array([r, 0.0]), lock.unit))  # one symbol already read
    # From the circle 0.45 R inwards: ends inside lead_out_radius but far from the top tip.
    dec._on_stroke(_line(np.array([r, 0.0]), np.array([0.55 * r, 0.0]), 0), events)
    assert lock.phase == "symbols" and [x["kind"] for x in dec.trace()] == ["junk"]
    # The real lead-out: from the circle to the cross's top tip (0, -d).
    dec._on_stroke(_line(np.array([r, 0.0]), np.array([0.0, -D]), 20), events)
    assert lock.phase == "closing" and dec.trace()[-1]["kind"] == "lead_out"


def _junk_then(dec: MBCDecoder, lock: object) -> list:
    """One symbol read, then a junk stroke (from the circle 0.45 R inwards)."""
    r = lock.radius
    lock.marks.append((np.array([r, 0.0]), lock.unit))
    events: list = []
    dec._on_stroke(_line(np.array([r, 0.0]), np.array([0.55 * r, 0.0]), 0), events)
    assert lock.phase == "symbols" and [x["kind"] for x in dec.trace()] == ["junk"]
    return events


@pytest.mark.parametrize("watch", [True, False])
def test_a_closing_cross_after_a_misread_lead_out_closes(watch: bool) -> None:
    # At 5 m the lead-out read as junk and the closing cross's strokes as seven 1-LVU
    # symbols (M06, 2 lanes): the session never closed.
    dec, lock = _locked("symbols")
    dec.cfg = replace(dec.cfg, closing_watch=watch)
    events = _junk_then(dec, lock)
    p = np.array([0.0, -D])
    for k, (ux, uy) in enumerate(CROSS_DIRECTIONS):
        q = p + D * np.array([ux, uy])
        dec._on_stroke(_line(p, q, 20 + 14 * k), events)
        p = q
        if dec._lock is None:
            break
    if watch:
        assert [type(e) for e in events] == [Toggle] and not events[0].info["opens"]
        assert dec._lock is None
        assert [x["kind"] for x in dec.trace()] == ["junk"] + ["cross"] * 7
    else:  # read one by one, the cross's strokes are junk: the session is dropped
        assert Toggle not in [type(e) for e in events] and dec._lock is None


def test_an_arc_after_junk_is_read_at_once() -> None:
    dec, lock = _locked("symbols")
    events = _junk_then(dec, lock)
    r, unit = lock.radius, lock.unit
    dec._on_stroke(_arc(np.zeros(2), r, 0.0, 2 * unit / r, 20), events)
    assert [e.lvu for e in events if isinstance(e, Symbol)] == [2]
    assert lock.watch is None and dec._lock is lock


def test_no_lead_out_before_the_first_symbol() -> None:
    # Measured at 5 m (M07): the first arc (3 LVU) after the lead-in, its vertical flow
    # read at about half, ended inside lead_out_radius near the cross's top tip, straight
    # enough (0.94) to pass for the lead-out. No session ends before its first symbol.
    dec, lock = _locked("symbols")
    r = lock.radius
    measured = np.array([[11.1, 0.4], [10.7, -0.6], [10.2, -1.9], [9.3, -2.8], [8.1, -3.7],
                         [6.9, -4.5], [5.4, -5.2], [3.7, -5.6], [2.1, -6.0], [0.4, -6.4],
                         [-1.2, -6.6]])
    pts = measured * (r / 11.2)
    d = pts[-1] - pts[0]
    s = Stroke(frame_start=0, frame_end=31, t_start=0.0, t_end=31 / 30,
               rho=float(np.hypot(*d)) / 0.94, dx=float(d[0]), dy=float(d[1]), points=pts)
    assert np.hypot(*pts[-1]) < 0.62 * r and dec._is_lead_out(lock, s)
    events: list = []
    dec._on_stroke(s, events)
    assert lock.phase == "symbols" and [type(e) for e in events] == [Symbol]
    assert dec.trace()[-1]["kind"] == "arc"


def _arc(centre: np.ndarray, radius: float, a0: float, sweep: float, f: int) -> Stroke:
    a = np.linspace(a0, a0 + sweep, 30)
    pts = centre + radius * np.stack([np.cos(a), np.sin(a)], axis=1)
    d = pts[-1] - pts[0]
    rho = float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
    return Stroke(frame_start=f, frame_end=f + 29, t_start=f / 30, t_end=(f + 29) / 30,
                  rho=rho, dx=float(d[0]), dy=float(d[1]), points=pts)


def test_fit_circle_finds_the_centre_of_an_arc_and_rejects_a_line() -> None:
    c = np.array([3.0, -2.0])
    arc = _arc(c, 36.0, 0.3, 1.5, 0)
    assert fit_circle(arc.points, 36.0) == pytest.approx(c, abs=0.05)
    line = np.linspace((36.0, 0.0), (10.0, 0.0), 20)
    centre = fit_circle(line, 36.0)
    assert centre is None or np.hypot(*centre) > 18.0


def test_an_arc_off_the_assumed_circle_is_re_anchored() -> None:
    dec, lock = _locked("symbols")
    r, unit = lock.radius, lock.unit
    # The lead-in's direction was misread: the sender really circles a centre 0.45 R away.
    true_centre = np.array([0.42 * r, 0.15 * r])
    events: list = []
    first = _arc(true_centre, r, 0.2, 3 * unit / r, 0)
    lock.pos = first.stop.copy()  # the decoder integrates the position frame by frame
    dec._on_stroke(first, events)
    assert [e.lvu for e in events] == [3]
    # Positions are now relative to the true circle's centre: the sender is on it.
    assert lock.pos == pytest.approx(first.stop - true_centre, abs=0.05)
    # The next arc, continuing on the true circle in the new frame, fits directly.
    nxt = _arc(np.zeros(2), r, 0.2 + 3 * unit / r, -unit / r, 40)
    dec._on_stroke(nxt, events)
    # (A 1-LVU arc along an axis may be the closing cross's first stroke: its symbol is
    # held until the next stroke shows it is not.)
    assert [e.lvu for e in events + lock.watch_events] == [3, 1]


def test_a_curved_stroke_drifting_inwards_is_an_arc_not_the_lead_out() -> None:
    dec, lock = _locked("symbols")
    r, unit = lock.radius, lock.unit
    # A 3-LVU arc (chord / path 0.91) on a circle whose centre the integrated position has
    # lost by 0.55 R: it ends inside lead_out_radius, near the cross's top tip.
    true_centre = np.array([0.2 * r, -0.51 * r])
    a0 = 0.45
    arc = _arc(true_centre, r, a0, 3 * unit / r, 0)
    assert np.hypot(*arc.stop) / r < MBCDecoderConfig().lead_out_radius
    lock.pos = arc.stop.copy()
    events: list = []
    dec._on_stroke(arc, events)
    assert [e.lvu for e in events] == [3] and lock.phase == "symbols"
    # A straight stroke from the circle to the top tip is still the lead-out.
    start = lock.pos.copy()
    dec._on_stroke(_line(start, np.array([0.0, -D]), 40), events)
    assert lock.phase == "closing"


def test_the_rim_of_a_fast_passer_by_is_left_out_of_the_window() -> None:
    """DIS smears a passer-by's flow over its edge, slower than the passer-by itself: below
    the sender's speed cap. Pixels within intruder_margin of the fast region go; the sender
    and isolated fast specks (noise) stay."""
    dec = MBCDecoder(MBCDecoderConfig(intruder_margin=2))
    flow = np.zeros((40, 40, 2), np.float32)
    flow[5:35, 25:40, 0] = 3.0   # a person walking right, 3 px/frame
    flow[5:35, 23:25, 0] = 0.6   # its smeared rim, under the 1 px/frame cap
    flow[18:22, 8:12, 1] = 0.5   # the sender, moving down
    flow[2, 2, 0] = 2.0          # a noise speck, fast
    gate = (np.hypot(flow[..., 0], flow[..., 1]) > 0).astype(np.uint8)
    kept, intruded = dec._drop_intruders(cv2.magnitude(flow[..., 0], flow[..., 1]), gate, 1.0)
    assert intruded  # 450 px faster than the cap: a passer-by
    assert kept[18:22, 8:12].all()                  # the sender
    assert not kept[5:35, 23:25].any()              # the rim
    assert kept[2, 2] == 1                          # a speck is not a passer-by
    # Off: the gate is untouched.
    off = MBCDecoder(MBCDecoderConfig(intruder_margin=0))
    assert off._intruder_kernel is None


def test_a_symbol_cut_by_a_false_stop_is_joined_but_a_reversal_is_not() -> None:
    dec, lock = _locked("symbols")
    r, unit = lock.radius, lock.unit
    events: list = []
    # 2 LVU counter-clockwise (image axes), cut after 0.45 LVU by a false stop.
    a0, a1, a2 = 0.2, 0.2 + 0.45 * unit / r, 0.2 + 2.0 * unit / r
    dec._on_stroke(_arc(np.zeros(2), r, a0, a1 - a0, 0), events)
    assert events == []  # held back: it may be a piece
    dec._on_stroke(_arc(np.zeros(2), r, a1, a2 - a1, 32), events)
    assert [e.lvu for e in events] == [2]
    # The next symbol reverses: a short one is still a symbol of its own.
    dec._on_stroke(_arc(np.zeros(2), r, a2, -0.5 * unit / r, 64), events)
    assert [e.lvu for e in events] == [2]
    dec._on_stroke(_arc(np.zeros(2), r, a2 - 0.5 * unit / r, 1.0 * unit / r, 96), events)
    assert [e.lvu for e in events] == [2, 1, 1]


def test_a_held_piece_is_not_lost_at_the_lead_out_or_the_end() -> None:
    dec, lock = _locked("symbols")
    r, unit = lock.radius, lock.unit
    lock.marks.append((np.array([r, 0.0]), unit))
    events: list = []
    dec._on_stroke(_arc(np.zeros(2), r, -1.2, 0.5 * unit / r, 0), events)
    assert events == []
    dec._on_stroke(_line(lock.pos * 0 + r * np.array([np.cos(-1.2 + 0.5 * unit / r),
                                                      np.sin(-1.2 + 0.5 * unit / r)]),
                         np.array([0.0, -D]), 40), events)
    assert [type(e) for e in events] == [Symbol] and lock.phase == "closing"
    dec2, lock2 = _locked("symbols")
    dec2._on_stroke(_arc(np.zeros(2), lock2.radius, 0.0, 0.5 * lock2.unit / lock2.radius, 0),
                    [])
    assert [type(e).__name__ for e in dec2.finish()] == ["Symbol", "SignalLost"]


def test_a_lead_out_read_short_is_still_the_lead_out() -> None:
    # Measured at 4 m, dim, LED masked: the lead-out from the circle's top read 0.72 of
    # the way to the cross's top tip (6.8 px of 9.6, R 14.2).
    dec, lock = _locked("symbols")
    r = lock.radius
    lock.marks.append((np.array([0.0, -r]), lock.unit))
    k = r / 14.2
    start, stop = np.array([2.6, -13.9]) * k, np.array([1.3, -7.3]) * k
    s = _line(start, stop, 0)
    events: list = []
    dec._on_stroke(s, events)
    assert lock.phase == "closing" and dec.trace()[-1]["kind"] == "lead_out"


def test_a_session_with_passers_by_behind_the_window_decodes() -> None:
    # M05 at 3 m, 2 lanes, seed 7058: one person passes right behind the sender during
    # the cross (frames ~61-113), another during the symbols (~205-254). The probe's
    # window sees the cross only once the passer-by's smeared rim is left out and the
    # sender is measured by its median flow while the passer-by is there; "peak" alone
    # read no cross (measured).
    lvus = [3, 2, 1, 1, 1, 1]
    scene = Scene(encode(lvus), distance=3.0, lighting="nominal", distractors=2, seed=7058)
    assert any(c.crosses_window and not c.in_front for c in scene.crossings)
    dec = MBCDecoder()
    events: list = []
    for index, t, frame in scene.frames():
        events += dec.process(cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY), t, index)
    events += dec.finish()
    assert [type(e).__name__ for e in events] == ["Toggle"] + ["Symbol"] * 6 + ["Toggle"]
    assert [e.lvu for e in events if isinstance(e, Symbol)] == lvus


def test_the_unit_is_corrected_by_the_arcs_already_read() -> None:
    # Measured at 5 m dim: 1s read 0.77, 2s 1.80 while 3, 4, 5 read right; at 3 m the unit
    # was 7 % small and the 11 read 11.57. Here: measured = 1.07 * LVU - 0.25.
    dec, lock = _locked("symbols")
    r, unit = lock.radius, lock.unit
    events: list = []
    a, sign = 0.0, 1.0
    for f, lvu in enumerate([3, 4, 2, 1, 1, 2, 2, 1, 11, 5]):
        sweep = sign * (1.07 * lvu - 0.25) * unit / r
        dec._on_stroke(_arc(np.zeros(2), r, a, sweep, 40 * f), events)
        a, sign = a + sweep, -sign
    raws = [e.raw for e in events]
    assert [e.lvu for e in events] == [3, 4, 2, 1, 1, 2, 2, 1, 11, 5]
    # The fit leans on the prior (gain 1, offset 0) until the arcs outweigh it: the 11
    # reads 11.16, not 11.52.
    assert all(abs(x - round(x)) < 0.2 for x in raws[4:])
    assert lock.gain == pytest.approx(1.07, abs=0.02)
    # Without the calibration the same arcs misread the 11 (11.52 LVU).
    dec, lock = _locked("symbols")
    dec.cfg = MBCDecoderConfig(arc_gain_limit=0.0, duration_weight=0.0)
    events = []
    a, sign = 0.0, 1.0
    for f, lvu in enumerate([3, 4, 2, 1, 1, 2, 2, 1, 11, 5]):
        sweep = sign * (1.07 * lvu - 0.25) * unit / r
        dec._on_stroke(_arc(np.zeros(2), r, a, sweep, 40 * f), events)
        a, sign = a + sweep, -sign
    assert [e.lvu for e in events][8] == 12


@pytest.mark.parametrize(("measured", "want"), [
    # M02 at 5 m dim (hybrid bench, motion alone), as measured in LVU of the cross's unit:
    # plain least squares over its 1s and 2s gave gain 0.93, and the 8 read 8.7 -> 9.
    ([1.91, 1.91, 0.93, 1.84, 0.91, 1.81, 8.08], [2, 2, 1, 2, 1, 2, 8]),
    # M08 at 5 m dim: one arc read before the 5; the old fit waited for two arcs of >= 2
    # LVU or three arcs, and the 5 read 5.62 -> 6.
    ([3.27, 5.62], [3, 5]),
])
def test_the_calibration_leans_on_its_prior_and_starts_from_the_first_arc(
        measured: list[float], want: list[int]) -> None:
    dec, lock = _locked("symbols")
    r, unit = lock.radius, lock.unit
    events: list = []
    a, sign = 0.0, 1.0
    for f, m in enumerate(measured):
        sweep = sign * m * unit / r
        dec._on_stroke(_arc(np.zeros(2), r, a, sweep, 40 * f), events)
        a, sign = a + sweep, -sign
    assert [e.lvu for e in events] == want
    # The trace keeps each arc as measured, before the calibration (for offline replays).
    arcs = [rec["measured_lvu"] for rec in dec.trace() if rec["kind"] == "arc"]
    assert arcs == pytest.approx(measured, abs=0.01)


@pytest.mark.parametrize("drift_rule", [True, False])
def test_an_arc_that_drifted_inwards_is_a_symbol_not_junk(
        drift_rule: bool, monkeypatch: pytest.MonkeyPatch) -> None:
    # M02's last 3 LVU at 4 m dim under the masked LED ran from 1.0 R to 0.53 R: it ends
    # inside the lead-out radius but nowhere near the cross's top tip, so it is not the
    # lead-out, and it was barely curved (0.94); it lies on a circle of R whose centre is
    # 0.48 R off the assumed one. Here a 2-LVU arc (0.96) on such a circle, from 1.0 R
    # to 0.57 R.
    if not drift_rule:
        monkeypatch.setattr(decoder_module, "_INWARD_ARC_STRAIGHTNESS", 0.0)
    dec, lock = _locked("symbols")
    r, unit = lock.radius, lock.unit
    events: list = []
    # One symbol first, the other way round (the sender reverses at every symbol; without
    # the rule the drifted arc is junk only if it runs on the same way: one that reverses
    # is rescued, read from its duration).
    way = -1.0 if drift_rule else 1.0
    dec._on_stroke(_arc(np.zeros(2), r, 0.0, way * 3 * unit / r, 0), events)
    centre = 0.48 * r * np.array([np.cos(5.236), np.sin(5.236)])
    drifted = _arc(centre, r, 0.7505, 2 * unit / r, 40)
    assert np.hypot(*drifted.stop) / r < dec.cfg.lead_out_radius
    assert dec.cfg.arc_max_straightness < drifted.straightness < 0.97
    lock.pos = drifted.points[0].copy()
    dec._on_stroke(drifted, events)
    symbols = [e.lvu for e in events if isinstance(e, Symbol)]
    if drift_rule:
        # It ran inwards like the lead-out: its symbol waits in case the closing cross
        # follows. The sender goes on round the (re-anchored) circle: a 1-LVU arc, straight
        # and about d long along one of the cross's directions, may still be its start,
        # a 2-LVU arc is not, and all three symbols come out in order.
        assert symbols == [3] and lock.junk == 0 and lock.watch == []
        a = 0.7505 + 2 * unit / r
        dec._on_stroke(_arc(np.zeros(2), r, a, -unit / r, 80), events)
        dec._on_stroke(_arc(np.zeros(2), r, a - unit / r, 2 * unit / r, 120), events)
        assert [e.lvu for e in events if isinstance(e, Symbol)] == [3, 2, 1, 2]
        assert lock.watch is None
    else:
        assert symbols == [3] and lock.junk == 1


@pytest.mark.parametrize("rule", [True, False])
def test_a_long_arc_misread_long_is_a_symbol_not_junk(rule: bool) -> None:
    dec, lock = _locked("symbols")
    # What is read of the stroke is its path (25 % long: 10 LVU); the angle it swept
    # about the centre, off the circle, says less.
    dec.cfg = replace(dec.cfg, arc_reading="path")
    if not rule:
        dec.cfg = replace(dec.cfg, arc_fit_rms=0.0, max_rescued_arcs=0)
    r, unit = lock.radius, lock.unit
    # An 8-LVU arc whose flow read 25 % long (dim light at 5 m): the integrated path
    # leaves the circle, too far for a re-anchor (RMS 0.1 R), but it is curved like an arc.
    true = _arc(np.zeros(2), r, 0.3, 8 * unit / r, 0)
    start = true.points[0]
    pts = start + 1.25 * (true.points - start)
    d = pts[-1] - pts[0]
    long = Stroke(frame_start=0, frame_end=29, t_start=0.0, t_end=29 / 30,
                  rho=1.25 * true.rho, dx=float(d[0]), dy=float(d[1]), points=pts)
    assert fit_circle(pts, r) is None  # no re-anchor
    lock.pos = pts[-1].copy()
    events: list = []
    dec._on_stroke(long, events)
    if rule:
        assert [type(e) for e in events] == [Symbol] and events[0].lvu == 10
        assert np.hypot(*lock.pos) == pytest.approx(r)  # back on the circle
    else:
        assert events == [] and dec.trace()[-1]["kind"] == "junk"


def _spoilt(lock: object, a0: float, sweep: float, lvu: int, f: int) -> Stroke:
    """An arc of ``sweep`` rad from angle ``a0`` whose path a passer-by bent off the
    circle (wobbling radially by up to 0.6 R), taking as long as ``lvu`` LVU take."""
    r = lock.radius
    a = np.linspace(a0, a0 + sweep, 30)
    wobble = 1.0 + 0.6 * np.sin(np.linspace(0.0, 3.0 * np.pi, 30))
    pts = r * wobble[:, None] * np.stack([np.cos(a), np.sin(a)], axis=1)
    frames = int(round(30 * (lock.rate * lvu + lock.slow_ends)))
    d = pts[-1] - pts[0]
    rho = float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
    return Stroke(frame_start=f, frame_end=f + frames, t_start=f / 30,
                  t_end=(f + frames) / 30, rho=rho, dx=float(d[0]), dy=float(d[1]),
                  points=pts)


@pytest.mark.parametrize("reverses", [True, False])
def test_a_spoilt_arc_that_reverses_is_read_from_its_duration(reverses: bool) -> None:
    dec = MBCDecoder()  # arcs read from their duration too (the default)
    dec._shape = (480, 640)
    lock = dec._make_lock(1, np.array([320.0, 240.0]), D, 4.0)
    lock.phase = "symbols"
    dec._lock = lock
    r, unit = lock.radius, lock.unit
    events: list = []
    # a clean 2-LVU arc, then a 3-LVU one whose path wobbles off the circle: it fits
    # neither the circle nor the lead-out
    first = _arc(np.zeros(2), r, 0.3, 2 * unit / r, 0)
    first = replace(first, t_end=first.t_start + lock.rate * 2 + lock.slow_ends)
    lock.pos = first.points[-1].copy()
    dec._on_stroke(first, events)
    assert [e.lvu for e in events] == [2]
    a1 = 0.3 + 2 * unit / r
    sweep = -3 * unit / r if reverses else 3 * unit / r
    spoilt = _spoilt(lock, a1, sweep, 3, 40)
    assert fit_circle(spoilt.points, r, 0.25) is None
    lock.pos = spoilt.points[-1].copy()
    dec._on_stroke(spoilt, events)
    if reverses:
        # the sender reversed, as it does at every symbol: the clock reads the arc
        assert [e.lvu for e in events] == [2, 3] and lock.junk == 0
        assert events[1].confidence <= dec.cfg.rescue_confidence < 0.5
        assert dec.trace()[-1]["kind"] == "rescued"
        assert len(lock.timings) == 1  # the rescued arc fits nothing
    else:
        # the same way round as the arc before: not a symbol of its own
        assert [e.lvu for e in events] == [2] and lock.junk == 1
        assert dec.trace()[-1]["kind"] == "junk"


def _tentative() -> tuple[MBCDecoder, object, list]:
    """A decoder in a session opened tentatively on a partial cross (its Toggle held)."""
    dec, lock = _locked("lead_in")
    lock.tentative = True
    lock.trace_mark = len(dec._trace)
    lock.held.append(Toggle(t=0.0, frame=0, channel="mbc", info={"opens": True}))
    return dec, lock, []


def _step(dec: MBCDecoder, lock: object, stroke: Stroke, events: list) -> None:
    """What ``process`` does with a stroke of a tentative session."""
    if not lock.tentative:
        dec._on_stroke(stroke, events)
        return
    out: list = []
    dec._on_stroke(stroke, out)
    dec._settle(lock, out, events)


def _tentative_with_one_symbol() -> tuple[MBCDecoder, object, list]:
    """A tentative session after its lead-in and a first arc of 2 LVU."""
    dec, lock, events = _tentative()
    r, unit = lock.radius, lock.unit
    _step(dec, lock, _line(np.zeros(2), np.array([r, 0.0]), 0, 20), events)
    lock.pos = np.array([r, 0.0])
    _step(dec, lock, _arc(np.zeros(2), r, 0.0, -2 * unit / r, 30), events)
    return dec, lock, events


def test_a_tentative_session_is_confirmed_by_its_symbols() -> None:
    dec, lock, events = _tentative_with_one_symbol()
    r, unit = lock.radius, lock.unit
    assert events == [] and lock.tentative  # one symbol: not yet
    _step(dec, lock, _arc(np.zeros(2), r, -2 * unit / r, unit / r, 70), events)
    # Confirmed: the held Toggle first, then both symbols, in order.
    assert [type(e) for e in events] == [Toggle, Symbol, Symbol]
    assert [e.lvu for e in events[1:]] == [2, 1]
    assert not lock.tentative and dec._lock is lock
    _step(dec, lock, _arc(np.zeros(2), r, -unit / r, -3 * unit / r, 110), events)
    assert [e.lvu for e in events[1:]] == [2, 1, 3]  # a confirmed session goes on as usual


def test_a_tentative_session_that_reads_junk_is_dropped_unseen() -> None:
    dec, lock, events = _tentative_with_one_symbol()
    r = lock.radius
    # A straight stroke across the window: neither an arc nor the lead-out.
    _step(dec, lock, _line(np.array([r, 0.0]), np.array([-r, 0.3 * r]), 70), events)
    assert events == [] and dec._lock is None and dec.tentative_dropped == 1
    assert dec.trace() == []  # its strokes went with it


def test_a_tentative_session_at_the_end_of_the_stream_leaves_no_error() -> None:
    dec, lock, events = _tentative()
    dec._last_t = 1.0
    assert dec.finish() == [] and dec._lock is None
    # A session opened on a whole cross is still reported lost.
    dec, lock = _locked("lead_in")
    dec._last_t = 1.0
    assert [type(e) for e in dec.finish()] == [SignalLost]


def _grey_frames(scene: Scene, last: int | None = None) -> list:
    """The scene's frames (up to frame ``last``), rendered once and made grey as the decoder
    makes them: a test that decodes a scene several ways renders it only once."""
    frames = []
    for index, t, frame in scene.frames():
        frames.append((index, t, cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)))
        if last is not None and index >= last:
            break
    return frames


def _decode_until(scene: Scene | list, last: int, **options: object) -> list:
    """(frame at which the decoder returned it, event) pairs."""
    dec = MBCDecoder(MBCDecoderConfig(**options))
    events: list = []
    for index, t, frame in scene.frames() if isinstance(scene, Scene) else scene:
        events += [(index, e) for e in dec.process(frame, t, index)]
        if index >= last:
            break
    return events


def test_a_cross_a_passer_by_spoiled_opens_a_tentative_session_that_the_arcs_confirm() -> None:
    # The MBC bench's M11 at 3 m, 2 lanes: a person behind the sender spoils the cross's
    # third stroke (the right one), so no seven strokes fit; the other six do. (Session 10
    # used M01 at 3 m, whose probe window, sized like the search's since session 11, now
    # leaves the passer-by out and sees the whole cross.)
    lvus = [4, 2, 1, 2, 1, 1, 1, 11, 3]
    scene = Scene(encode(lvus), distance=3.0, lighting="nominal", distractors=2, seed=10210)
    truth = scene.ground_truth()
    last = truth.shifts[3]["frame_end"] + 5
    frames = _grey_frames(scene, last)
    # Measured by the blob's flow alone (the tool's corners see this cross whole).
    assert not [e for e in _decode_until(frames, last, partial_cross_min_strokes=0,
                                         tool_track="off")
                if isinstance(e, Toggle)], "a whole cross is seen now: pick a harder scene"
    returned = _decode_until(frames, last, tool_track="off")
    events = [e for _, e in returned]
    toggle = events[0]
    assert isinstance(toggle, Toggle) and toggle.info["opens"]
    assert len(toggle.info["cross_strokes"]) >= 5
    # Held until the second symbol, then returned together with it.
    assert returned[0][0] == returned[2][0] >= events[2].frame_end
    assert toggle.info["d_px"] == pytest.approx(truth.d_px, rel=0.2)
    assert [e.lvu for e in events if isinstance(e, Symbol)] == lvus[:4]


def test_a_cross_seen_only_in_the_buffer_opens_the_session_at_its_end() -> None:
    # The MBC bench's M13 at 5 m, 2 lanes: the search's tracks break on the cross; one
    # looks like its last strokes only on the first arcs, and the probe it opens finds the
    # whole cross in the buffered frames. The session catches up on the frames after it.
    lvus = [3, 1, 1, 1, 1, 1, 2, 2, 1, 1, 1, 2, 1, 2, 3, 2, 1, 1, 1, 1]
    scene = Scene(encode(lvus), distance=5.0, lighting="nominal", distractors=2, seed=12258)
    truth = scene.ground_truth()
    cross = truth.toggles[0]
    returned = _decode_until(scene, truth.shifts[4]["frame_end"] + 5)
    events = [e for _, e in returned]
    toggle = events[0]
    assert isinstance(toggle, Toggle) and toggle.info["opens"]
    assert abs(toggle.frame - cross["frame_end"]) <= 3  # stamped at the cross, not later
    # Returned a second after the cross ended: found in the buffered frames. The session
    # measured those after it (the lead-in), or its first symbol would not be read right.
    assert returned[0][0] > cross["frame_end"] + 15
    assert [e.lvu for e in events if isinstance(e, Symbol)] == lvus[:5]


def _decode_all(scene: Scene | list, **options: object) -> list:
    dec = MBCDecoder(MBCDecoderConfig(**options))
    events: list = []
    for index, t, frame in scene.frames() if isinstance(scene, Scene) else scene:
        events += [(index, e) for e in dec.process(frame, t, index)]
    return events + [(None, e) for e in dec.finish()]


M05_LVUS = [3, 2, 1, 1, 1, 1]


@pytest.fixture(scope="module")
def m05_at_3m() -> tuple[object, list]:
    """The MBC bench's M05 at 3 m, 2 lanes (seed 4090): its ground truth and grey frames,
    shared by the two tests that decode it."""
    scene = Scene(encode(M05_LVUS), distance=3.0, lighting="nominal", distractors=2,
                  seed=4090)
    return scene.ground_truth(), _grey_frames(scene)


def test_a_session_whose_opening_cross_was_missed_is_read_back_from_its_closing_one(
        m05_at_3m) -> None:
    # The MBC bench's M05 at 3 m, 2 lanes: passers-by spoil the opening cross for the
    # search and its probes; the first cross it sees is the closing one (in-place probes
    # off: they find this sender before its closing cross, see the next test).
    lvus = M05_LVUS
    truth, scene = m05_at_3m
    opening, closing = truth.toggles[0], truth.toggles[-1]
    blind = [e for _, e in _decode_all(scene, lookback_seconds=0, in_place_seconds=0)]
    toggles = [e for e in blind if isinstance(e, Toggle)]
    assert len(toggles) == 1 and toggles[0].frame >= truth.shifts[-1]["frame_end"]
    assert not [e for e in blind if isinstance(e, Symbol)], "pick a scene the search misses"
    returned = _decode_all(scene, in_place_seconds=0)
    events = [e for _, e in returned]
    assert [type(e) for e in events] == [Toggle] + [Symbol] * len(lvus) + [Toggle]
    first, last = events[0], events[-1]
    assert first.info["opens"] and first.info["d_source"] == "lookback"
    assert not last.info["opens"]
    # stamped with their own frames: the session as it was sent...
    assert abs(first.frame - opening["frame_end"]) <= 3
    assert abs(last.frame - closing["frame_end"]) <= 3
    assert [e.lvu for e in events if isinstance(e, Symbol)] == lvus
    # ...and returned all at once, when the closing cross was seen
    assert len({index for index, _ in returned}) == 1
    assert returned[0][0] >= closing["frame_end"]


def test_an_in_place_probe_opens_the_session_whose_crosses_the_search_missed(
        m05_at_3m) -> None:
    # The same scene: the sender's search track never ran like the cross, but it stayed
    # where the sender is and moved like one. Its in-place probe found the opening cross
    # in the buffered frames: the session opens there, long before the closing cross.
    lvus = M05_LVUS
    truth, scene = m05_at_3m
    opening, closing = truth.toggles[0], truth.toggles[-1]
    returned = _decode_all(scene)
    events = [e for _, e in returned]
    assert [type(e) for e in events] == [Toggle] + [Symbol] * len(lvus) + [Toggle]
    first = events[0]
    assert first.info["opens"] and first.info["d_source"] == "in_place"
    assert abs(first.frame - opening["frame_end"]) <= 3
    assert returned[0][0] < closing["frame_start"]  # returned live, not read back
    assert [e.lvu for e in events if isinstance(e, Symbol)] == lvus
    assert first.info["d_px"] == pytest.approx(truth.d_px, rel=0.2)


@pytest.mark.parametrize("limit", [1.45, 0.0])
def test_flow_that_would_carry_the_sender_out_of_its_window_is_refused(
        limit: float, monkeypatch: pytest.MonkeyPatch) -> None:
    # A passer-by's blob taken while the sender dwelt integrated the window's position
    # 210 px away (bench M08 at 2 m, 2 lanes): the sender never leaves its circle.
    dec = MBCDecoder(MBCDecoderConfig(roi_position_limit=limit))
    dec._shape = (480, 640)
    lock = dec._make_lock(1, np.array([320.0, 240.0]), D, 4.0)
    r = lock.radius
    push = np.array([0.3 * r, 0.0])
    monkeypatch.setattr(dec, "_roi_motion", lambda *a, **k: push.copy())
    crop = np.zeros((lock.box[3] - lock.box[1], lock.box[2] - lock.box[0]), np.uint8)
    for k in range(12):
        dec._window_step(lock, crop, k / 30, k)
    if limit:
        assert 1.2 * r <= lock.pos[0] <= limit * r  # stopped at the limit, not beyond
        push[0] = -0.3 * r  # back towards the centre: allowed
        dec._window_step(lock, crop, 0.5, 12)
        assert lock.pos[0] <= (limit - 0.25) * r
    else:
        assert lock.pos[0] == pytest.approx(12 * 0.3 * r)


def test_at_1m_the_tools_spoilt_cross_beats_the_elbows_its_lead_in_opens_the_read_back() -> None:
    # The MBC bench's M05 at 1 m, 2 lanes: passers-by spoil both of the tool's crosses.
    # The elbow's closing cross (a third of the size, in step with the tool's) is whole,
    # and the look-back in the tool's window finds no opening cross, only the lead-in.
    lvus = [3, 2, 1, 1, 1, 1]
    scene = Scene(encode(lvus), distance=1.0, lighting="nominal", distractors=2, seed=4082)
    truth = scene.ground_truth()
    d_true = scene.px_per_m * 0.1 / 3.0
    opening, closing = truth.toggles[0], truth.toggles[-1]
    frames = _grey_frames(scene)
    # Measured by the blob's flow alone (the tool's corners see the opening cross whole).
    # (And without the later checks that find the tool here too: the leader, the probes'
    # speed limit, a session window widened over where the probe saw the sender.)
    blind = [e for _, e in _decode_all(frames, follower_ratio=0.0, lookback_lead_in=False,
                                       tool_track="off", leader_check=False,
                                       probe_speed_margin=0.0, probe_widen=0.0)]
    opens = [e for e in blind if isinstance(e, Toggle) and e.info.get("opens")]
    assert opens and opens[0].info["d_px"] < 0.4 * d_true, "pick a scene read on the elbow"
    assert not [e for e in blind if isinstance(e, Symbol)]
    events = [e for _, e in _decode_all(frames, tool_track="off")]
    assert [type(e) for e in events] == [Toggle] + [Symbol] * len(lvus) + [Toggle]
    first, last = events[0], events[-1]
    assert first.info["opens"] and first.info["d_source"] == "lookback_lead_in"
    assert first.info["d_px"] > 0.7 * d_true  # the tool's cross, not the elbow's
    # opened where the lead-in starts: after the (unseen) opening cross, before the arcs
    assert opening["frame_end"] - 3 <= first.frame < truth.shifts[0]["frame_start"]
    assert abs(last.frame - closing["frame_end"]) <= 3
    assert [e.lvu for e in events if isinstance(e, Symbol)] == lvus


def test_a_larger_partial_cross_in_step_with_a_whole_one_is_the_tools() -> None:
    dec = MBCDecoder(FLOW_ONLY)
    dec._shape = (480, 640)
    small, big = D / 3.0, D
    whole_strokes = [_line(np.zeros(2), small * np.array(e, float), 10 * k)
                     for k, e in enumerate(CROSS_DIRECTIONS)]
    whole = CrossFit(centre=(0.0, 0.0), d=small, residual=0.05,
                     strokes=tuple(whole_strokes))
    numbers = (1, 2, 3, 5, 7)

    def partial(shift_frames: int, d: float) -> CrossFit:
        strokes = [_line(np.zeros(2), d * np.array(CROSS_DIRECTIONS[n - 1], float),
                         10 * (n - 1) + shift_frames) for n in numbers]
        return CrossFit(centre=(0.0, 0.0), d=d, residual=0.1, strokes=tuple(strokes),
                        numbers=numbers)

    def probe(fit: CrossFit) -> object:
        lock = dec._make_lock(2, np.array([320.0, 240.0]), fit.d, 4.0)
        return decoder_module._Probe(lock=lock, track_id=2, size=4.0, min_n_full=0.0,
                                     t_expire=10.0, ready=fit)

    dec._probes = [probe(partial(1, big))]
    assert dec._tool_probe(whole) is dec._probes[0]  # in step, three times larger
    dec._probes = [probe(partial(12, big))]  # its strokes a stroke late: someone else's
    assert dec._tool_probe(whole) is None
    dec._probes = [probe(partial(1, 1.2 * small))]  # not larger enough to be the tool
    assert dec._tool_probe(whole) is None
    dec._probes = [probe(partial(1, big))]
    assert MBCDecoder(MBCDecoderConfig(follower_ratio=0.0))._tool_probe(whole) is None


def test_a_read_back_session_drawing_its_closing_cross_goes_on_live() -> None:
    # The MBC bench's M01 at 4 m, 2 lanes: a cart spoils the opening cross; the search
    # sees the closing cross while its last stroke is still under way. The session read
    # back from the frames before it has every symbol and six strokes of its closing
    # cross: it goes on live and closes when the seventh ends.
    lvus = [2, 1, 1, 2, 1, 2, 6, 1, 1, 2, 1, 1, 2]
    scene = Scene(encode(lvus), distance=4.0, lighting="nominal", distractors=2, seed=14)
    truth = scene.ground_truth()
    opening, closing = truth.toggles[0], truth.toggles[-1]
    frames = _grey_frames(scene)
    # (in-place probes off: this test is about the read-back)
    dropped = [e for _, e in _decode_all(frames, lookback_live_strokes=0, in_place_seconds=0)]
    assert not [e for e in dropped if isinstance(e, Symbol)]
    events = [e for _, e in _decode_all(frames, in_place_seconds=0)]
    assert [type(e) for e in events] == [Toggle] + [Symbol] * len(lvus) + [Toggle]
    assert [e.lvu for e in events if isinstance(e, Symbol)] == lvus
    first, last = events[0], events[-1]
    assert first.info["opens"] and first.frame <= truth.shifts[0]["frame_start"]
    assert first.frame >= opening["frame_start"]
    assert not last.info["opens"] and abs(last.frame - closing["frame_end"]) <= 3
