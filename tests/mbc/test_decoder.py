"""The MBC decoder end to end: encode -> simulate -> decode, plus its failure modes."""

from __future__ import annotations

from itertools import takewhile

import numpy as np
import pytest
from vbc_mbc.config import DecoderConfigError, MBCDecoderConfig
from vbc_mbc.decoder import DecoderInputError, MBCDecoder
from vbc_mbc.encoder import encode
from vbc_mbc.plugin import make_decoder, vbc_modalities
from vbc_mbc.stages.config import StagedConfig
from vbc_sim import iter_frames
from vbc_sim.render import Scene, SimParams

from vbc_core.interfaces import Decoder
from vbc_core.lvu import SignalLost, Symbol, Toggle

SHORT = {"lead_s": 0.4, "tail_s": 0.4}


def _decode(frames, decoder: MBCDecoder | None = None, overlays: list | None = None) -> list:
    dec = decoder or MBCDecoder()
    events = []
    for i, t, f in frames:
        events.extend(dec.process(f, t, i))
        if overlays is not None and dec.locked and len(overlays) < 1:
            overlays.append((f, dec.annotate(f)))
    return events + dec.finish()


@pytest.mark.parametrize(("lvus", "distance", "seed"), [([3, 1], 2.0, 5), ([2, 4], 3.0, 3)])
def test_closed_loop_session(lvus: list[int], distance: float, seed: int) -> None:
    scene = Scene(encode(lvus), distance=distance, seed=seed, params=SimParams(**SHORT))
    truth = scene.ground_truth()
    overlays: list = []
    dec = MBCDecoder()
    events = _decode(scene.frames(), dec, overlays=overlays)
    decoder_trace = dec.trace()
    frame, drawn = overlays[0]
    assert drawn.shape == frame.shape and np.any(drawn != frame)
    kinds = [type(e).__name__ for e in events]
    assert kinds == ["Toggle"] + ["Symbol"] * len(lvus) + ["Toggle"], events
    assert [e.lvu for e in events if isinstance(e, Symbol)] == lvus
    opening = events[0]
    assert isinstance(opening, Toggle) and opening.info["opens"]
    # The ROI and one LVU agree with the simulator's ground truth within a tolerance.
    assert opening.info["roi_radius_px"] == pytest.approx(truth.r_c_px, rel=0.35)
    assert opening.info["lvu_px"] == pytest.approx(truth.lvu_px, rel=0.3)
    for e in events[1:-1]:
        assert e.channel == "mbc" and 0.0 <= e.confidence <= 1.0
        assert abs(e.raw - e.lvu) < 0.5
    trace = [r for r in decoder_trace if r["kind"] != "cross"]
    assert [r["kind"] for r in trace] == ["lead_in"] + ["arc"] * len(lvus) + ["lead_out"]
    assert all(r["expected_rho_px"] > 0 for r in trace if r["kind"] == "arc")
    for r in trace:
        if r["kind"] == "arc":  # raw is a mix of the two readings the record carries
            lo, hi = sorted((r["flow_lvu"], r["clock_lvu"]))
            assert lo - 1e-9 <= r["raw"] <= hi + 1e-9
            assert round(r["flow_lvu"]) == r["lvu"]


def test_sender_leaving_mid_session_is_a_signal_lost() -> None:
    lvus = [2, 1]
    traj = encode(lvus)
    scene = Scene(traj, distance=2.0, seed=5, params=SimParams(**SHORT))
    gt = scene.ground_truth()
    cut = gt.shifts[1]["frame_start"]
    frames = list(takewhile(lambda x: x[0] < cut, scene.frames()))  # none rendered past it
    empty = Scene(None, distance=2.0, seed=5, params=SimParams(duration_s=2.5, **SHORT))
    t0 = frames[-1][1]
    frames += [(cut + i, t0 + (i + 1) / 30.0, f) for i, (_, _, f) in enumerate(empty.frames())]
    dec = MBCDecoder()
    events = _decode(frames, dec)
    assert isinstance(events[0], Toggle) and events[0].info["opens"]
    assert isinstance(events[-1], SignalLost)
    assert not dec.locked
    # The session never closes: no second Toggle, whatever the vanishing arm looked like.
    assert sum(isinstance(e, Toggle) for e in events) == 1


def test_distractors_alone_open_no_session() -> None:
    frames = iter_frames(None, distance=3.0, distractors=3, seed=11, duration_s=4.0)
    assert not any(isinstance(e, (Toggle, Symbol)) for e in _decode(frames))


def test_bad_frames_are_clear_errors() -> None:
    dec = MBCDecoder()
    with pytest.raises(DecoderInputError, match="not an image"):
        dec.process("frame", 0.0, 0)
    with pytest.raises(DecoderInputError, match="8-bit"):
        dec.process(np.zeros((48, 64), np.float32), 0.0, 0)
    dec.process(np.zeros((48, 64), np.uint8), 1.0, 0)
    with pytest.raises(DecoderInputError, match="backwards"):
        dec.process(np.zeros((48, 64), np.uint8), 0.5, 1)
    with pytest.raises(DecoderInputError, match="changed"):
        dec.process(np.zeros((50, 64), np.uint8), 2.0, 2)


