"""The real pyserial actuator against the firmware core running on a pseudo-terminal."""

from __future__ import annotations

import threading
import time

import pytest
import serial
from vbc_lbc.encoder import encode
from vbc_lbc.params import LedParams
from vbc_led.actuator import LedActuator, LedActuatorError, LedDeviceError

# a short but realistic schedule: 30 ms pulses keep the test well under a second
FAST = LedParams(pulse=0.03, gap=0.03, ipi=0.08, tc_pulse=0.1, lead_in=0.05, tail=0.05)


def test_version_and_status(host_pty) -> None:
    with LedActuator(host_pty.port, timeout=2.0) as led:
        assert led.version()["proto"] == "1"
        assert led.max_steps == 256
        assert led.status()["state"] == "IDLE"


def test_schedule_timing_measured_from_the_host_log(host_pty) -> None:
    schedule = encode([2, 1, 3], FAST)
    with LedActuator(host_pty.port, timeout=2.0) as led:
        result = led.send(schedule)
        assert led.status()["state"] == "DONE"
    assert result.steps == len(schedule.steps())
    # the device's own elapsed time is the schedule's to within its loop latency
    assert result.device_s == pytest.approx(schedule.duration, abs=0.02)
    assert result.to_json()["nominal_s"] == pytest.approx(schedule.duration)
    edges = host_pty.transitions()[1:]  # drop the boot "LED 0"
    levels = [lv for lv, _ in edges]
    nominal = [(int(v), float(t)) for t, v in zip(schedule.t, schedule.on, strict=True)][1:]
    assert levels == [v for v, _ in nominal]
    t0 = edges[0][1] / 1e6 - nominal[0][1]
    errors = [abs(t / 1e6 - t0 - tn) for (_, t), (_, tn) in zip(edges, nominal, strict=True)]
    # generous bound: the machine is shared; the point is every edge and no drift
    assert max(errors) < 0.015, errors


def test_device_errors_are_clear_and_recoverable(host_pty) -> None:
    with LedActuator(host_pty.port, timeout=2.0) as led:
        with pytest.raises(LedDeviceError, match="STATE"):
            led.command("START")
        with pytest.raises(LedDeviceError, match="UNKNOWN"):
            led.command("JUMP")
        assert led.command("PING").word == "PONG"


def test_malformed_raw_lines_over_pyserial(host_pty) -> None:
    with serial.serial_for_url(host_pty.port, timeout=1.0) as port:
        port.write(b"\n" + b"\xff\xfe garbage\n" + b"Z" * 200 + b"\nSTEP 1 5\nPING\n")
        lines: list[str] = []
        while len(lines) < 6 and (not lines or lines[-1] != "OK PONG"):
            line = port.readline().decode(errors="replace").strip()
            assert line, f"no reply after {lines}"
            if not line.startswith("EVT"):  # the boot banner may or may not still be queued
                lines.append(line)
    assert [ln.split()[1] for ln in lines] == ["SYNTAX", "TOOLONG", "STATE", "PONG"]
    assert lines[0] == "ERR SYNTAX non-ASCII byte in line"


def test_too_long_schedule_is_refused_before_sending(host_pty) -> None:
    with LedActuator(host_pty.port, timeout=2.0) as led:
        with pytest.raises(LedActuatorError, match="at most 256"):
            led.send([9] * 20)


def test_port_vanishing_mid_schedule(host_pty) -> None:
    schedule = encode([1, 1, 1, 1, 1, 1], FAST)
    with LedActuator(host_pty.port, timeout=2.0) as led:
        led.load(schedule)
        led.start()
        threading.Timer(0.15, host_pty.kill).start()
        t = time.monotonic()
        with pytest.raises(LedActuatorError, match="vanished"):
            led.wait()
        assert time.monotonic() - t < 2.0


def test_missing_port_and_no_firmware() -> None:
    with pytest.raises(LedActuatorError, match="cannot open LED port"):
        LedActuator("/dev/does-not-exist-vbc", timeout=0.2)
    # loop:// echoes our own lines back: a port with no firmware behind it
    with pytest.raises(LedActuatorError, match="no vbc_led firmware answered"):
        LedActuator("loop://", timeout=0.3, boot_wait=0.3)


def test_plugin_factory_and_log(host_pty, tmp_path) -> None:
    from vbc_core.plugins import get_plugin_manager

    spec = get_plugin_manager().actuator("led")
    assert spec.modality == "lbc"
    with pytest.raises(LedActuatorError, match="needs --port"):
        spec.factory()
    with pytest.raises(LedActuatorError, match="does not take host"):
        spec.factory(port=host_pty.port, host="10.0.0.1")
    log = tmp_path / "sent.csv"
    led = spec.factory(port=host_pty.port, log=str(log), pulse=0.03, gap=0.03, ipi=0.08,
                       tc_pulse=0.1, lead_in=0.05, tail=0.05)
    with led:
        result = led.send([1], meta={"text": "Atomic -> Halt"})
    assert result.to_json()["text"] == "Atomic -> Halt"
    assert log.read_text().startswith("t,on\n")
