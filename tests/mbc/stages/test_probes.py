"""Probes: part of a cross proposes a window, the window at full resolution finds the whole."""

from __future__ import annotations

import numpy as np
import pytest
from vbc_mbc.shifts import Stroke
from vbc_mbc.stages.config import SearchConfig, WindowConfig
from vbc_mbc.stages.frames import FrameBuffer
from vbc_mbc.stages.probes import Hypothesis, ProbeSet, explains, hypothesis, whole_cross
from vbc_mbc.stages.search import SearchStage
from vbc_mbc.stages.synthetic import View, session_strokes
from vbc_mbc.toggle import CROSS_POINTS


def _stroke(a, b, f0: int, frames: int = 10) -> Stroke:
    a, b = np.asarray(a, float), np.asarray(b, float)
    pts = np.linspace(a, b, frames + 1)
    dx, dy = b - a
    return Stroke(f0, f0 + frames, f0 / 30.0, (f0 + frames) / 30.0,
                  float(np.hypot(dx, dy)), float(dx), float(dy), pts)


def _cross_strokes(centre, d: float, numbers: range) -> list[Stroke]:
    """Cross strokes ``numbers`` (0-based) of a cross at ``centre`` with stroke ``d``."""
    c = np.asarray(centre, float)
    return [_stroke(c + d * CROSS_POINTS[j], c + d * CROSS_POINTS[j + 1], 15 * j)
            for j in numbers]


@pytest.mark.parametrize("first", range(6))
def test_two_consecutive_cross_strokes_place_the_cross(first):
    strokes = _cross_strokes((200.0, 150.0), 20.0, range(first, first + 2))
    hyp = hypothesis(strokes, np.zeros(2), SearchConfig().cross_params(), 2, 7, 5.0)
    assert hyp is not None
    assert hyp.first == first and hyp.count == 2 and hyp.track_id == 7
    assert hyp.centre == pytest.approx((200.0, 150.0), abs=1e-6)
    assert hyp.d == pytest.approx(20.0)


def test_strokes_that_are_no_part_of_a_cross_propose_nothing():
    params = SearchConfig().cross_params()
    # two strokes the same way (no two consecutive cross strokes do that)
    same = [_stroke((0, 0), (20, 0), 0), _stroke((20, 0), (40, 0), 15)]
    assert hypothesis(same, np.zeros(2), params, 2, 1, 5.0) is None
    # down then left, but one three times the other's length
    unequal = [_stroke((0, 0), (0, 20), 0), _stroke((0, 20), (-60, 20), 15)]
    assert hypothesis(unequal, np.zeros(2), params, 2, 1, 5.0) is None
    # one stroke where two are needed
    assert hypothesis(same[:1], np.zeros(2), params, 2, 1, 5.0) is None


def test_a_probe_on_part_of_the_cross_finds_the_whole_cross(session_clip):
    """A probe placed from two of the cross's strokes (as a broken search track gives them)
    measures the buffered frames and then the live ones, and proposes the whole cross
    where it was drawn."""
    gt = session_clip.truth
    opening = session_clip.segments("tc_open")
    assert len(opening) == 7
    # strokes 3 and 4 (right, down) as the search would have seen them: when they ended,
    # the probe opens, with a centre off by a third of a stroke
    s3, s4 = opening[2], opening[3]
    d = float(gt.d_px)
    centre = (gt.roi_centre_px[0] + d / 3, gt.roi_centre_px[1] - d / 3)
    hyp = Hypothesis(centre=centre, d=d, first=2, count=2, t_start=s3["t_start"],
                     t_end=s4["t_end"], frame_start=s3["frame_start"], track_id=1, size=6.0)
    buffer = FrameBuffer(400)
    probes = ProbeSet(SearchConfig(), WindowConfig(), SearchConfig().cross_params())
    found = []
    for i, t, g in session_clip.grey:
        buffer.push(i, t, g)
        if i == s4["frame_end"] + 2:
            assert probes.propose(hyp, t, 1 / 30.0, g.shape[:2], buffer.since)
            assert not probes.propose(hyp, t, 1 / 30.0, g.shape[:2], buffer.since)  # one there
        if probes.probes:
            cand = probes.update(g, t, i)
            if cand is not None:
                found.append(cand)
    assert len(found) == 1
    cand = found[0]
    assert len(cand.strokes) == 7 and cand.first == 1
    assert abs(cand.frame_end - opening[-1]["frame_end"]) <= 4
    assert abs(cand.d / d - 1.0) < 0.25
    # within the circle's radius (3 d): the look-back's window around it holds the cross
    assert np.hypot(cand.centre[0] - gt.roi_centre_px[0],
                    cand.centre[1] - gt.roi_centre_px[1]) < 3 * d
    probes.reset()
    assert probes.probes == []


