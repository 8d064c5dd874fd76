"""The guide shows each step of the session: images per step, a video of the whole path."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from vbc_human import HUMAN_MOTION, HumanError, render_guide
from vbc_human.guide import main
from vbc_mbc.encoder import encode


def test_one_image_per_step(tmp_path: Path) -> None:
    lvus = [3, 1]
    out = render_guide(lvus, tmp_path / "steps", fps=10, size=(320, 240), lead_s=0.5)
    steps = [s for s in encode(lvus, HUMAN_MOTION).segments if s.kind != "dwell"]
    images = sorted(out.glob("*.png"))
    assert len(images) == len(steps)  # 7 + lead-in + 2 arcs + lead-out + 7
    first, arc = cv2.imread(str(images[0])), cv2.imread(str(images[8]))
    assert first.shape == (240, 320, 3)
    orange = np.array([30, 140, 240])
    # The highlighted step is drawn in orange, and the arc's highlight is longer than a stroke's.
    n_first = int(np.sum(np.all(np.abs(first.astype(int) - orange) < 30, axis=2)))
    n_arc = int(np.sum(np.all(np.abs(arc.astype(int) - orange) < 30, axis=2)))
    assert 0 < n_first < n_arc


def test_video_covers_the_session(tmp_path: Path) -> None:
    out = render_guide([2], tmp_path / "g.avi", fps=10, size=(160, 120), lead_s=1.0)
    cap = cv2.VideoCapture(str(out))
    n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    cap.release()
    duration = encode([2], HUMAN_MOTION).duration
    assert n == pytest.approx((1.0 + duration + 1.0) * 10, abs=2)


def test_console_script(tmp_path: Path, capsys) -> None:
    assert main(["--lvus", "2,1", "--out", str(tmp_path / "s"), "--fps", "5"]) == 0
    assert "2 symbols" in capsys.readouterr().out
    assert main(["--lvus", "2,x", "--out", str(tmp_path / "t")]) == 2
    assert "error" in capsys.readouterr().err


def test_bad_input() -> None:
    with pytest.raises(HumanError):
        render_guide([0], "x.avi")
    with pytest.raises(HumanError):
        render_guide([1], "/nonexistent/dir/x.avi")
