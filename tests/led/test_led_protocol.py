"""The host-side protocol helpers: formatting, parsing, microsecond steps."""

from __future__ import annotations

import pytest
from vbc_lbc.encoder import encode
from vbc_led.protocol import (
    LedProtocolError,
    format_command,
    parse_reply,
    schedule_steps_us,
)


def test_format_command_is_one_ascii_line() -> None:
    assert format_command("STEP", 1, 100000) == b"STEP 1 100000\n"
    with pytest.raises(LedProtocolError):
        format_command("STEP", "x" * 60)
    with pytest.raises(LedProtocolError):
        format_command("PING\nSTART")


def test_parse_replies() -> None:
    r = parse_reply("OK VERSION vbc_led fw=1.0.0 proto=1 max_steps=256")
    assert (r.kind, r.word) == ("OK", "VERSION")
    assert (r.fields["proto"], r.fields["max_steps"]) == ("1", "256")
    e = parse_reply("ERR RANGE step count must be 1..256")
    assert (e.kind, e.word, e.text) == ("ERR", "RANGE", "step count must be 1..256")
    assert parse_reply("EVT DONE steps=3 us=152500").fields == {"steps": "3", "us": "152500"}
    for junk in ("", "PING", "hello world", "OK"):
        with pytest.raises(LedProtocolError):
            parse_reply(junk)


def test_steps_round_boundaries_not_durations() -> None:
    # 1000 steps of 1/3 s: rounding each duration would drift by ~333 us; boundaries do not
    steps = [(i % 2, 1 / 3) for i in range(1000)]
    us = schedule_steps_us(steps)
    assert sum(d for _, d in us) == round(1000 / 3 * 1e6)
    assert {d for _, d in us} <= {333333, 333334}


def test_steps_merge_and_validate() -> None:
    assert schedule_steps_us([(0, 0.1), (0, 0.2), (1, 0.0), (1, 0.05)]) == [(0, 300000), (1, 50000)]
    with pytest.raises(LedProtocolError):
        schedule_steps_us([])
    with pytest.raises(LedProtocolError):
        schedule_steps_us([(2, 0.1)])
    with pytest.raises(LedProtocolError):
        schedule_steps_us([(1, 3000.0)])


def test_encoded_schedule_becomes_steps() -> None:
    schedule = encode([3, 1])
    us = schedule_steps_us(schedule.steps())
    assert sum(d for _, d in us) == round(schedule.duration * 1e6)
    assert sum(1 for level, _ in us if level) == 2 + 3 + 1 + 2  # TC + bursts + TC
