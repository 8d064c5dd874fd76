"""Grey frames straight from a video's luma plane (``FileSource.prefer_grey``)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from vbc_mbc.stages.pipeline import StagedDecoder
from vbc_video import FileSource
from vbc_video.sources import luma_lut


def _write(path: Path, fourcc: str, n: int = 12) -> Path:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), 30.0, (96, 64))
    assert writer.isOpened()
    rng = np.random.default_rng(5)
    for i in range(n):  # coloured texture moving: chroma and luma both vary
        img = cv2.GaussianBlur(rng.integers(0, 256, (64, 96, 3), np.uint8), (0, 0), 1.5)
        cv2.circle(img, (10 + 5 * i, 32), 7, (40, 200, 250), -1)
        writer.write(img)
    writer.release()
    return path


# mp4v decodes to limited-range YUV 4:2:0, MJPG to full-range, OpenCV's FFV1 to BGRA
# (no luma plane: converted from colour)
@pytest.mark.parametrize("name, fourcc, luma", [("clip.mkv", "mp4v", True),
                                                ("clip.avi", "MJPG", True),
                                                ("clip.mkv", "FFV1", False)])
def test_grey_frames_are_the_colour_frames_in_grey(tmp_path: Path, name: str, fourcc: str,
                                                   luma: bool) -> None:
    path = _write(tmp_path / name, fourcc)
    colour = list(FileSource(path))
    src = FileSource(path)
    src.prefer_grey()
    grey = list(src)
    assert (src.luma_lut is not None) == luma
    assert [(i, t) for i, t, _ in grey] == [(i, t) for i, t, _ in colour]
    for (_, _, g), (_, _, c) in zip(grey, colour, strict=True):
        assert g.shape == (64, 96) and g.dtype == np.uint8
        err = np.abs(g.astype(np.int16) - cv2.cvtColor(c, cv2.COLOR_BGR2GRAY))
        assert err.mean() <= 1.0 and err.max() <= 8
        if not luma:
            assert err.max() == 0


def test_a_luma_plane_that_does_not_match_its_colour_is_not_used(tmp_path: Path) -> None:
    """Tiny frames of colour noise: 4:2:0 chroma leaves the grey of the BGR frames far
    from a line through the luma, so the BGR frames are converted instead, exactly."""
    rng = np.random.default_rng(0)
    path = tmp_path / "noise.mkv"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 30.0, (8, 8))
    for _ in range(10):
        writer.write(rng.integers(0, 255, (8, 8, 3), dtype=np.uint8))
    writer.release()
    src = FileSource(path)
    src.prefer_grey()
    grey = list(src)
    assert src.luma_lut is None
    colour = list(FileSource(path))
    assert len(grey) == len(colour) == 10
    for (i, t, g), (j, u, c) in zip(grey, colour, strict=True):
        assert (i, t) == (j, u)
        assert np.array_equal(g, cv2.cvtColor(c, cv2.COLOR_BGR2GRAY))


def test_the_luma_table_stretches_limited_range_and_refuses_what_is_no_luma() -> None:
    rng = np.random.default_rng(1)
    luma = rng.integers(16, 236, (48, 64), np.uint8)
    grey = np.clip(np.round((luma - 16.0) * 255.0 / 219.0), 0, 255).astype(np.uint8)
    lut = luma_lut(luma, grey)
    assert lut is not None
    # a least-squares line through the pixels, rounded: within one level of the exact map
    assert np.abs(cv2.LUT(luma, lut).astype(np.int16) - grey).max() <= 1
    assert lut[16] <= 1 and lut[235] >= 254
    assert luma_lut(luma, luma) is not None  # full range: kept as it is
    assert luma_lut(luma, 255 - luma) is None  # not this frame's luma
    assert luma_lut(luma, rng.integers(0, 256, luma.shape, np.uint8)) is None
    assert luma_lut(np.full_like(luma, 90), np.full_like(luma, 86)) is None  # flat


def test_a_truncated_file_read_grey_still_yields_then_raises(tmp_path: Path) -> None:
    from vbc_video import VideoTruncatedError

    path = _write(tmp_path / "clip.avi", "MJPG", n=30)
    data = path.read_bytes()
    cut = tmp_path / "cut.avi"
    cut.write_bytes(data[: len(data) // 2])
    src = FileSource(cut)
    src.prefer_grey()
    got = []
    with pytest.raises(VideoTruncatedError):
        for item in src:
            got.append(item)
    assert got and all(f.ndim == 2 for _, _, f in got)


def test_the_staged_decoder_asks_for_grey_frames() -> None:
    assert StagedDecoder.takes_grey
