"""In-place probes: a search track that moves like a sender (in place, at an arm's pace)
is probed even when no stroke of it looked like the cross (passers-by spoilt them)."""

from __future__ import annotations

import math
from collections import deque
from types import SimpleNamespace

import cv2
import numpy as np
import pytest
import vbc_mbc.decoder as decoder_module
from vbc_bench.mbc import decode_clip
from vbc_mbc.config import DecoderConfigError, MBCDecoderConfig
from vbc_mbc.decoder import MBCDecoder, _Lock
from vbc_mbc.encoder import encode
from vbc_mbc.inplace import InPlaceParams, blob_radius, in_place
from vbc_sim.render import GroundTruth, Scene, SimParams

from vbc_core.lvu import Symbol, Toggle

FPS = 30.0


def _history(xy: np.ndarray, radius: float = 10.0) -> deque:
    """(t, x, y, radius, speed) rows of a track whose blob centres are ``xy``."""
    speeds = np.r_[0.0, np.hypot(*np.diff(xy, axis=0).T)]
    return deque((i / FPS, float(x), float(y), radius, float(v))
                 for i, ((x, y), v) in enumerate(zip(xy, speeds, strict=True)))


def test_a_sender_drawing_arcs_moves_in_place() -> None:
    # 3 s of arcs back and forth on a circle of radius 11 px around (300, 200): 5 m.
    t = np.arange(90) / FPS
    ang = 0.6 * np.sin(2 * math.pi * t / 1.5)
    xy = np.c_[300 + 11 * np.sin(ang), 200 - 11 * np.cos(ang)]
    ip = in_place(_history(xy, radius=10.0), t[-1], 1 / FPS, InPlaceParams())
    assert ip is not None
    assert ip.centre == pytest.approx((300.0, 190.0), abs=4.0)
    assert ip.extent < 15 and ip.size == pytest.approx(10.0)


def test_a_passer_by_does_not_move_in_place() -> None:
    t = np.arange(90) / FPS
    walking = np.c_[50 + 90 * t, np.full_like(t, 200.0)]  # 90 px/s across the view
    assert in_place(_history(walking, radius=25.0), t[-1], 1 / FPS, InPlaceParams()) is None


def test_a_still_or_rarely_seen_track_does_not_count() -> None:
    t = np.arange(90) / FPS
    still = np.c_[np.full_like(t, 300.0), np.full_like(t, 200.0)]
    assert in_place(_history(still), t[-1], 1 / FPS, InPlaceParams()) is None
    ang = 0.6 * np.sin(2 * math.pi * t / 1.5)
    xy = np.c_[300 + 11 * np.sin(ang), 200 - 11 * np.cos(ang)]
    sparse = deque(list(_history(xy))[::4])  # a blob in a quarter of the frames
    assert in_place(sparse, t[-1], 1 / FPS, InPlaceParams()) is None
    assert in_place(_history(xy), t[-1], 1 / FPS, InPlaceParams(seconds=0.0)) is None


def test_blob_radius_is_full_resolution() -> None:
    assert blob_radius(math.pi * 25, 0.5) == pytest.approx(10.0)


def test_the_anchor_prefers_the_tools_corners_inside_the_cross() -> None:
    fit = SimpleNamespace(frame_start=10, frame_end=20)  # all _anchor reads of a CrossFit
    lock = MBCDecoder()._make_lock(1, np.array([100.0, 100.0]), 4.0, 4.0)
    assert isinstance(lock, _Lock)
    lock.anchors = deque()
    assert MBCDecoder._anchor(lock, fit) is None
    lock.anchors.extend((f, 30.0, -5.0, False) for f in range(8, 22))  # the blob's
    assert MBCDecoder._anchor(lock, fit) == pytest.approx([30.0, -5.0])
    lock.anchors.extend((f, 12.0, 2.0, True) for f in range(12, 16))  # the tool's
    lock.anchors.append((40, 99.0, 99.0, True))  # after the cross: not used
    assert MBCDecoder._anchor(lock, fit) == pytest.approx([12.0, 2.0])


