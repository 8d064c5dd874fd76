"""The receiver's link answer through the real LED actuator, against the firmware core compiled
with gcc on a pseudo-terminal: `vbc decode --key --answer-actuator led` and the threaded pump a
live camera uses. What the firmware switched is read back as LVU symbols and checked by the
sender's own state machine (its tag must verify for the session's counter)."""

from __future__ import annotations

import json

import pytest

from vbc_core.cli import main
from vbc_core.grammar import encode_session, lvus_of, parse_session
from vbc_core.hookspecs import hookimpl
from vbc_core.link import ACK, NACK, Answer, Delivered, LinkSender, Transmit, answer_frame
from vbc_core.link_files import read_key
from vbc_core.link_loop import Actuation, AnswerPump
from vbc_core.plugins import get_plugin_manager

MSG = "Atomic -> Halt"
#: LED timings short enough to keep each answer near 3 s on the pty (the camera needs none)
FAST = {"pulse": 0.03, "gap": 0.03, "ipi": 0.08, "tc_pulse": 0.1, "lead_in": 0.05,
        "tail": 0.05}
FAST_ARGS = [a for k, v in FAST.items() for a in ("--answer-timing", f"{k}={v}")]


@pytest.fixture(scope="module")
def signed_video(signed_lbc_halt):
    """An authenticated session (counter 1) on the LED, rendered by the camera simulator
    (tests/conftest.py's signed_lbc_halt, shared with the link tests)."""
    key, video, _ = signed_lbc_halt
    return key, video


def lvus_from_led_log(transitions: list[tuple[int, int]]) -> list[list[int]]:
    """The sessions the LED showed, as LVU lists: on-runs longer than halfway between a pulse
    and a TC pulse are TC pulses, off-runs longer than halfway between a gap and an IPI end
    a burst; a symbol is a burst of short pulses between two TC bursts."""
    long_on = (FAST["pulse"] + FAST["tc_pulse"]) / 2
    burst_end = (FAST["gap"] + FAST["ipi"]) / 2
    bursts: list[list[bool]] = []
    current: list[bool] = []
    for (level, t0), (_, t1) in zip(transitions, transitions[1:], strict=False):
        d = (t1 - t0) / 1e6
        if level:
            current.append(d > long_on)
        elif d > burst_end and current:
            bursts.append(current)
            current = []
    if current:
        bursts.append(current)
    sessions, open_ = [], None
    for b in bursts:
        if all(b):  # a TC
            if open_ is None:
                open_ = []
            else:
                sessions.append(open_)
                open_ = None
        elif open_ is not None:
            assert not any(b), f"a burst mixing long and short pulses: {b}"
            open_.append(len(b))
    return sessions


def plain_lvus(g) -> list[int]:
    return lvus_of(encode_session(g, parse_session(g, MSG)))


def test_decode_answers_ack_on_the_led(signed_video, host_pty, tmp_path, capsys,
                                       default_grammar):
    key, video = signed_video
    state = tmp_path / "rx.json"
    code = main(["decode", "--modality", "lbc", "--key", str(key), "--link-state", str(state),
                 str(video), "--json", "--no-progress", "--answer-actuator", "led", "--port",
                 host_pty.port, *FAST_ARGS])
    out, err = capsys.readouterr()
    events = [json.loads(line) for line in out.splitlines()]
    assert code == 0, err
    assert [e["text"] for e in events if e["event"] == "message"] == [MSG]
    sent = [e for e in events if e["event"] == "answer_sent"]
    assert [(e["kind"], e["counter"]) for e in sent] == [("ack", 1)]
    names = [e["event"] for e in events]
    assert names.index("message") < names.index("answer") < names.index("answer_sent")
    shown = lvus_from_led_log(host_pty.transitions())
    assert shown == [sent[0]["lvu"]]
    # the sender's machine, with the same key, takes what the LED showed as its ACK
    sender = LinkSender(default_grammar, read_key(key))
    sender.send(plain_lvus(default_grammar))
    assert sender.answer(shown[0]) == [Delivered(1, 1)]
    assert json.loads(state.read_text())["receivers"]["arm1"]["last"] == 1


class _KillOnFirstSymbol:
    """An observer plugin that pulls the LED's port away once decoding has begun."""

    def __init__(self, host) -> None:
        self.host = host

    @hookimpl
    def vbc_on_symbol(self, symbol, channel) -> None:
        self.host.kill()


def test_vanished_led_port_is_one_line_and_loses_no_message(signed_video, host_pty, tmp_path,
                                                             capsys):
    key, video = signed_video
    state = tmp_path / "rx.json"
    pm = get_plugin_manager()
    killer = _KillOnFirstSymbol(host_pty)
    pm.register(killer, name="kill-led-port")
    try:
        code = main(["decode", "--modality", "lbc", "--key", str(key), "--link-state",
                     str(state), str(video), "--json", "--no-progress", "--answer-actuator",
                     "led", "--port", host_pty.port, *FAST_ARGS])
    finally:
        pm.pm.unregister(killer)
        pm.infos = [i for i in pm.infos if i.name != "kill-led-port"]
    out, err = capsys.readouterr()
    events = [json.loads(line) for line in out.splitlines()]
    assert code == 1
    assert err.count("\n") == 1 and "answer actuator led failed" in err and "vanished" in err
    assert [e["text"] for e in events if e["event"] == "message"] == [MSG]
    assert [e["counter"] for e in events if e["event"] == "answer_failed"] == [1]
    assert json.loads(state.read_text())["receivers"]["arm1"]["last"] == 1


def test_threaded_pump_shows_answers_in_order(host_pty, default_grammar, tmp_path, fixed_key):
    """What a live camera uses: answers queued while decoding goes on, shown in order."""
    key = read_key(fixed_key(tmp_path / "k.key"))
    answers = [Answer(ACK, 1, tuple(answer_frame(default_grammar, key, 1, ACK)), 1.0),
               Answer(NACK, 2, tuple(answer_frame(default_grammar, key, 2, NACK)), 2.0)]
    rows: list[dict] = []
    pump = AnswerPump(Actuation(get_plugin_manager(), "led", {"port": host_pty.port}, FAST),
                      threaded=True, report=rows.append, on_failure=rows.append)
    for a in answers:
        pump.submit(a)
    pump.close()
    assert [(r["event"], r["counter"]) for r in rows] == [("answer_sent", 1),
                                                          ("answer_sent", 2)]
    shown = lvus_from_led_log(host_pty.transitions())
    assert shown == [list(a.lvus) for a in answers]
    sender = LinkSender(default_grammar, key)
    sender.send(plain_lvus(default_grammar))
    assert sender.answer(shown[0]) == [Delivered(1, 1)]
    sender.send(plain_lvus(default_grammar))  # counter 2: its NACK asks for a retransmission
    assert isinstance(sender.answer(shown[1])[0], Transmit)