def test_config_from_mapping_rejects_unknown_and_mistyped_keys() -> None:
    assert MBCDecoderConfig.from_mapping({"flow": "farneback", "threshold": 1}).threshold == 1.0
    with pytest.raises(DecoderConfigError, match="unknown mbc decoder parameter"):
        MBCDecoderConfig.from_mapping({"treshold": 0.3})
    with pytest.raises(DecoderConfigError, match="must be a"):
        MBCDecoderConfig.from_mapping({"stop_frames": "two"})
    with pytest.raises(DecoderConfigError, match="flow"):
        MBCDecoderConfig(flow="lucas-kanade")
    with pytest.raises(DecoderConfigError, match="roi_gate_k"):
        MBCDecoderConfig(roi_gate_k=-1.0)
    assert MBCDecoderConfig.from_mapping({"roi_gate_k": 3.0}).roi_gate_k == 3.0
    with pytest.raises(DecoderConfigError, match="session_angle_window"):
        MBCDecoderConfig(session_angle_window=0)
    with pytest.raises(DecoderConfigError, match="probe_size"):
        MBCDecoderConfig(probe_size="median")
    with pytest.raises(DecoderConfigError, match="roi_position_limit"):
        MBCDecoderConfig(roi_position_limit=-0.5)
    with pytest.raises(DecoderConfigError, match="lookback_seconds"):
        MBCDecoderConfig(lookback_seconds=-1.0)
    assert MBCDecoderConfig.from_mapping({"lookback_seconds": 0}).lookback_seconds == 0.0
    with pytest.raises(DecoderConfigError, match="follower_ratio"):
        MBCDecoderConfig(follower_ratio=0.5)
    with pytest.raises(DecoderConfigError, match="follower_sync"):
        MBCDecoderConfig(follower_sync=0.0)
    assert MBCDecoderConfig.from_mapping({"follower_ratio": 0}).follower_ratio == 0.0
    with pytest.raises(DecoderConfigError, match="must be a"):
        MBCDecoderConfig.from_mapping({"lookback_lead_in": 1})
    with pytest.raises(DecoderConfigError, match="peak_cone_deg"):
        MBCDecoderConfig(peak_cone_deg=-1)
    with pytest.raises(DecoderConfigError, match="peak_cone_deg"):
        MBCDecoderConfig(peak_cone_deg=180)
    for bad in ({"partial_cross_min_strokes": 3}, {"partial_cross_min_strokes": 8},
                {"partial_cross_extras": 4}, {"partial_confirm_symbols": 0}):
        with pytest.raises(DecoderConfigError, match="partial_c"):
            MBCDecoderConfig(**bad)
    assert MBCDecoderConfig(partial_cross_min_strokes=0).partial_cross_min_strokes == 0
    for bad in ({"roi_patch_stride": 9}, {"search_patch_stride": -1}):
        with pytest.raises(DecoderConfigError, match="patch_stride"):
            MBCDecoderConfig(**bad)
    assert MBCDecoder(MBCDecoderConfig(roi_patch_stride=6))._roi_flow._dis.getPatchStride() == 6
    with pytest.raises(DecoderConfigError):
        make_decoder(decoder="legacy", nonsense=1)


def test_plugin_spec_and_protocol() -> None:
    (spec,) = vbc_modalities()
    assert spec.name == "mbc"
    # the default decoder's (the staged one's tables); --decoder legacy: the flat fields
    assert spec.decoder_defaults == {**StagedConfig().to_dict(), "max_senders": 1}
    dec = spec.decoder(decoder="legacy", flow="farneback")
    assert isinstance(dec, Decoder) and dec.channel == "mbc"
    traj = spec.encoder([2, 1], speed=0.2)
    assert list(traj.lvus) == [2, 1]
    assert dec.finish() == []


def test_overlay_draws_the_flow_and_contours_in_the_window() -> None:
    scene = Scene(encode([3]), distance=2.0, seed=5, params=SimParams(**SHORT))
    dec = MBCDecoder()
    drawn = None
    for i, t, f in scene.frames():  # annotated on every frame, as `vbc decode --annotate`
        dec.process(f, t, i)
        out = dec.annotate(f)
        lock = dec._lock
        if lock is not None and lock.phase == "symbols" and lock.detector.current_rho > 5:
            drawn = out
            break
    assert drawn is not None, "the session never reached an arc"
    x0, y0, x1, y1 = lock.box
    window = drawn[y0:y1, x0:x1].reshape(-1, 3)
    contour = np.all(window == (0, 255, 0), axis=1)
    arrows = np.all(window == (255, 200, 0), axis=1)
    assert contour.sum() > 10 and arrows.sum() > 3


def test_a_still_view_gives_no_flow_and_an_overlay() -> None:
    # No pixel changes: the search's change-box crop has nothing to cover, so no flow is
    # computed and no blob extracted; the overlay must still draw the frame.
    dec = MBCDecoder()
    frame = np.full((480, 640), 100, np.uint8)
    for i in range(8):
        assert dec.process(frame, i / 30.0, i) == []
    flow = dec._flow_vis
    assert flow is not None and flow.size == 0
    assert dec._search_blobs.last_mask is None and dec._tracker.tracks == {}
    out = dec.annotate(frame)
    assert out.shape == (480, 640, 3)
