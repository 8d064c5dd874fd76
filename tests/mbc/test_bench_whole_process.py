"""The benchmark's whole-process speed report (``speed.whole_process``, issue 28 item 6) on a
tiny busy clip: its fields and that the decode really went through ``vbc decode``'s path.
No timing is asserted (figures depend on the machine): only that they were measured."""

from __future__ import annotations

import cv2
import pytest
from vbc_bench.mbc import speed_table
from vbc_bench.whole import whole_process

from vbc_core.cli import _bench_summary


def test_whole_process_report_on_a_tiny_busy_clip():
    decoder = "staged"
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        wp = whole_process(decoder, seconds=0.3, seed=3, lanes=2, farneback_frames=3)
    finally:
        cv2.setNumThreads(threads)
    assert wp["decoder"] == decoder and "no sender" in wp["clip"] and "640x480" in wp["clip"]
    # every frame written was read back and decoded; no sender, so no session, no line
    assert wp["frames"] >= 9 and wp["sessions_opened"] == 0 and wp["json_lines"] == 0
    assert wp["cpu_s"] > 0 and wp["fps_cpu"] > 0 and wp["fps_wall"] > 0
    assert wp["farneback_frames"] == 3 and wp["farneback_full_frame_fps_cpu"] > 0
    assert wp["x_farneback"] == pytest.approx(
        (wp["cpu_s"] / wp["frames"]) * wp["farneback_full_frame_fps_cpu"], rel=0.05)
    assert wp["opencv_threads"] == 1
    speed = {"whole_process": wp, "dis": {"roi_fps_cpu": 1000.0}}
    rows = speed_table(speed, decoder)
    assert [r["fps_cpu"] for r in rows] == [wp["fps_cpu"], 1000.0,
                                            wp["farneback_full_frame_fps_cpu"]]
    text = _bench_summary({"speed": {"table": rows}})
    assert "whole process" in text and "x_farneback" in text
