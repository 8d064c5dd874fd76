"""Frame sources: timestamps, truncation, bad input, release, plugin registration."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from vbc_video import (
    CameraLostError,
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


@pytest.mark.parametrize("suffix, fourcc", [(".mkv", "mp4v"), (".avi", "MJPG")])
def test_one_decoder_thread_reads_the_same_frames_as_the_video_librarys_own(
        tmp_path: Path, suffix: str, fourcc: str) -> None:
    """``FileSource`` runs one video-decoder thread by default: the same frames, indices
    and times as FFmpeg's own thread count (0) and as two threads."""
    path = tmp_path / f"clip{suffix}"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), 30.0, (96, 64))
    rng = np.random.default_rng(3)
    for i in range(24):  # texture moving: inter-coded frames, not repeats
        img = cv2.GaussianBlur(rng.integers(0, 256, (64, 96, 3), np.uint8), (0, 0), 1.5)
        cv2.circle(img, (10 + 3 * i, 32), 6, (255, 255, 255), -1)
        writer.write(img)
    writer.release()
    runs = []
    for threads in (1, 0, 2):
        items = list(FileSource(path, threads=threads))
        runs.append(([(i, t) for i, t, _ in items], np.stack([f for _, _, f in items])))
    assert len(runs[0][0]) == 24
    for idx_t, frames in runs[1:]:
        assert idx_t == runs[0][0]
        assert np.array_equal(frames, runs[0][1])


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


def test_plugin_registers_four_schemes() -> None:
    schemes = {spec.scheme for spec in vbc_frame_sources()}
    assert schemes == {"file", "camera", "frames", "replay"}


class _FakeCapture:
    """Stands in for ``cv2.VideoCapture(N)``: ``frames`` reads succeed, then every read fails."""

    def __init__(self, frames: int) -> None:
        self.left = frames
        self.reads = 0
        self.released = False

    def isOpened(self) -> bool:  # noqa: N802 - OpenCV's name
        return True

    def get(self, prop: int) -> float:
        return {cv2.CAP_PROP_FPS: 30.0, cv2.CAP_PROP_FRAME_WIDTH: 8.0}.get(prop, 6.0)

    def set(self, prop: int, value: float) -> bool:
        return True

    def read(self) -> tuple[bool, np.ndarray | None]:
        self.reads += 1
        if self.left <= 0:
            return False, None
        self.left -= 1
        return True, np.zeros((6, 8, 3), np.uint8)

    def release(self) -> None:
        self.released = True


@pytest.fixture
def fake_camera(monkeypatch: pytest.MonkeyPatch):
    made: list[_FakeCapture] = []

    def make(frames: int):
        def factory(device: int) -> _FakeCapture:
            made.append(_FakeCapture(frames))
            return made[-1]

        monkeypatch.setattr(cv2, "VideoCapture", factory)
        return made

    return make


def test_camera_stream_bounded_by_max_frames_then_released(fake_camera) -> None:
    made = fake_camera(10)
    with open_source("camera:0", max_frames=4) as src:
        assert (src.width, src.height, src.fps) == (8, 6, 30.0)
        items = list(src)
    assert [i for i, _, _ in items] == [0, 1, 2, 3]
    ts = [t for _, t, _ in items]
    assert ts == sorted(ts) and ts[0] >= 0.0
    assert made[0].reads == 4 and made[0].released
    with pytest.raises(VideoSourceError, match="camera 0 already closed"):
        list(src)
    made = fake_camera(10)
    assert list(open_source("camera:0", max_frames=0)) == [] and made[-1].reads == 0


def test_camera_lost_mid_stream_yields_frames_then_raises(fake_camera) -> None:
    made = fake_camera(3)
    got = []
    with pytest.raises(CameraLostError, match="after 3 frames"):
        for item in open_source("camera://0"):
            got.append(item[0])
    assert got == [0, 1, 2] and made[0].released


def test_camera_released_when_the_consumer_stops(fake_camera) -> None:
    made = fake_camera(10)
    src = open_source("camera:0")
    for i, _, _ in src:
        if i == 1:
            break
    assert made[0].released and made[0].reads == 2


def test_replay_loops_a_file_with_index_and_time_running_on(tmp_path: Path) -> None:
    from vbc_core.sources import open_frames

    path = _write(tmp_path / "clip.avi", n=20, fps=25.0)
    with open_frames(f"replay://{path}?loops=2&speed=0") as src:
        got = [(i, t) for i, t, _ in src]
        assert src.frame_count is None and src.loops_done == 2
    assert [i for i, _ in got] == list(range(40))
    ts = [t for _, t in got]
    assert all(b > a for a, b in zip(ts, ts[1:], strict=False))
    assert ts[20] == pytest.approx(20 / 25.0, abs=1e-3)  # one period after the last frame


def test_replay_is_paced_like_a_camera(tmp_path: Path) -> None:
    """At speed 1, 10 frames at 25 fps cannot be had in less than their 0.36 s."""
    import time

    from vbc_video.sources import ReplaySource

    path = _write(tmp_path / "clip.avi", n=10, fps=25.0)
    t0 = time.monotonic()
    n = sum(1 for _ in ReplaySource(path, loops=1, speed=1.0))
    assert n == 10 and time.monotonic() - t0 >= 9 / 25.0


@pytest.mark.parametrize("url,text", [("?loops=0", "loops must be >= 1"),
                                      ("?speed=-1", "speed must be"),
                                      ("?loops=x", "not a number"),
                                      ("?fps=3", "unknown option")])
def test_replay_options_are_checked(tmp_path: Path, url: str, text: str) -> None:
    from vbc_video.sources import open_replay

    path = _write(tmp_path / "clip.avi", n=3)
    with pytest.raises(VideoSourceError, match=text):
        open_replay(f"{path}{url}")
