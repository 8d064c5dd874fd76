"""Several senders in view: `vbc simulate --also`, then `vbc decode` reads each with its id."""

from __future__ import annotations

import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
from vbc_mbc.encoder import Trajectory, encode
from vbc_mbc.plugin import make_decoder
from vbc_mbc.stages.pipeline import StagedDecoder
from vbc_sim import Scene, SimError
from vbc_sim.senders import SenderSpec

from vbc_core.cli import main
from vbc_core.grammar.parser import SessionStarted
from vbc_core.lvu import Symbol, Toggle
from vbc_core.report import EventWriter


@pytest.fixture(scope="module")
def two(tmp_path_factory) -> Path:
    """Two senders at 2 m, the second's session starting 2 s into the clip."""
    out = tmp_path_factory.mktemp("senders") / "two.mkv"
    assert main(["simulate", "Atomic -> Halt", "--also", "Atomic -> Yes", "--out", str(out),
                 "--distance", "2", "--also-distance", "2", "--also-start", "2",
                 "--no-progress"]) == 0
    return out


def _decode(clip: Path, capsys, *extra: str, rc: int = 0) -> list[dict]:
    capsys.readouterr()
    assert main(["decode", "--modality", "mbc", str(clip), "--json", "--no-progress",
                 *extra]) == rc
    return [json.loads(x) for x in capsys.readouterr().out.splitlines()]


def test_the_ground_truth_lists_both_senders_apart(two) -> None:
    truth = json.loads(two.with_suffix(".json").read_text())
    first, second = truth["senders"]
    assert first["window_px"] == truth["roi_centre_px"] and first["lvus"] == truth["lvus"]
    assert first["lvus"] == [1, 1, 1] and second["lvus"] == [1, 4, 2]
    assert second["distance"] == 2.0 and second["start_s"] == 2.0
    assert second["toggles"][0]["t_start"] == pytest.approx(2.0, abs=0.05)
    # their bodies stand in different columns: at 2 m the windows are >= 0.4 m apart
    assert abs(first["window_px"][0] - second["window_px"][0]) >= 0.4 * first["px_per_m"]
    assert truth["meta"]["also"] == [{"text": "Atomic -> Yes", "lvu": [1, 4, 2]}]


def test_both_messages_are_read_each_with_its_own_sender_id(two, capsys) -> None:
    lines = _decode(two, capsys, "--max-senders", "2")
    truth = json.loads(two.with_suffix(".json").read_text())
    messages = {x["sender"]: x["text"] for x in lines if x["event"] == "message"}
    assert sorted(messages.values()) == ["Atomic -> Halt", "Atomic -> Yes"]
    assert len(messages) == 2 and all(s.startswith("s") for s in messages)
    assert not [x for x in lines if x["event"] == "error"]
    # each sender id's session opened on the window of the sender that sent its message
    wanted = {"Atomic -> Halt": truth["senders"][0]["window_px"],
              "Atomic -> Yes": truth["senders"][1]["window_px"]}
    for x in lines:
        if x["event"] == "session_start":
            window = wanted[messages[x["sender"]]]
            assert math.dist(x["info"]["roi_centre_px"], window) < x["info"]["roi_radius_px"]


def test_the_text_output_names_the_sender_once_two_were_seen() -> None:
    # what `vbc decode` (no --json) writes for the sessions above, without decoding again
    out = io.StringIO()
    writer = EventWriter(out, as_json=False)
    for sender in ("s1", "s1", "s2", "s1"):
        writer.write(SessionStarted(1.0, 30, "mbc", sender=sender))
    assert out.getvalue().splitlines() == [
        "[mbc t=1.00s frame=30] session started", "[mbc t=1.00s frame=30] session started",
        "[mbc s2 t=1.00s frame=30] session started", "[mbc s1 t=1.00s frame=30] session started"]


def test_one_sender_at_most_reads_the_first_only(two, capsys) -> None:
    # the single decoder: the second sender's session, under way when the first one's
    # ends, is not read, and the clip ends with no session open (exit 0)
    lines = _decode(two, capsys)  # the default: one sender
    messages = [x["text"] for x in lines if x["event"] == "message"]
    assert messages == ["Atomic -> Halt"]
    assert not [x for x in lines if x["event"] == "error"]


