"""The MBC decoder end to end: encode -> simulate -> decode (the staged decoder, through its
public ``process`` / ``finish``), plus its failure modes."""

from __future__ import annotations

from itertools import takewhile

import pytest
from vbc_mbc.encoder import encode
from vbc_mbc.plugin import vbc_modalities
from vbc_mbc.stages.config import StagedConfig
from vbc_mbc.stages.pipeline import StagedDecoder
from vbc_sim import iter_frames
from vbc_sim.render import Scene, SimParams

from vbc_core.interfaces import Decoder
from vbc_core.lvu import SignalLost, Symbol, Toggle

SHORT = {"lead_s": 0.4, "tail_s": 0.4}


def _decode(frames, decoder: StagedDecoder | None = None) -> list:
    dec = decoder or StagedDecoder()
    events = []
    for i, t, f in frames:
        events.extend(dec.process(f, t, i))
    return events + dec.finish()


@pytest.mark.parametrize(("lvus", "distance", "seed"), [([3, 1], 2.0, 5), ([2, 4], 3.0, 3)])
def test_closed_loop_session(lvus: list[int], distance: float, seed: int) -> None:
    scene = Scene(encode(lvus), distance=distance, seed=seed, params=SimParams(**SHORT))
    truth = scene.ground_truth()
    events = _decode(scene.frames())
    kinds = [type(e).__name__ for e in events]
    assert kinds == ["Toggle"] + ["Symbol"] * len(lvus) + ["Toggle"], events
    assert [e.lvu for e in events if isinstance(e, Symbol)] == lvus
    opening = events[0]
    assert isinstance(opening, Toggle) and opening.info["opens"]
    # The window's radius agrees with the simulator's ground truth within a tolerance.
    assert opening.info["roi_radius_px"] == pytest.approx(truth.r_c_px, rel=0.35)
    for e in events[1:-1]:
        assert e.channel == "mbc" and 0.0 <= e.confidence <= 1.0
        assert abs(e.raw - e.lvu) < 0.5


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
    dec = StagedDecoder()
    events = _decode(frames, dec)
    assert isinstance(events[0], Toggle) and events[0].info["opens"]
    assert isinstance(events[-1], SignalLost)
    assert not dec.locked
    # The session never closes: no second Toggle, whatever the vanishing arm looked like.
    assert sum(isinstance(e, Toggle) for e in events) == 1


def test_distractors_alone_open_no_session() -> None:
    frames = iter_frames(None, distance=3.0, distractors=3, seed=11, duration_s=4.0)
    assert not any(isinstance(e, (Toggle, Symbol)) for e in _decode(frames))


def test_plugin_spec_and_protocol() -> None:
    (spec,) = vbc_modalities()
    assert spec.name == "mbc"
    assert spec.decoder_defaults == {**StagedConfig().to_dict(), "max_senders": 1}
    dec = spec.decoder(search={"scale": 0.4})
    assert isinstance(dec, Decoder) and isinstance(dec, StagedDecoder) and dec.channel == "mbc"
    traj = spec.encoder([2, 1], speed=0.2)
    assert list(traj.lvus) == [2, 1]
    assert dec.finish() == []
