"""In-place probes and the probe's wider look: where the search's track stays, or where a
probe's guessed centre is further off the tool than a session's window looks for it."""

from __future__ import annotations

import dataclasses
from collections import deque

import numpy as np
from vbc_mbc.inplace import InPlace, InPlaceParams, in_place
from vbc_mbc.stages.config import SearchConfig, WindowConfig
from vbc_mbc.stages.frames import FrameBuffer
from vbc_mbc.stages.probes import Hypothesis, ProbeSet


def _probes() -> ProbeSet:
    return ProbeSet(SearchConfig(), WindowConfig(), SearchConfig().cross_params())


def _run(clip, act_at: int, act, frames: int | None = None) -> tuple[ProbeSet, list]:
    """Feed ``clip`` to a buffer and a probe set; call ``act(probes, t, shape, buffer)`` on
    frame ``act_at``; the candidates the probes proposed."""
    buffer = FrameBuffer(400)
    probes = _probes()
    found = []
    for i, t, g in clip.grey[:frames]:
        buffer.push(i, t, g)
        if i == act_at:
            act(probes, t, g.shape[:2], buffer)
        if probes.probes:
            cand = probes.update(g, t, i)
            if cand is not None:
                found.append(cand)
    return probes, found


def test_a_track_moving_in_place_finds_and_places_the_cross(session_clip):
    """An in-place probe around where the sender's blob stayed (its centre a guess, off by
    a stroke) finds the cross in the buffered frames; the cross is proposed where it was
    drawn, at its size, and the place is not looked at again at once."""
    gt = session_clip.truth
    opening = session_clip.segments("tc_open")
    d = float(gt.d_px)
    guess = (gt.roi_centre_px[0] + d, gt.roi_centre_px[1] + d)
    ip = InPlace(centre=guess, extent=2.0 * d, size=3.0 * d, path=20.0 * d)
    tried = []

    def act(probes, t, shape, buffer):
        tried.append(probes.propose_in_place(ip, 1, t, 1 / 30.0, shape, buffer.since))
        tried.append(probes.propose_in_place(ip, 1, t, 1 / 30.0, shape, buffer.since))

    probes, found = _run(session_clip, opening[-1]["frame_end"] + 10, act)
    assert tried == [True, False] and probes.in_place_opened == 1
    assert len(found) == 1
    cand = found[0]
    assert len(cand.strokes) in (6, 7)
    assert abs(cand.frame_end - opening[-1]["frame_end"]) <= 4
    assert abs(cand.d / d - 1.0) < 0.25
    # placed by its window's measurement: nearer than the guess (the look-back's window
    # around it holds the cross)
    miss = np.hypot(cand.centre[0] - gt.roi_centre_px[0], cand.centre[1] - gt.roi_centre_px[1])
    assert miss < np.hypot(guess[0] - gt.roi_centre_px[0], guess[1] - gt.roi_centre_px[1])


def test_an_in_place_probe_on_a_crowd_proposes_nothing(crowd_clip):
    ip = InPlace(centre=(160.0, 120.0), extent=20.0, size=24.0, path=150.0)

    def act(probes, t, shape, buffer):
        probes.propose_in_place(ip, 1, t, 1 / 30.0, shape, buffer.since)

    probes, found = _run(crowd_clip, 100, act, 240)  # live 4 s: expired by frame 240
    assert found == [] and probes.probes == []


def test_a_probe_guessed_far_off_the_tool_still_finds_the_cross(session_clip):
    """The search places a cross by the arm's blob, whose centroid is not the tool: a
    probe whose centre is off by more than a session's window looks for the sender's
    blob (``window.max_blob_offset`` d), but within its padding, finds the cross."""
    gt = session_clip.truth
    opening = session_clip.segments("tc_open")
    s3, s4 = opening[2], opening[3]
    d = float(gt.d_px)
    off = 1.5 * WindowConfig().max_blob_offset * d / np.sqrt(2)
    centre = (gt.roi_centre_px[0] + off, gt.roi_centre_px[1] + off)
    hyp = Hypothesis(centre=centre, d=d, first=2, count=2, t_start=s3["t_start"],
                     t_end=s4["t_end"], frame_start=s3["frame_start"], track_id=1,
                     size=5.0 * d)

    def act(probes, t, shape, buffer):
        assert probes.propose(hyp, t, 1 / 30.0, shape, buffer.since)

    _, found = _run(session_clip, s4["frame_end"] + 2, act)
    assert len(found) == 1
    assert abs(found[0].frame_end - opening[-1]["frame_end"]) <= 4
    assert abs(found[0].d / d - 1.0) < 0.25