def test_a_probe_that_sees_no_cross_expires(crowd_clip):
    """A probe on a crowd (no sender) proposes nothing and is dropped once the rest of
    its cross would have been drawn."""
    hyp = Hypothesis(centre=(160.0, 120.0), d=10.0, first=0, count=2, t_start=1.0, t_end=2.0,
                     frame_start=30, track_id=1, size=6.0)
    buffer = FrameBuffer(400)
    probes = ProbeSet(SearchConfig(), WindowConfig(), SearchConfig().cross_params())
    out = []
    for i, t, g in crowd_clip.grey[:240]:
        buffer.push(i, t, g)
        if i == 60:
            probes.propose(hyp, t, 1 / 30.0, g.shape[:2], buffer.since)
        if probes.probes:
            out.append(probes.update(g, t, i))
    assert not any(out)
    assert probes.probes == [] and probes.opened == 1


def test_the_search_with_probes_still_proposes_the_clean_cross(session_clip):
    buffer = FrameBuffer(400)
    stage = SearchStage(SearchConfig(), buffer.since)
    found = []
    for i, t, g in session_clip.grey:
        buffer.push(i, t, g)
        c = stage.update(g, t, i)
        if c is not None:
            found.append(c)
    assert found
    gt = session_clip.truth
    assert abs(found[0].d / gt.d_px - 1.0) < 0.25
    stage.reset()
    assert stage.probes.probes == []


def test_a_probe_that_missed_the_first_stroke_explains_the_pair_that_began_with_it():
    """The search's pair was strokes 1-2; the probe's window, opened late, saw strokes 2-7
    (their last six): its cross is the pair's by the second stroke's end, and a pair
    drawn a second earlier is not explained by it."""
    cross, _ = session_strokes([2], view=View(distance=3.0), seed=2)
    seen = cross[1:]
    found = whole_cross(seen, SearchConfig().cross_params())
    assert found is not None
    at, fit = found
    assert (at, len(fit.strokes)) == (0, 6)
    d = fit.d
    pair = dict(centre=(320.0, 240.0), d=d, first=0, count=2, frame_start=cross[0].frame_start,
                track_id=1, size=6.0)
    # the search cuts strokes late: its pair began 0.4 s before the window's first move
    hyp = Hypothesis(t_start=seen[0].t_start - 0.4 - cross[0].duration,
                     t_end=seen[0].t_end + 0.05, **pair)
    assert explains(hyp, seen, at, fit, 2.0, 0.3)
    earlier = Hypothesis(t_start=hyp.t_start - 1.0, t_end=hyp.t_end - 1.0, **pair)
    assert not explains(earlier, seen, at, fit, 2.0, 0.3)


@pytest.mark.parametrize("first", [0, 3])
def test_strokes_read_short_far_off_propose_a_probe_sized_for_the_smallest_cross(first):
    """Far off in dim light the search reads the cross's strokes at a third to a half of
    their length (here 1.3 px of a 3.7 px cross, under ``cross_min_d``): a pair of them
    still proposes a probe, sized for a cross of ``cross_min_d`` and centred on the path
    they were measured on; under ``probe_min_d`` (or with no floor given) nothing."""
    cfg = SearchConfig()
    params = cfg.cross_params()
    measured = 1.3
    assert cfg.probe_min_d < measured < params.min_d
    strokes = _cross_strokes((200.0, 150.0), measured, range(first, first + 2))
    hyp = hypothesis(strokes, np.zeros(2), params, 2, 4, 5.0, cfg.probe_length_ratio,
                     cfg.probe_min_d)
    assert hyp is not None and hyp.first == first
    assert hyp.d == pytest.approx(params.min_d)
    assert hyp.centre == pytest.approx((200.0, 150.0), abs=1e-6)
    assert hypothesis(strokes, np.zeros(2), params, 2, 4, 5.0) is None
    tiny = _cross_strokes((200.0, 150.0), 0.5 * cfg.probe_min_d, range(first, first + 2))
    assert hypothesis(tiny, np.zeros(2), params, 2, 4, 5.0, 2.0, cfg.probe_min_d) is None


def test_an_in_place_probe_whose_guess_of_d_is_far_below_the_blob_opens_without_error(
        crowd_clip):
    """A track moving in place whose blob is many times the guessed cross (a small
    ``in_place_d_per_size``, a big blob) asks the probe's window for a blob offset beyond
    ``window.max_blob_offset``'s range: the probe caps it and looks, it does not raise (it
    did: a DecoderConfigError out of ``process`` on a dev clip)."""
    from vbc_mbc.inplace import InPlace
    cfg = SearchConfig(in_place_d_per_size=0.05)
    probes = ProbeSet(cfg, WindowConfig(), cfg.cross_params())
    buffer = FrameBuffer(400)
    for i, t, g in crowd_clip.grey[:90]:
        buffer.push(i, t, g)
    i, t, g = crowd_clip.grey[89]
    ip = InPlace(centre=(160.0, 120.0), extent=60.0, size=40.0, path=200.0)
    # the crowd draws no cross: the middle guess's window stays live
    assert probes.propose_in_place(ip, 3, t, 1 / 30.0, g.shape[:2], buffer.since)
    assert probes.in_place_opened == 1 and len(probes.probes) == 1
    assert probes.probes[0].window.cfg.max_blob_offset == pytest.approx(20.0)
