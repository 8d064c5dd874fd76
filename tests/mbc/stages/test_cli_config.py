"""``vbc decode --decoder staged --config FILE``: the staged decoder's nested tables."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from vbc_core.cli import main

GOOD = """
[search]
scale = 0.4
[window]
corners = false
lost_timeout = 1.5
[reader]
max_pace = 3.0
[reader.calibration]
min_ends = 9
"""


@pytest.fixture
def still(tmp_path):
    """Half a second of a still 96x64 view (opens no session)."""
    out = tmp_path / "still.mkv"
    w = cv2.VideoWriter(str(out), cv2.VideoWriter_fourcc(*"FFV1"), 30.0, (96, 64))
    rng = np.random.default_rng(0)
    frame = rng.integers(0, 255, (64, 96, 3)).astype(np.uint8)
    for _ in range(15):
        w.write(frame)
    w.release()
    return out


def _run(tmp_path, capsys, text: str, video, *extra: str) -> tuple[int, str, str]:
    cfg = tmp_path / "c.toml"
    cfg.write_text(text)
    capsys.readouterr()
    rc = main(["decode", "--modality", "mbc", "--decoder", "staged", "--config", str(cfg),
               str(video), "--json", "--no-progress", *extra])
    out, err = capsys.readouterr()
    return rc, out, err


def test_nested_tables_are_accepted(tmp_path, capsys, still):
    # the clip is decoded (no sender in it: exit 3), the configuration is no error
    rc, out, err = _run(tmp_path, capsys, GOOD, still)
    assert rc == 3 and out == "" and "no sender seen" in err and "config" not in err
    # and with several senders, whose coordinator takes the same tables
    rc, _, err = _run(tmp_path, capsys, GOOD, still, "--max-senders", "2")
    assert rc == 3 and "no sender seen" in err and "config" not in err


@pytest.mark.parametrize("text, named", [
    ("[search]\nscale = 2.0\n", "scale"),
    ("[serch]\nscale = 0.4\n", "serch"),
    ("[window]\ncorner = true\n", "corner"),
    ("[reader]\nmax_pace = nan\n", "max_pace"),
    ("[reader.calibration]\nmin_ends = 3\n", "min_ends"),
    ("[reader]\ncalibration = 3\n", "calibration"),
    ("search = 3\n", "search"),
    ("gate_k = 3.0\n", "gate_k"),  # a legacy key: no table of the staged decoder
    ("[lookback]\nrecentre = -1.0\n", "recentre"),
])
def test_a_bad_key_or_value_is_one_line_naming_it(tmp_path, capsys, text, named):
    # refused before any video is opened: the clip need not exist
    rc, out, err = _run(tmp_path, capsys, text, tmp_path / "none.mkv")
    lines = err.strip().splitlines()
    assert rc != 0 and out == ""
    assert len(lines) == 1 and lines[0].startswith("vbc: error: config ") and named in lines[0]
    assert "Traceback" not in err
