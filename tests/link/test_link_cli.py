"""The link layer through the `vbc` command: keygen, encode/parse with --key, exchange."""

from __future__ import annotations

import json
import os
import stat

import pytest

from vbc_core.cli import main
from vbc_core.link import LinkError, LinkKey
from vbc_core.link_files import read_key, write_key

MSG = "Manipulation -> Handling -> Tool -> Nearest"


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def keys(tmp_path, fixed_key):
    """Two pairs' keys from fixed bytes (the same sender id), so every run renders the same
    clips; `vbc keygen` itself is tested below."""
    return fixed_key(tmp_path / "k1.key", seed=1), fixed_key(tmp_path / "k2.key", seed=2)


def encoded(capsys, *argv) -> list[int]:
    code, out, _ = run(capsys, "encode", MSG, "--json", *argv)
    assert code == 0
    return json.loads(out)["lvu"]


def parsed(capsys, lvus, *argv):
    code, out, err = run(capsys, "parse", ",".join(map(str, lvus)), "--json", *argv)
    return code, json.loads(out)


def test_keygen_writes_a_private_file_and_never_prints_the_key(capsys, tmp_path):
    k1 = tmp_path / "k1.key"
    code, out, err = run(capsys, "keygen", str(k1), "--sender", "arm1")
    assert code == 0 and "mode 0600" in err
    assert stat.S_IMODE(os.stat(k1).st_mode) == 0o600
    secret = json.loads(k1.read_text())["key"]
    assert len(bytes.fromhex(secret)) == 32 and secret not in out + err
    code, out, err = run(capsys, "keygen", str(k1))
    assert code != 0 and "exists" in err and secret not in out + err
    assert json.loads(k1.read_text())["key"] == secret  # not replaced without --force
    assert run(capsys, "keygen", str(k1), "--force")[0] == 0
    assert json.loads(k1.read_text())["key"] != secret  # a new random secret


def test_a_written_key_reads_back_and_is_private(tmp_path):
    key = LinkKey(bytes(range(32)), "arm7")
    path = tmp_path / "fixed.key"
    assert write_key(path, key) is key
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600
    back = read_key(path)
    assert (back.secret, back.sender) == (key.secret, key.sender)
    with pytest.raises(LinkError, match="exists"):
        write_key(path, LinkKey(bytes(32), "arm7"))
    assert read_key(path).secret == key.secret  # kept without force
    write_key(path, LinkKey(bytes(32), "arm7"), force=True)
    assert read_key(path).secret == bytes(32)


def test_authenticated_round_trip_and_refusals(keys, capsys, tmp_path):
    k1, k2 = keys
    lvus = encoded(capsys, "--key", str(k1), "--counter", "7")
    code, rep = parsed(capsys, lvus, "--key", str(k1))
    assert code == 0 and [m["text"] for m in rep["messages"]] == [MSG]
    assert rep["authenticated"] == 7 and rep["answers"][0]["kind"] == "ack"
    # another key
    code, rep = parsed(capsys, lvus, "--key", str(k2))
    assert code == 1 and rep["messages"] == [] and rep["errors"][0]["kind"] == "unauthenticated"
    # one symbol changed, anywhere: header or message
    for pos in (0, 5, len(lvus) - 3):
        flipped = list(lvus)
        flipped[pos] = flipped[pos] + 1 if flipped[pos] < 4 else flipped[pos] - 1
        code, rep = parsed(capsys, flipped, "--key", str(k1))
        assert code == 1 and rep["messages"] == []
        assert "unauthenticated" in [e["kind"] for e in rep["errors"]]
    # a replayed counter, across runs, through the state file
    state = tmp_path / "state.json"
    code, rep = parsed(capsys, lvus, "--key", str(k1), "--link-state", str(state))
    assert code == 0 and len(rep["messages"]) == 1
    code, rep = parsed(capsys, lvus, "--key", str(k1), "--link-state", str(state))
    assert code == 1 and rep["messages"] == [] and rep["errors"][0]["kind"] == "replayed"
    assert json.loads(state.read_text())["receivers"]["arm1"]["last"] == 7
    assert k1.read_text() not in state.read_text()


