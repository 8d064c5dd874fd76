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


@pytest.mark.parametrize("scale", [pytest.param(0.3, marks=pytest.mark.xfail(strict=True, reason=(
        "session 34, open: the staged reader reads symbols from a sender at "
        "0.3x (the legacy decoder gave a Gap)"))), 2.5])
def test_a_sender_too_slow_or_too_fast_gets_a_gap_and_no_symbol(scale: float) -> None:
    """Outside the time scales the decoder reads (0.55-3x the protocol's time), no
    symbol is read: a Gap says the sender was too slow or too fast."""
    events = _decode([1, 1], SenderTiming(speed_scale=scale, seed=15))
    assert _read(events) == []
    gaps = [e for e in events if isinstance(e, Gap)]
    assert gaps and ("too slow" if scale < 1 else "too fast") in gaps[0].reason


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
