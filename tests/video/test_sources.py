"""Frame sources: timestamps, truncation, bad input, release, plugin registration."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from vbc_video import (
    FileSource,
    FramesSource,
    VideoOpenError,
    VideoSourceError,
    VideoTruncatedError,
    open_source,
)
from vbc_video.plugin import vbc_frame_sources


def _write(path: Path, n: int = 20, fps: float = 25.0) -> Path:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (64, 48))
    assert writer.isOpened()
    for i in range(n):
        img = np.zeros((48, 64, 3), np.uint8)
        cv2.circle(img, (5 + 2 * i, 24), 4, (255, 255, 255), -1)
        writer.write(img)
    writer.release()
    return path


def test_file_source_yields_all_frames_with_timestamps(tmp_path: Path) -> None:
    path = _write(tmp_path / "clip.avi")
    with open_source(str(path)) as src:
        assert (src.width, src.height) == (64, 48)
        assert src.fps == pytest.approx(25.0)
        items = list(src)
    assert [i for i, _, _ in items] == list(range(20))
    ts = np.array([t for _, t, _ in items])
    assert np.allclose(np.diff(ts), 1 / 25.0, atol=1e-3)
    assert items[0][2].shape == (48, 64, 3)


def test_file_url_scheme(tmp_path: Path) -> None:
    path = _write(tmp_path / "clip.avi", n=3)
    with open_source(f"file://{path}") as src:
        assert len(list(src)) == 3


def test_truncated_file_yields_readable_frames_then_raises(tmp_path: Path) -> None:
    path = _write(tmp_path / "clip.avi", n=40)
    data = path.read_bytes()
    cut = tmp_path / "cut.avi"
    cut.write_bytes(data[: len(data) // 2])
    got = []
    with pytest.raises(VideoTruncatedError, match="truncated"):
        with FileSource(cut) as src:
            for item in src:
                got.append(item)
    assert 0 < len(got) < 40
    assert [i for i, _, _ in got] == list(range(len(got)))


def test_missing_and_garbage_files(tmp_path: Path) -> None:
    with pytest.raises(VideoOpenError, match="no such"):
        open_source(str(tmp_path / "nope.mp4"))
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(b"not a video at all" * 100)
    with pytest.raises(VideoSourceError):
        with open_source(str(junk)) as src:
            list(src)


def test_file_released_after_iteration(tmp_path: Path) -> None:
    src = FileSource(_write(tmp_path / "clip.avi", n=5))
    for _ in src:
        break
    with pytest.raises(VideoSourceError, match="closed"):
        list(src)


def test_camera_that_cannot_open_is_a_clear_error() -> None:
    with pytest.raises(VideoOpenError, match="camera 97"):
        open_source("camera:97")
    with pytest.raises(VideoOpenError, match="device number"):
        open_source("camera:front")


def test_frames_source_arrays_and_tuples() -> None:
    frames = [np.zeros((8, 10), np.uint8) for _ in range(4)]
    src = FramesSource(frames, fps=10.0)
    assert (src.width, src.height, src.frame_count) == (10, 8, 4)
    assert [t for _, t, _ in src] == pytest.approx([0.0, 0.1, 0.2, 0.3])
    tup = FramesSource(iter([(5, 1.5, frames[0])]))
    assert [(i, t) for i, t, _ in tup] == [(5, 1.5)]


def test_frames_source_rejects_bad_frames() -> None:
    with pytest.raises(VideoSourceError, match="not an image"):
        list(FramesSource(["x"]))
    with pytest.raises(VideoSourceError, match="differs"):
        list(FramesSource([np.zeros((4, 4)), np.zeros((5, 4))]))
    with pytest.raises(VideoSourceError, match="fps"):
        FramesSource([], fps=0)


def test_plugin_registers_three_schemes() -> None:
    schemes = {spec.scheme for spec in vbc_frame_sources()}
    assert schemes == {"file", "camera", "frames"}