def test_a_bad_max_senders_is_one_line(two, capsys) -> None:
    capsys.readouterr()
    assert main(["decode", str(two), "--max-senders", "0", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "max_senders" in err[0] and "[1, 16]" in err[0]


def test_no_room_for_another_sender_is_a_clear_error() -> None:
    with pytest.raises(SimError, match="no room for sender 2"):
        Scene(encode([1]), distance=1.0, also=[SenderSpec(encode([1]), distance=0.5)])


def _frames(scene: Scene) -> list:
    return list(scene.frames())


@pytest.mark.xfail(strict=True, reason=(
        "session 34, open: with the staged decoder the second session of the "
        "same window gets a new id (s2)"))
def test_the_sender_id_stays_with_its_window_across_two_sessions() -> None:
    a, b = encode([1, 1, 1]), encode([1, 4, 2])
    # the second session starts 2 s after the first ends, back at its first pose
    gap = np.array([a.t[-1] + 1.0, a.t[-1] + 2.0])
    t = np.concatenate([a.t, gap, b.t + a.t[-1] + 2.0 + 1e-3])
    xy = np.concatenate([a.xy, np.array([b.xy[0], b.xy[0]]), b.xy])
    scene = Scene(Trajectory(t=t, xy=xy), distance=2.0, seed=4)
    dec = make_decoder(max_senders=3)
    events = []
    for index, ft, frame in scene.frames():
        events += dec.process(frame, ft, index)
    events += dec.finish()
    opens = [e for e in events if isinstance(e, Toggle) and e.info.get("opens")]
    assert len(opens) == 2 and {e.sender for e in opens} == {"s1"}
    assert [e.lvu for e in events if isinstance(e, Symbol)] == [1, 1, 1, 1, 4, 2]
    assert {e.sender for e in events} == {"s1"}


@pytest.fixture(scope="module")
def one() -> list:
    return _frames(Scene(encode([1, 1, 1]), distance=3.0, seed=11))


def _run(dec, frames, **kw) -> list:
    out = []
    for index, t, frame in frames:
        out += dec.process(frame, t, index, **kw)
    return out + dec.finish()


def test_one_sender_s_ground_truth_lists_it_alone() -> None:
    gt = Scene(encode([2]), distance=3.0, seed=1).ground_truth()
    assert len(gt.senders) == 1
    only = gt.senders[0]
    assert only["window_px"] == gt.roi_centre_px and only["shifts"] == gt.shifts
    assert only["toggles"] == gt.toggles and only["lvus"] == gt.lvus == [2]


def test_a_sender_inside_an_excluded_box_opens_no_session(one) -> None:
    found = _run(StagedDecoder(), one)
    opens = [e for e in found if isinstance(e, Toggle) and e.info.get("opens")]
    assert len(opens) == 1
    x0, y0, x1, y1 = opens[0].info["window_px"]
    box = (x0 - 20, y0 - 20, x1 + 20, y1 + 20)
    assert _run(StagedDecoder(), one, exclude=[box]) == []
    # a box elsewhere changes nothing
    elsewhere = _run(StagedDecoder(), one, exclude=[(0, 0, 40, 40)])
    assert [type(e) for e in elsewhere] == [type(e) for e in found]


def test_one_sender_reads_as_the_single_decoder_did(one) -> None:
    alone = _run(StagedDecoder(), one)
    for n in (1, 4):
        got = _run(make_decoder(max_senders=n), one)
        assert {e.sender for e in got} == ({""} if n == 1 else {"s1"})
        assert [type(e) for e in got] == [type(e) for e in alone]
        assert ([e.lvu for e in got if isinstance(e, Symbol)]
                == [e.lvu for e in alone if isinstance(e, Symbol)] == [1, 1, 1])


def test_the_staged_decoder_reads_both_with_their_sender_ids(two, capsys) -> None:
    lines = _decode(two, capsys, "--decoder", "staged", "--max-senders", "2")
    truth = json.loads(two.with_suffix(".json").read_text())
    messages = {x["sender"]: x["text"] for x in lines if x["event"] == "message"}
    assert sorted(messages.values()) == ["Atomic -> Halt", "Atomic -> Yes"]
    assert len(messages) == 2 and not [x for x in lines if x["event"] == "error"]
    wanted = {"Atomic -> Halt": truth["senders"][0]["window_px"],
              "Atomic -> Yes": truth["senders"][1]["window_px"]}
    scale = {"Atomic -> Halt": truth["senders"][0]["px_per_m"],
             "Atomic -> Yes": truth["senders"][1]["px_per_m"]}
    starts = [x for x in lines if x["event"] == "session_start"]
    assert len(starts) == 2 and all(x["info"]["decoder"] == "staged" for x in starts)
    for x in starts:
        # each on its own sender's window, as the bench scores it (within 0.25 m: the
        # staged window may start up to a circle radius off the tool, docs/decoder-staged.md)
        text = messages[x["sender"]]
        assert math.dist(x["info"]["roi_centre_px"], wanted[text]) < 0.25 * scale[text]
        # when its cross ended (what the coordinator judges an arm's cross in step by):
        # the sender's opening cross's end, a few frames at most, not when it was found
        sender = 0 if text == "Atomic -> Halt" else 1
        cross_end = truth["senders"][sender]["toggles"][0]["t_end"]
        assert x["info"]["cross_end_t"] <= x["t"]
        assert abs(x["info"]["cross_end_t"] - cross_end) < 0.2
