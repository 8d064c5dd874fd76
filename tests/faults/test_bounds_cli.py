"""Numbers from flags and files at the command line: one line on stderr, non-zero, no output.

The cases are issue 30's probes: bad ``--config`` values, huge numbers in message text, LVU
lists with non-ASCII digits, simulator flags out of their documented ranges.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from vbc_core.cli import main

ROOT = Path(__file__).resolve().parents[2]


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def one_error_line(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err and lines[0].startswith("vbc"), err
    return lines[0]


@pytest.mark.parametrize("modality, toml, key", [
    ("mbc", "[search]\ncrop_pad = 0", "crop_pad"),
    ("mbc", "[window]\nmargin = -1", "margin"),
    ("mbc", "[search]\nfinest_scale = -3", "finest_scale"),
    ("mbc", "[search]\ngate_k = nan", "gate_k"),
    ("mbc", "[search]\npre_blur = inf", "pre_blur"),
    ("mbc", "[window]\nmargin = nan", "margin"),
    ("mbc", "[buffer]\nseconds = 1" + "0" * 400, "seconds"),
    ("mbc", "[decoder.search]\nthreshold = [1, 2]", "threshold"),
    ("mbc", "decoder = 5", "decoder"),
    ("mbc", "gate_k = 3.0", "gate_k"),  # a key of the removed legacy decoder
    ("lbc", 'v_min = "bright"', "v_min"),
    ("lbc", "pulse = -0.1", "pulse"),
    ("lbc", "hues = [[10, 400]]", "hue"),
    ("hybrid", 'fill = 3', "fill"),
    ("hybrid", "[mbc.search]\ngate_k = nan", "gate_k"),
    ("hybrid", "lbc = 3", "lbc"),
    ("mbc", "a = " + "[" * 3000 + "]" * 3000, "nested too deeply"),
])
def test_a_bad_config_is_one_line_naming_file_and_key(tmp_path, capsys, modality, toml, key):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(toml + "\n", encoding="utf-8")
    video = tmp_path / "never-opened.mp4"  # the config is checked before the video
    code, out, err = run(capsys, "decode", str(video),
                         "--modality", modality, "--config",
                         str(cfg), "--no-progress")
    line = one_error_line(err)
    assert code != 0 and out == ""
    assert str(cfg) in line and key in line, line
    assert "no such" not in line  # the video was never looked at


def test_a_bad_config_exits_non_zero_with_one_line_from_the_installed_command(tmp_path):
    """The same through a real process (stderr as a user sees it, warnings included)."""
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[search]\ngate_k = nan\n", encoding="utf-8")
    proc = subprocess.run([sys.executable, "-m", "vbc_core.cli", "decode", "x.mp4",
                           "--config", str(cfg)],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": f"{ROOT}:{ROOT / 'plugins'}"})
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.splitlines() == [
        f"vbc: error: config {cfg}: staged search parameter gate_k must be a number in "
        "[0, 20], got nan"]


@pytest.mark.parametrize("toml, options", [
    ("[decoder.search]\ngate_k = 3\n[decoder.window]\nmargin = 2.0\n", ()),
    ("[search]\ngate_k = 3\n", ("--decoder", "staged")),
])
def test_a_good_config_still_reaches_the_video(tmp_path, capsys, toml, options):
    cfg = tmp_path / "good.toml"
    cfg.write_text(toml, encoding="utf-8")
    code, _, err = run(capsys, "decode", str(tmp_path / "missing.mp4"), *options, "--config",
                       str(cfg))
    assert code != 0 and "missing.mp4" in one_error_line(err)


def test_a_5000_digit_integer_is_a_range_error_naming_its_value_type(capsys):
    code, out, err = run(capsys, "encode",
                         "Movement -> TCPMovement -> Self -> Integer -> " + "7" * 5000)
    line = one_error_line(err)
    assert code == 2 and out == ""
    assert "Integer value" in line and "5000 digits" in line and "out of range" in line
    assert len(line) < 300


def test_a_long_list_literal_is_refused_in_one_short_line(capsys):
    code, _, err = run(capsys, "encode",
                       "Movement -> TCPMovement -> Self -> IntegerVector -> [" + "1" * 5000 + "]")
    assert code == 2 and len(one_error_line(err)) < 300


@pytest.mark.parametrize("text", ["1_0", "\u0663,1", "\uff13", "+3", "3.0", "0", "-1",
                                  "1" * 10, "3;1"])
def test_parse_takes_only_ascii_digits(capsys, text):
    code, out, err = run(capsys, "parse", text)
    line = one_error_line(err)
    assert code == 2 and out == "" and "is not an LVU count" in line


def test_parse_takes_commas_and_spaces(capsys):
    code, out, _ = run(capsys, "parse", "1, 1 1")
    assert code == 0 and "Halt" in out


@pytest.mark.parametrize("flags, key", [
    (["--distractors", "1000000"], "distractors"),
    (["--distance", "0.2"], "distance"),
    (["--distance", "20"], "distance"),
    (["--fps", "1000"], "fps"),
    (["--seed", "-1"], "seed"),
])
def test_simulator_flags_out_of_range_write_nothing(tmp_path, capsys, flags, key):
    out_file = tmp_path / "halt.mp4"
    code, out, err = run(capsys, "simulate", "Atomic -> Halt", "--out", str(out_file), *flags)
    line = one_error_line(err)
    assert code != 0 and out == ""
    assert f"simulator option {key} must be" in line, line
    assert list(tmp_path.iterdir()) == []  # no broken file left behind


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "3m"])
def test_number_flags_must_be_finite_numbers(tmp_path, capsys, value):
    with pytest.raises(SystemExit) as info:
        main(["simulate", "Atomic -> Halt", "--out", str(tmp_path / "x.mp4"), "--distance",
              value])
    _, err = capsys.readouterr()
    assert info.value.code == 2
    assert "--distance" in one_error_line(err)


def test_bench_jobs_are_bounded(capsys):
    code, out, err = run(capsys, "bench", "--jobs", "100000")
    assert code == 2 and out == "" and "--jobs must be 1..64" in one_error_line(err)


def test_exchange_counts_are_bounded(capsys):
    code, out, err = run(capsys, "exchange", "Atomic -> Halt", "--runs", "100000000")
    assert code == 2 and out == "" and "--runs must be 1..100000" in one_error_line(err)
    code, out, err = run(capsys, "exchange", "Atomic -> Halt", "--turnaround", "1e9")
    assert code == 2 and "--turnaround must be 0..600 s" in one_error_line(err)
