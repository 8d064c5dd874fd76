"""The link header on the hybrid sender's LED, through the `vbc` command: the simulator and
the hybrid decoder (a closed loop), the per-channel receiver state, the exchange's accounting
and `vbc link-info`."""

from __future__ import annotations

import json

import pytest

from vbc_core.cli import main

MSG = "Atomic -> Halt"


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def events(out: str) -> list[dict]:
    return [json.loads(line) for line in out.splitlines() if line.startswith("{")]


@pytest.fixture
def key(tmp_path, fixed_key):
    return fixed_key(tmp_path / "pair.key")


def simulate(capsys, tmp_path, key, name, *extra):
    clip = tmp_path / name
    code, out, err = run(capsys, "simulate", "--modality", "hybrid", "--key", str(key),
                         "--counter", "1", MSG, "--out", str(clip), "--no-progress", *extra)
    assert code == 0, err
    return clip


def decode(capsys, clip, key, state, *extra):
    code, out, err = run(capsys, "decode", "--modality", "hybrid", "--key", str(key),
                         "--link-state", str(state), str(clip), "--json", "--no-progress",
                         *extra)
    return code, events(out), err


def test_header_on_the_led_message_on_the_arm_closed_loop(capsys, tmp_path, key):
    clip = simulate(capsys, tmp_path, key, "split.mkv", "--link-parallel")
    truth = json.loads(clip.with_suffix(".json").read_text())
    header = truth["meta"]["lbc"]["lvus"]
    assert truth["lvus"] == [1, 1, 1] and len(header) == 11  # the arm: the message alone
    state = tmp_path / "rx.json"
    code, evs, err = decode(capsys, clip, key, state, "--link-parallel")
    assert code == 0, err
    assert [e["text"] for e in evs if e["event"] == "message"] == [MSG]
    assert [e["counter"] for e in evs if e["event"] == "authenticated"] == [1]
    assert json.loads(state.read_text())["receivers"]["arm1"]["last"] == 1
    # the same recording again: a replay, nothing executed
    code, evs, _ = decode(capsys, clip, key, state, "--link-parallel")
    assert code == 1 and not [e for e in evs if e["event"] == "message"]
    assert "replayed" in [e.get("kind") for e in evs if e["event"] == "error"]
    # read without --link-parallel the arm's session has no header: nothing is verified
    code, evs, _ = decode(capsys, clip, key, tmp_path / "other.json")
    assert code == 1 and not [e for e in evs if e["event"] == "message"]


def test_each_channel_of_a_hybrid_receiver_keeps_its_own_state(capsys, tmp_path, key):
    clip = simulate(capsys, tmp_path, key, "redundant.mkv")  # the same session on both
    state = tmp_path / "rx.json"
    code, evs, err = decode(capsys, clip, key, state)
    accepted = {e["channel"] for e in evs if e["event"] == "authenticated"}
    assert code == 0 and {"mbc", "lbc"} <= accepted, err
    rows = json.loads(state.read_text())["receivers"]
    for channel in sorted(accepted):
        slot = "arm1" if channel == "hybrid" else f"arm1@{channel}"
        assert rows[slot]["last"] == 1, rows
    code, evs, _ = decode(capsys, clip, key, state)  # every channel knows counter 1 now
    assert not [e for e in evs if e["event"] == "message"]
    assert {e["channel"] for e in evs if e.get("kind") == "replayed"} == accepted


def test_exchange_accounts_the_parallel_header(capsys):
    args = ("exchange", "Manipulation -> Handling -> Tool -> Nearest", "--loss", "0", "--json")
    code, alone, _ = run(capsys, *args)
    code2, split, _ = run(capsys, *args, "--link-parallel")
    alone, split = json.loads(alone), json.loads(split)
    assert code == code2 == 0 and alone["delivered"] == split["delivered"] == 1
    assert split["link_parallel"] == {"messages_on": "mbc", "header_on": "lbc"}
    assert split["time_s"] < alone["time_s"]


def test_link_info_prints_the_terms_and_costs(capsys):
    code, out, _ = run(capsys, "link-info", "--keys", "1", "--json")
    info = json.loads(out)
    assert code == 0 and info["forgery_per_attempt"] == "2^-20"
    assert info["lockout"]["guesses_first_day"] == 88
    row = info["rows"][0]
    assert row["mbc"]["authenticated_s"] > row["mbc"]["plain_s"]
    assert row["parallel"]["authenticated_s"] < row["mbc"]["authenticated_s"]


def test_parallel_needs_a_key_and_a_modality_with_two_sessions(capsys, tmp_path, key):
    code, _, err = run(capsys, "simulate", MSG, "--out", str(tmp_path / "a.mkv"),
                       "--link-parallel")
    assert code == 2 and "give --key" in err
    code, _, err = run(capsys, "simulate", "--modality", "mbc", "--key", str(key), MSG,
                       "--out", str(tmp_path / "a.mkv"), "--link-parallel")
    assert code == 2 and "one session at a time" in err


def test_a_parallel_exchange_through_the_simulator_both_ways(capsys):
    # the hybrid arm's message and its LED's header in one rendered clip, read by the hybrid
    # decoder; the receiver's ACK rendered on its LED and read back by the sender
    code, out, err = run(capsys, "exchange", MSG, "--video", "--loss", "0", "--json",
                         "--link-parallel")
    res = json.loads(out)
    assert code == 0, err
    assert (res["delivered"], res["executed"], res["accepted_wrong"]) == (1, [0], 0)
    assert res["clips_rendered"] == 2 and res["link_parallel"]["header_on"] == "lbc"
