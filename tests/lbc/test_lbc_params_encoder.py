"""LBC parameters (the derived defaults) and the encoder (LVU -> LED schedule -> CSV)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from vbc_lbc.encoder import LedScheduleError, encode, read_led_schedule_csv
from vbc_lbc.params import LedParams, LedParamsError


def test_defaults_sample_every_pulse_and_gap_at_30fps() -> None:
    p = LedParams()
    assert p.min_samples(30.0) >= 2  # even with jitter every pulse and gap is seen twice
    period = 1 / 30
    # worst measured gap (one frame error + one dropped frame) stays below the IPI threshold
    assert p.gap + 2 * period < p.off_threshold < p.ipi - 2 * period
    assert p.pulse + 2 * period < p.on_threshold < p.tc_pulse - 2 * period
    # two pulses run together by a lost gap still read as short, not as a TC pulse
    assert 2 * p.pulse + p.gap < p.on_threshold


def test_rate_in_lvu_per_second() -> None:
    p = LedParams()
    assert p.symbol_duration(3) == pytest.approx(0.9)
    assert p.lvu_per_second(3.0) == pytest.approx(3 / 0.9)
    assert p.lvu_per_second(1.0) == pytest.approx(2.0)


@pytest.mark.parametrize(
    "kwargs",
    [{"pulse": 0}, {"ipi": 0.05}, {"tc_pulse": 0.05}, {"color": "octarine"}, {"tc_pulses": 0},
     {"hues": ((10, 200),)}, {"lead_in": -1}],
)
def test_bad_params_raise(kwargs: dict) -> None:
    with pytest.raises(LedParamsError):
        LedParams(**kwargs)
    with pytest.raises(LedParamsError):
        LedParams.from_options(bogus=1)


def test_schedule_structure() -> None:
    p = LedParams()
    s = encode([2, 1], p)
    on_starts = s.t[s.on == 1]
    widths = np.diff(np.append(s.t, s.duration))[s.on == 1]
    assert widths.tolist() == pytest.approx([0.6, 0.6, 0.1, 0.1, 0.1, 0.6, 0.6])
    assert on_starts[0] == pytest.approx(p.lead_in)
    assert s.duration == pytest.approx(
        p.lead_in + 2 * p.tc_duration() + p.symbol_duration(2) + p.symbol_duration(1)
        - p.ipi + p.tail
    )
    summary = s.summary()
    assert summary["pulses"] == 7 and summary["lvu"] == 3 and summary["symbols"] == 2
    assert summary["lvu_per_s"] == pytest.approx(3 / (p.symbol_duration(2) + p.symbol_duration(1)))


def test_sampling_and_exposure_integration() -> None:
    s = encode([1], LedParams(lead_in=0.4))
    assert s.level([0.0, 0.39, 0.41, 1.05, 1e6]).tolist() == [0, 0, 1, 0, 0]
    assert s.on_fraction(0.35, 0.45)[0] == pytest.approx(0.5)
    assert s.on_fraction(0.5, 0.6)[0] == pytest.approx(1.0)


def test_csv_header_and_round_trip(tmp_path) -> None:
    s = encode([3, 1, 2])
    path = s.write_csv(tmp_path / "out.csv")
    lines = path.read_text().splitlines()
    assert lines[0] == "t,on"
    assert lines[1] == "0.000000,0" and lines[-1].endswith(",0")
    back = read_led_schedule_csv(path)
    assert np.allclose(back.t, s.t) and (back.on == s.on).all()
    assert back.duration == pytest.approx(s.duration)


@pytest.mark.parametrize(
    "text",
    ["time,on\n0,0\n", "t,on\n0,2\n", "t,on\n0.5,0\n", "t,on\n0,0\n1,1\n", "t,on\n0,0\n2,1\n1,0\n",
     "t,on\n0,x\n", "t,on\n0,0,1\n", "t,on\n"],
)
def test_bad_csv_raises(tmp_path, text: str) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(LedScheduleError):
        read_led_schedule_csv(path)
    with pytest.raises(LedScheduleError):
        read_led_schedule_csv(tmp_path / "missing.csv")


def test_bad_lvus_raise() -> None:
    for bad in ([0], [1, -2], [True], [1.5]):
        with pytest.raises(LedScheduleError):
            encode(bad)


def _bursts(s) -> list[int]:
    """Pulses per burst, reading the schedule back with the decoder's thresholds."""
    p = s.params
    edges = np.append(s.t, s.duration)
    out, count = [], 0
    for level, width in zip(s.on, np.diff(edges), strict=True):
        if level:
            count += 1
        elif count and width >= p.off_threshold:
            out.append(count)
            count = 0
    return out + ([count] if count else [])


@settings(max_examples=40, deadline=None)
@given(st.lists(st.integers(1, 12), max_size=12))
def test_every_symbol_is_a_burst_between_tcs(lvus: list[int]) -> None:
    s = encode(lvus)
    assert _bursts(s) == [2, *lvus, 2]
