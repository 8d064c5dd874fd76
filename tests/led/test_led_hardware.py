"""Opt-in: a real microcontroller flashed with firmware/vbc_led/vbc_led.ino.

Skipped unless ``VBC_LED_PORT`` names its serial port (e.g. ``VBC_LED_PORT=/dev/ttyACM0``).
What only hardware shows: the board answers the protocol and times a session on its own clock
within a few milliseconds of nominal.
"""

from __future__ import annotations

import os

import pytest
from vbc_lbc.encoder import encode
from vbc_led.actuator import LedActuator

PORT = os.environ.get("VBC_LED_PORT")
pytestmark = [pytest.mark.hardware,
              pytest.mark.skipif(not PORT, reason="set VBC_LED_PORT to a flashed board's port")]


def test_real_board_runs_a_session_on_time():
    schedule = encode([1, 1, 1])  # Atomic -> Halt
    with LedActuator(PORT) as led:
        assert led.version()["proto"]
        result = led.send(schedule)
        assert result.steps > 0
        assert result.device_s is not None
        assert abs(result.device_s - result.nominal_s) < 0.01
        assert led.status()["state"] in ("DONE", "IDLE")