def test_in_place_tells_a_sender_from_a_passer_by():
    """The legacy module, as the search feeds it: blobs circling a place in place, and
    blobs walking across the view."""
    p = InPlaceParams()
    t = np.arange(0, 3.2, 1 / 30.0)
    ang = 2 * np.pi * t / 1.5
    sender = deque((ti, 200 + 10 * np.cos(a), 150 + 10 * np.sin(a), 20.0, 1.5)
                   for ti, a in zip(t, ang, strict=True))
    got = in_place(sender, float(t[-1]), 1 / 30.0, p)
    assert got is not None and np.hypot(got.centre[0] - 200, got.centre[1] - 150) < 5
    walker = deque((ti, 100 + 60 * ti, 150.0, 20.0, 2.0) for ti in t)
    assert in_place(walker, float(t[-1]), 1 / 30.0, p) is None


def _far_probe(clip, config: SearchConfig, off_radii: float, d_scale: float) -> list:
    """The candidates of a pair probe on strokes 3-4 of ``clip``'s opening cross whose
    centre is ``off_radii`` circle radii off the tool and whose d is ``d_scale`` times
    the cross's."""
    gt = clip.truth
    opening = clip.segments("tc_open")
    s3, s4 = opening[2], opening[3]
    off = off_radii * float(gt.r_c_px) / np.sqrt(2)
    hyp = Hypothesis(centre=(gt.roi_centre_px[0] + off, gt.roi_centre_px[1] + off),
                     d=d_scale * float(gt.d_px), first=2, count=2, t_start=s3["t_start"],
                     t_end=s4["t_end"], frame_start=s3["frame_start"], track_id=1,
                     size=float(gt.d_px))
    buffer = FrameBuffer(400)
    probes = ProbeSet(config, WindowConfig(), config.cross_params())
    found = []
    for i, t, g in clip.grey:
        buffer.push(i, t, g)
        if i == s4["frame_end"] + 2:
            assert probes.propose(hyp, t, 1 / 30.0, g.shape[:2], buffer.since)
        if probes.probes:
            cand = probes.update(g, t, i)
            if cand is not None:
                found.append(cand)
    return found


#: The wider look as it was: one more look at the search's d, within the probe's padding.
_ONE_LOOK = dict(probe_wide_reach=0.0, probe_wide_rungs=1, probe_look_around=False)
#: The test clip's cross (320x240 at 1.5 m, d 6.2 px; probed at up to twice that) counted
#: as far off: in search pixels about as small as a cross at 5 m on the bench's 640x480.
_FAR = SearchConfig(probe_far_d=20.0)


def test_a_probe_sized_for_twice_the_cross_finds_it_at_a_smaller_guess(session_clip):
    """Far off the search's d is off by half either way, and a window sized for too large
    a d cuts none of the tool's strokes: the wider look tries smaller guesses of d
    (``probe_wide_rungs``), and the cross is proposed at its own size."""
    d = float(session_clip.truth.d_px)
    one = dataclasses.replace(_FAR, **_ONE_LOOK)
    assert _far_probe(session_clip, one, 1.0, 2.0) == []
    rungs = dataclasses.replace(one, probe_wide_rungs=SearchConfig().probe_wide_rungs)
    found = _far_probe(session_clip, rungs, 1.0, 2.0)
    assert len(found) == 1 and abs(found[0].d / d - 1.0) < 0.25


def test_a_probe_two_radii_off_the_tool_finds_the_cross(session_clip):
    """Far off in dim light the search's blob may be the arm's forearm alone, two circle
    radii from the tool: the wider look reaches ``probe_wide_reach`` radii, and a search
    of the probe's own at full resolution (``probe_look_around``) places the cross where
    the tool drew it. A probe nearer (d over ``probe_far_d``) looks once more only: at 1 m
    its box searched at full resolution would be most of the frame."""
    gt = session_clip.truth
    d = float(gt.d_px)
    one = dataclasses.replace(_FAR, **_ONE_LOOK)
    assert _far_probe(session_clip, one, 2.5, 1.0) == []
    assert d > SearchConfig().probe_far_d
    assert _far_probe(session_clip, SearchConfig(), 2.5, 1.0) == []
    around = dataclasses.replace(one, probe_look_around=True)
    for config in (around, _FAR):
        found = _far_probe(session_clip, config, 2.5, 1.0)
        assert len(found) == 1 and abs(found[0].d / d - 1.0) < 0.25
        miss = np.hypot(found[0].centre[0] - gt.roi_centre_px[0],
                        found[0].centre[1] - gt.roi_centre_px[1])
        assert miss < float(gt.r_c_px)