def test_config_checks_the_in_place_fields() -> None:
    with pytest.raises(DecoderConfigError):
        MBCDecoderConfig(in_place_rung_ratio=1.5)
    with pytest.raises(DecoderConfigError):
        MBCDecoderConfig(in_place_min_path=9.0, in_place_max_path=8.0)
    assert MBCDecoderConfig(in_place_seconds=0.0).in_place_seconds == 0.0


def _search_blind(monkeypatch: pytest.MonkeyPatch) -> None:
    """The search's own tracks and probes never see a cross (as when passers-by spoil
    every stroke of the sender's track); windows still do."""
    real = decoder_module.match_cross

    def match(strokes, params, **kw):
        return None if isinstance(strokes, deque) else real(strokes, params, **kw)

    monkeypatch.setattr(decoder_module, "match_cross", match)
    monkeypatch.setattr(MBCDecoder, "_maybe_probe", lambda self, tr, t, events: None)
    monkeypatch.setattr(MBCDecoder, "_larger_cross", lambda self, fit, exclude: None)


@pytest.fixture(scope="module")
def clip_3_1() -> tuple[GroundTruth, list]:
    """[3, 1] at 3 m (seed 5, short lead and tail): its ground truth and its frames, made
    grey as the decoder makes them, rendered once for the three tests that decode it."""
    scene = Scene(encode([3, 1]), distance=3.0, seed=5,
                  params=SimParams(lead_s=0.4, tail_s=0.4))
    grey = [(i, t, cv2.cvtColor(f, cv2.COLOR_BGR2GRAY)) for i, t, f in scene.frames()]
    return scene.ground_truth(), grey


def _decode(frames: list, dec: MBCDecoder) -> list:
    events = []
    for i, t, f in frames:
        events.extend(dec.process(f, t, i))
    return events + dec.finish()


def test_a_session_opens_where_a_track_moves_in_place(monkeypatch: pytest.MonkeyPatch,
                                                       clip_3_1) -> None:
    _search_blind(monkeypatch)
    lvus = [3, 1]
    truth, frames = clip_3_1
    dec = MBCDecoder()
    events = _decode(frames, dec)
    assert dec.in_place_probes >= 1
    # It opened on the cross in the buffer and caught up on the frames after it.
    assert 0 < dec.catch_up_frames < truth.frame_count
    assert [e.lvu for e in events if isinstance(e, Symbol)] == lvus
    opening = next(e for e in events if isinstance(e, Toggle))
    assert opening.info["opens"] and opening.info["d_source"] == "in_place"
    # Placed by where the tool was seen, not by the track's guess: on the true circle.
    cx, cy = opening.info["roi_centre_px"]
    tx, ty = truth.roi_centre_px
    assert math.hypot(cx - tx, cy - ty) < 0.5 * truth.r_c_px
    assert sum(1 for e in events if isinstance(e, Toggle) and not e.info["opens"]) == 1


def test_the_bench_counts_a_catch_up_as_window_frames(monkeypatch: pytest.MonkeyPatch,
                                                        clip_3_1) -> None:
    _search_blind(monkeypatch)
    truth, frames = clip_3_1
    res = decode_clip(frames, MBCDecoderConfig())
    assert res["catch_up_frames"] > 0
    # Every frame once, plus each caught-up frame once more in the window.
    assert len(frames) == truth.frame_count
    assert res["n_search"] + res["n_roi"] == (truth.frame_count + res["catch_up_frames"])
    assert res["c_search"] > 0 and res["c_roi"] >= res["catch_up_cpu"] > 0


def test_no_in_place_probe_when_off(monkeypatch: pytest.MonkeyPatch, clip_3_1) -> None:
    _search_blind(monkeypatch)
    dec = MBCDecoder(MBCDecoderConfig(in_place_seconds=0.0))
    events = _decode(clip_3_1[1], dec)
    assert dec.in_place_probes == 0
    assert not any(isinstance(e, Symbol) for e in events)
