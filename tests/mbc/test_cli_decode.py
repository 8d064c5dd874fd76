"""`vbc simulate` then `vbc decode` as a user runs them: JSON lines, the plot, the overlay."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import pytest

from vbc_core.cli import _with_truth, main
from vbc_core.plotting import trace_points


@pytest.fixture(scope="module")
def clip(halt_clip) -> Path:
    """A short simulated session (three 1-LVU arcs at 2 m, in the default container) and its
    ground truth."""
    return halt_clip


def test_decode_json_lines_carry_the_session_and_its_message(clip, capsys) -> None:
    capsys.readouterr()
    assert main(["decode", "--modality", "mbc", str(clip), "--json", "--no-progress"]) == 0
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    kinds = [x["event"] for x in lines]
    assert kinds == ["session_start", "symbol", "symbol", "symbol", "message", "session_end"]
    assert all(x["channel"] == "mbc" and "frame" in x and "t" in x for x in lines)
    assert [x["lvu"] for x in lines if x["event"] == "symbol"] == [1, 1, 1]
    assert lines[4]["text"] == "Atomic -> Halt"
    assert lines[-1]["clean"] is True


def test_the_plot_shows_every_symbol_against_the_ground_truth(clip, tmp_path) -> None:
    from vbc_mbc.stages.pipeline import StagedDecoder

    dec = StagedDecoder()
    cap = cv2.VideoCapture(str(clip))
    index = 0
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        dec.process(frame, index / 30.0, index)
        index += 1
    cap.release()
    dec.finish()
    trace = _with_truth(dec.trace(), clip.with_suffix(".json"))
    points = trace_points(trace)
    # the cross's and the lead-in's strokes are no symbols: only the three arcs are points
    assert list(points) == [""] and len(points[""]) == 3
    assert all(p["decoded"] == p["expected"] == 1 for p in points[""])
    assert all(abs(p["measured"] - 1.0) < 0.3 for p in points[""])
    pytest.importorskip("matplotlib")
    png = tmp_path / "plot.png"
    assert main(["decode", "--modality", "mbc", str(clip), "--plot", str(png),
                 "--no-progress"]) == 0
    assert png.stat().st_size > 10_000


def test_trace_points_per_channel_and_without_truth(tmp_path) -> None:
    trace = [{"kind": "cross", "raw": None, "lvu": None, "frame_start": 0, "frame_end": 9},
             {"kind": "arc", "raw": 2.1, "lvu": 2, "frame_start": 10, "frame_end": 30,
              "channel": "mbc"},
             {"measured": 3.2, "lvu": 3, "t": 1.0, "channel": "lbc"}]
    points = trace_points(trace)
    assert points == {"mbc": [{"measured": 2.1, "decoded": 2, "expected": None}],
                      "lbc": [{"measured": 3.2, "decoded": 3, "expected": None}]}
    # no ground truth next to the video: the trace is left as it is
    assert _with_truth(trace, tmp_path / "none.json") == trace
    (tmp_path / "bad.json").write_text("[1, 2")
    assert _with_truth(trace, tmp_path / "bad.json") == trace


def test_decode_writes_an_annotated_video_of_every_frame(clip, tmp_path, capsys) -> None:
    out = tmp_path / "overlay.mp4"
    assert main(["decode", "--modality", "mbc", str(clip), "--annotate", str(out),
                 "--no-progress"]) == 0
    assert "Atomic -> Halt" in capsys.readouterr().out
    src, ann = cv2.VideoCapture(str(clip)), cv2.VideoCapture(str(out))
    n_src = int(src.get(cv2.CAP_PROP_FRAME_COUNT))
    n_ann = int(ann.get(cv2.CAP_PROP_FRAME_COUNT))
    size = (int(ann.get(cv2.CAP_PROP_FRAME_WIDTH)), int(ann.get(cv2.CAP_PROP_FRAME_HEIGHT)))
    src.release()
    ann.release()
    assert n_ann == n_src > 0 and size == (640, 480)
