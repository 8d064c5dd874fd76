"""`vbc send --key --await-answer SOURCE`: the sender's stop-and-wait on real I/O. SOURCE is a
video of the receiver's LED answer rendered by the camera simulator (what `vbc exchange
--video` renders), a NACK, a silent video, or another pair's ACK; the arm is the UR5e
actuator in --dry-run (pre-flight, no robot)."""

from __future__ import annotations

import contextlib
import json

import numpy as np
import pytest
from vbc_video.writer import VideoWriter

from vbc_core.cli import main
from vbc_core.grammar_files import resolve_grammar
from vbc_core.link import ACK, NACK, answer_frame
from vbc_core.link_bench import render_frame
from vbc_core.link_files import read_key

MSG = "Atomic -> Halt"
_no_raise = contextlib.nullcontext


@pytest.fixture(scope="module")
def answers(tmp_path_factory, fixed_key):
    """The pair's key, its ACK and NACK for counter 1 on video, another pair's key."""
    folder = tmp_path_factory.mktemp("await")
    g = resolve_grammar("default")
    key = read_key(fixed_key(folder / "pair.key"))
    fixed_key(folder / "other.key", seed=2)  # another pair's key, the same sender id
    videos = {}
    for kind in (ACK, NACK):
        videos[kind] = folder / f"{kind}.mp4"
        render_frame("lbc", answer_frame(g, key, 1, kind), videos[kind], seed=1)
    silent = folder / "silent.mp4"
    with VideoWriter(silent, 30.0, (160, 120)) as w:
        for _ in range(60):  # 2 s of a dark scene
            w.write(np.full((120, 160, 3), 12, np.uint8))
    videos["silent"] = silent
    return folder / "pair.key", folder / "other.key", videos


def await_answer(capsys, tmp_path, key, source, *extra):
    state = tmp_path / "tx.json"
    code = main(["send", "--actuator", "ur5e", "--dry-run", "--key", str(key), "--link-state",
                 str(state), "--await-answer", str(source), "--json", MSG, *extra])
    out, err = capsys.readouterr()
    return code, [json.loads(line) for line in out.splitlines()], err, state


def test_ack_on_video_is_delivered(answers, capsys, tmp_path):
    key, _, videos = answers
    code, events, err, state = await_answer(capsys, tmp_path, key, videos[ACK])
    assert code == 0, err
    assert [e["attempt"] for e in events if e["event"] == "transmit"] == [1]
    assert [(e["kind"], e["counter"]) for e in events if e["event"] == "answer"] == [("ack", 1)]
    assert events[-1] == {"event": "delivered", "counter": 1, "attempts": 1}
    assert json.loads(state.read_text())["senders"]["arm1"] == {"next_counter": 2, "acked": 1}


def test_nack_retransmits_then_not_delivered(answers, capsys, tmp_path):
    """The NACK asks for attempt 2; the video then ends, so attempt 2 hears nothing."""
    key, _, videos = answers
    code, events, _, state = await_answer(capsys, tmp_path, key, videos[NACK], "--attempts",
                                          "2")
    assert code == 1
    assert [e["attempt"] for e in events if e["event"] == "transmit"] == [1, 2]
    assert [e["kind"] for e in events if e["event"] == "answer"] == ["nack"]
    assert [e["attempt"] for e in events if e["event"] == "timeout"] == [2]
    assert events[-1]["event"] == "not_delivered" and events[-1]["attempts"] == 2
    assert "acked" not in json.loads(state.read_text())["senders"]["arm1"]


def test_silent_video_times_out_every_attempt(answers, capsys, tmp_path):
    key, _, videos = answers
    code, events, _, _ = await_answer(capsys, tmp_path, key, videos["silent"], "--attempts",
                                      "3", "--timeout", "0.5")
    assert code == 1
    assert [e["attempt"] for e in events if e["event"] == "transmit"] == [1, 2, 3]
    timeouts = [e for e in events if e["event"] == "timeout"]
    assert [e["attempt"] for e in timeouts] == [1, 2, 3]
    assert not timeouts[0]["source_ended"]  # the first wait ran out inside the 2 s video
    assert events[-1]["event"] == "not_delivered" and "no answer" in events[-1]["reason"]


def test_another_pairs_ack_is_ignored(answers, capsys, tmp_path):
    _, other, videos = answers
    code, events, _, _ = await_answer(capsys, tmp_path, other, videos[ACK], "--attempts", "1")
    assert code == 1
    assert [e["reason"] for e in events if e["event"] == "ignored"] == [
        "the answer's tag does not verify"]
    assert events[-1]["event"] == "not_delivered"


def test_await_answer_refusals_are_one_line(answers, capsys, tmp_path):
    key, _, _ = answers
    code = main(["send", "--actuator", "ur5e", "--dry-run", "--await-answer", "x.mp4", MSG])
    err = capsys.readouterr().err
    assert code == 2 and "needs --key" in err and err.count("\n") == 1
    state = tmp_path / "tx.json"
    code = main(["send", "--actuator", "ur5e", "--dry-run", "--key", str(key), "--link-state",
                 str(state), "--await-answer", str(tmp_path / "missing.mp4"), MSG])
    out, err = capsys.readouterr()
    assert code == 1 and err.count("\n") == 1 and "cannot watch" in err
    assert out == ""  # nothing was sent
    for flag, value in (("--attempts", "0"), ("--timeout", "nan"), ("--timeout", "-1")):
        with pytest.raises(SystemExit) if value == "nan" else _no_raise():
            code = main(["send", "--actuator", "ur5e", "--dry-run", "--key", str(key),
                         "--link-state", str(state), "--await-answer", "x.mp4", flag, value,
                         MSG])
            assert code == 2
        assert flag in capsys.readouterr().err
    assert json.loads(state.read_text())["senders"]["arm1"]["next_counter"] == 2  # none spent


def test_answer_actuator_refusals_are_one_line(answers, capsys, tmp_path):
    """Checked before a frame is read: no key, an LED port that is not there, bad timings."""
    key, _, _ = answers
    video = str(tmp_path / "never-read.mp4")
    code = main(["decode", video, "--answer-actuator", "led", "--port", "/dev/null-vbc"])
    err = capsys.readouterr().err
    assert code == 2 and "needs --key" in err and err.count("\n") == 1
    code = main(["decode", video, "--key", str(key), "--answer-actuator", "led", "--port",
                 "/dev/does-not-exist-vbc"])
    out, err = capsys.readouterr()
    assert code == 1 and err.count("\n") == 1 and "cannot open the answer actuator led" in err
    assert out == ""
    code = main(["decode", video, "--key", str(key), "--answer-actuator", "ur5e", "--dry-run",
                 "--answer-timing", "no_such_timing=1"])
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1 and "no_such_timing" in err
    code = main(["decode", video, "--key", str(key), "--port", "/dev/ttyACM0"])
    err = capsys.readouterr().err
    assert code == 2 and "--port needs --answer-actuator" in err
