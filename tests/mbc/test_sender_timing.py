"""Closed loop: senders that do not keep the protocol's timing, read with no configuration.

encode -> execute (vbc_mbc.timing) -> simulate -> StagedDecoder.process/finish, on short
sessions (a few seconds of decoding each).
"""

from __future__ import annotations

import json

import pytest
from vbc_mbc.encoder import encode
from vbc_mbc.stages.pipeline import StagedDecoder
from vbc_mbc.timing import SenderTiming, execute
from vbc_sim.render import Scene

from vbc_core.cli import main
from vbc_core.lvu import Gap, Symbol, Toggle

LVUS = [3, 1, 2]


def _decode(lvus: list[int], timing: SenderTiming, distance: float = 2.0) -> list:
    traj, _ = execute(encode(lvus), timing)
    dec = StagedDecoder()
    events: list = []
    for index, t, frame in Scene(traj, distance=distance, seed=timing.seed).frames():
        events.extend(dec.process(frame, t, index))
    return events + list(dec.finish())


def _read(events: list) -> list[int]:
    return [e.lvu for e in events if isinstance(e, Symbol)]


@pytest.mark.parametrize("timing", [
    SenderTiming(speed_scale=0.6, seed=11),
    SenderTiming(speed_scale=1.25, seed=12),
    SenderTiming(retime=True, seed=13),
    SenderTiming(speed_scale=0.74, retime=True, seed=14),
], ids=["0.6x", "1.25x", "retimed", "0.74x-retimed"])
def test_a_sender_off_the_protocols_speed_reads_right(timing: SenderTiming) -> None:
    events = _decode(LVUS, timing)
    opens = [e for e in events if isinstance(e, Toggle) and e.info.get("opens")]
    closes = [e for e in events if isinstance(e, Toggle) and not e.info.get("opens")]
    assert len(opens) == 1 and len(closes) == 1
    assert _read(events) == LVUS


def test_a_sender_far_slower_than_the_protocol_reads_from_the_geometry() -> None:
    """At 0.3x the protocol's speed each arc still sweeps its LVU's angle about the
    calibrated centre, and the staged reader reads the angle (the clock is soft evidence
    only), so the symbols are read, not refused (the legacy decoder's clock gave a Gap)."""
    events = _decode([1, 1], SenderTiming(speed_scale=0.3, seed=15))
    assert _read(events) == [1, 1]
    assert not [e for e in events if isinstance(e, Gap)]


def test_a_sender_too_fast_gets_a_gap_and_no_symbol() -> None:
    """Faster than the decoder reads (3x the protocol's pace and more cannot be measured
    at the camera's frame rate), no symbol is read: a Gap says the sender was too fast."""
    events = _decode([1, 1], SenderTiming(speed_scale=2.5, seed=15))
    assert _read(events) == []
    gaps = [e for e in events if isinstance(e, Gap)]
    assert gaps and "too fast" in gaps[0].reason


def test_vbc_simulate_retimes_the_sender_and_the_truth_follows(tmp_path, capsys) -> None:
    """``vbc simulate --speed-scale --retime``: the clip decodes to the message, and its
    ground truth has the executed (longer) arcs and the controller drawn."""
    out = tmp_path / "slow.mp4"
    assert main(["simulate", "Atomic -> Halt", "--out", str(out), "--distance", "2",
                 "--speed-scale", "0.8", "--retime", "--seed", "3"]) == 0
    truth = json.loads(out.with_suffix(".json").read_text())
    timing = truth["meta"]["sender_timing"]
    assert timing["speed_scale"] == 0.8 and timing["retime"] and timing["seed"] == 3
    nominal = [s for s in encode([1, 1, 1]).segments if s.kind == "symbol"]
    assert all(s["t_end"] - s["t_start"] > n.duration / 0.8
               for s, n in zip(truth["shifts"], nominal, strict=True))
    capsys.readouterr()
    assert main(["decode", "--modality", "mbc", str(out), "--json", "--no-progress"]) == 0
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert [x["lvu"] for x in lines if x["event"] == "symbol"] == [1, 1, 1]
    assert [x["text"] for x in lines if x["event"] == "message"] == ["Atomic -> Halt"]


def test_vbc_simulate_refuses_a_bad_speed_scale(tmp_path, capsys) -> None:
    assert main(["simulate", "Atomic -> Halt", "--out", str(tmp_path / "x.mp4"),
                 "--speed-scale", "-1"]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "speed scale" in err[0]