def test_sender_counter_advances_in_the_state_file(keys, capsys, tmp_path):
    k1, _ = keys
    state = tmp_path / "send.json"
    first = encoded(capsys, "--key", str(k1), "--link-state", str(state))
    second = encoded(capsys, "--key", str(k1), "--link-state", str(state))
    assert first != second
    assert json.loads(state.read_text())["senders"]["arm1"]["next_counter"] == 3
    rx = tmp_path / "rx.json"
    for lvus in (first, second):
        assert parsed(capsys, lvus, "--key", str(k1), "--link-state", str(rx))[0] == 0


def test_bad_key_file_is_one_line(capsys, tmp_path):
    bad = tmp_path / "bad.key"
    bad.write_text("not a key")
    code, out, err = run(capsys, "encode", MSG, "--key", str(bad))
    assert code == 1 and err.count("\n") == 1 and "not a vbc key file" in err


def test_exchange_json(capsys):
    code, out, _ = run(capsys, "exchange", MSG, "Atomic -> Halt", "--loss", "0.3", "--seed",
                       "3", "--json")
    rep = json.loads(out)
    assert code == 0 and rep["messages"] == 2 and rep["accepted_wrong"] == 0
    assert rep["executed"] == sorted(set(rep["executed"]))
    assert rep["time_s"] > 0 and rep["attempts"] >= 2
    code, out, err = run(capsys, "exchange", MSG, "--loss", "1.5")
    assert code == 2 and "--loss" in err


def test_video_exchange_end_to_end(capsys):
    """Arm -> receiver camera through the MBC simulator and decoder, LED -> sender camera
    through the LBC ones: the shortest message, no extra loss."""
    code, out, _ = run(capsys, "exchange", "Atomic -> Halt", "--video", "--loss", "0",
                       "--seed", "0", "--max-attempts", "2", "--json")
    rep = json.loads(out)
    assert code == 0
    assert rep["delivered"] == 1 and rep["executed"] == [0] and rep["accepted_wrong"] == 0
    assert rep["clips_rendered"] >= 2  # at least one session each way


def test_send_dry_run_sends_the_authenticated_session(keys, capsys):
    k1, _ = keys
    code, plain, err = run(capsys, "send", "--actuator", "ur5e", "--dry-run", "Atomic -> Halt")
    assert code == 0 and "(3 symbols)" in err
    code, signed, err = run(capsys, "send", "--actuator", "ur5e", "--dry-run", "--key", str(k1),
                            "--counter", "2", "Atomic -> Halt")
    assert code == 0 and "14 symbols, authenticated as counter 2" in err
    assert json.loads(signed)["duration_s"] > json.loads(plain)["duration_s"]


def test_simulate_and_decode_with_key_then_replayed(signed_lbc_halt, capsys, tmp_path):
    """The light modality (the quicker clip): an authenticated session rendered (`vbc
    simulate --key --link-state`, once in tests/conftest.py), decoded and verified; the same
    video shown again is refused as replayed."""
    k1, video, tx = signed_lbc_halt
    assert json.loads(tx.read_text())["senders"]["arm1"]["next_counter"] == 2  # 1 was sent
    rx = tmp_path / "rx.json"
    argv = ("decode", "--modality", "lbc", "--key", str(k1), "--link-state", str(rx),
            str(video), "--json", "--no-progress")
    code, out, _ = run(capsys, *argv)
    events = [json.loads(line) for line in out.splitlines()]
    assert code == 0
    assert [e["text"] for e in events if e["event"] == "message"] == ["Atomic -> Halt"]
    assert [e["counter"] for e in events if e["event"] == "authenticated"] == [1]
    code, out, _ = run(capsys, *argv)
    events = [json.loads(line) for line in out.splitlines()]
    assert code == 1 and not [e for e in events if e["event"] == "message"]
    assert [e["kind"] for e in events if e["event"] == "error"] == ["replayed"]
