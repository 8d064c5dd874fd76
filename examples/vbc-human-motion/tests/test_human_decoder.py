"""The decoder reads symbols as swept angle, calibrated by the cross, from synthetic clips."""

from __future__ import annotations

import numpy as np
import pytest
from human_synth import marker_frames
from vbc_human import HUMAN_MOTION, HumanDecoder, HumanDecoderConfig, HumanError, humanise
from vbc_human.decoder import make_decoder
from vbc_mbc.encoder import encode

from vbc_core.lvu import SignalLost, Symbol, Toggle


def _decode(frames, **kw):
    dec = make_decoder(width=320, height=240, **kw)
    events = []
    for i, t, f in frames:
        events.extend(dec.process(f, t, i))
    return events + dec.finish()


@pytest.mark.parametrize("lvus,seed", [([3, 1, 2], 0), ([1, 5, 1, 2], 7)])
def test_decodes_a_human_path(lvus, seed) -> None:
    path = humanise(encode(lvus, HUMAN_MOTION), seed=seed)
    events = _decode(marker_frames(path))
    assert isinstance(events[0], Toggle) and isinstance(events[-1], Toggle)
    symbols = [e for e in events if isinstance(e, Symbol)]
    assert [s.lvu for s in symbols] == lvus
    assert all(abs(s.raw - s.lvu) < 0.4 for s in symbols)
    info = events[0].info
    # The cross calibrated the centre: where this person's four strokes came back to.
    strokes = [s for s in path.segments if s.kind == "tc_open"]
    back = np.mean([path.position(strokes[i].t1) for i in (0, 2, 4, 6)], axis=0)
    assert np.allclose(info["roi_centre_px"], (160 + 300 * back[0], 120 - 300 * back[1]),
                       atol=2.5)
    assert info["r_c_px"] == pytest.approx(HUMAN_MOTION.r_c * 300, rel=0.25)


def test_scale_free_the_same_session_at_another_size() -> None:
    path = humanise(encode([2, 3], HUMAN_MOTION), seed=5)
    events = _decode(marker_frames(path, px_per_m=150))
    assert [e.lvu for e in events if isinstance(e, Symbol)] == [2, 3]


def test_no_cross_no_session() -> None:
    # The same lead-in, arcs and lead-out without the crosses: nothing opens.
    traj = encode([3, 1, 2], HUMAN_MOTION)
    t0 = next(s.t0 for s in traj.segments if s.kind == "lead_in")
    t1 = next(s.t1 for s in traj.segments if s.kind == "lead_out")
    sel = (traj.t >= t0) & (traj.t <= t1)
    cut = traj.__class__(t=traj.t[sel], xy=traj.xy[sel])
    assert _decode(marker_frames(cut)) == []


def test_marker_gone_means_signal_lost() -> None:
    path = humanise(encode([3, 1, 2, 2, 2], HUMAN_MOTION), seed=1)
    arcs = path.symbol_segments()
    hide = (arcs[1].t1 + 0.5, arcs[1].t1 + 0.5 + 4.0)  # 4 s gone mid-session (clip times)
    events = _decode(marker_frames(path, hide=hide))
    assert isinstance(events[0], Toggle)
    assert any(isinstance(e, SignalLost) for e in events)


def test_config_is_checked() -> None:
    with pytest.raises(HumanError, match="unknown"):
        HumanDecoderConfig.from_mapping({"gate": 0.5})
    with pytest.raises(HumanError):
        HumanDecoderConfig(gate_radius=1.5)
    with pytest.raises(HumanError):
        HumanDecoder(fps=0)
    assert HumanDecoderConfig.from_mapping(HumanDecoderConfig().to_dict()) == HumanDecoderConfig()
