"""The tool's corners: its motion read from its own texture, whatever moves behind it."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from vbc_mbc.tooltrack import ToolTracker

H, W = 120, 160


def _textures(seed: int = 2) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    background = cv2.GaussianBlur(rng.integers(0, 255, (H, W)).astype(np.uint8), (0, 0), 1.0)
    walker = cv2.GaussianBlur(rng.integers(0, 255, (H, 3 * W)).astype(np.uint8), (0, 0), 1.5)
    tool = cv2.GaussianBlur(rng.integers(0, 255, (20, 20)).astype(np.uint8), (0, 0), 1.0)
    return background, walker, tool


def _frame(background: np.ndarray, walker: np.ndarray, tool: np.ndarray,
           tool_xy: tuple[float, float], walker_x: float | None) -> np.ndarray:
    """The tool at sub-pixel ``tool_xy`` (top-left) in front of the background, and of a
    textured band (a passer-by) scrolled by ``walker_x`` behind it when given."""
    img = background.astype(np.float32)
    if walker_x is not None:
        band = cv2.warpAffine(walker.astype(np.float32),
                              np.float32([[1, 0, -walker_x], [0, 1, 0]]), (W, H))
        img[30:90] = band[30:90]
    m = np.float32([[1, 0, tool_xy[0]], [0, 1, tool_xy[1]]])
    sprite = cv2.warpAffine(tool.astype(np.float32), m, (W, H))
    inside = cv2.warpAffine(np.ones_like(tool, np.float32), m, (W, H))
    return np.clip(img * (1 - inside) + sprite * inside, 0, 255).astype(np.uint8)


def _mask(xy: tuple[float, float]) -> np.ndarray:
    mask = np.zeros((H, W), np.uint8)
    x, y = int(xy[0]), int(xy[1])
    mask[y + 2:y + 18, x + 2:x + 18] = 1
    return mask


@pytest.mark.parametrize("walker", [False, True])
def test_the_corners_move_as_the_tool_does_whatever_walks_behind_it(walker: bool) -> None:
    background, band, tool = _textures()
    step = np.array([0.7, -0.4])  # px a frame; the passer-by walks 6 px a frame
    xy = np.array([50.0, 55.0])
    tracker = ToolTracker()
    prev = _frame(background, band, tool, tuple(xy), 0.0 if walker else None)
    assert tracker.seed(prev, _mask(tuple(xy))) >= tracker.p.min_points
    got = []
    for k in range(1, 25):
        cur = _frame(background, band, tool, tuple(xy + k * step), 6.0 * k if walker else None)
        v = tracker.track(prev, cur, expect=tuple(step) if k == 1 else None)
        assert v is not None, f"lost the tool at frame {k}"
        got.append(v)
        prev = cur
    np.testing.assert_allclose(np.median(got, axis=0), step, atol=0.05)
    assert np.abs(np.sum(got, axis=0) - 24 * step).max() < 0.6  # no drift over 24 frames


def test_corners_seeded_on_the_still_background_are_refused() -> None:
    background, band, tool = _textures()
    xy = (50.0, 55.0)
    prev = _frame(background, band, tool, xy, None)
    cur = _frame(background, band, tool, (50.6, 55.0), None)
    tracker = ToolTracker()
    far = np.zeros((H, W), np.uint8)
    far[5:25, 110:150] = 1  # background only: it does not move as the blob says
    assert tracker.seed(prev, far) >= tracker.p.min_points
    assert tracker.track(prev, cur, expect=(0.6, 0.0)) is None
    assert tracker.points is None and tracker.count == 0


def test_corners_that_disagree_are_dropped_and_too_few_give_no_reading() -> None:
    background, band, tool = _textures()
    tracker = ToolTracker()
    prev = _frame(background, band, tool, (50.0, 55.0), None)
    n = tracker.seed(prev, _mask((50.0, 55.0)))
    # Half the corners moved onto the still background: no majority, no reading.
    tracker.points = np.concatenate([tracker.points[: n // 2],
                                     tracker.points[: n // 2] + np.float32([60.0, -40.0])])
    cur = _frame(background, band, tool, (51.0, 55.0), None)
    assert tracker.track(prev, cur) is None
    assert tracker.points is None  # dropped: the next frame seeds again
    # seeded again on the tool, its corners agree and read its 1 px
    tracker.seed(prev, _mask((50.0, 55.0)))
    np.testing.assert_allclose(tracker.track(prev, cur), (1.0, 0.0), atol=0.1)


def test_on_mask_scales_the_corners_to_a_downscaled_mask() -> None:
    tracker = ToolTracker()
    tracker.points = np.float32([[[40.0, 20.0]], [[10.0, 10.0]]])
    small = np.zeros((30, 40), np.uint8)
    assert not tracker.on_mask(small, 0.5, 0.5)
    small[10, 20] = 1
    assert tracker.on_mask(small, 0.5, 0.5)


def test_shift_moves_the_corners_and_ages_them() -> None:
    tracker = ToolTracker()
    tracker.points = np.float32([[[10.0, 20.0]], [[12.0, 22.0]]])
    tracker.shift(np.array([0.5, -1.0]))
    np.testing.assert_allclose(tracker.points.reshape(-1, 2), [[10.5, 19.0], [12.5, 21.0]])
    assert tracker.age == 1


def test_the_window_s_corner_fields_are_checked() -> None:
    from vbc_mbc.config import DecoderConfigError
    from vbc_mbc.stages.config import StagedConfig

    with pytest.raises(DecoderConfigError, match="seed_speed"):
        StagedConfig.from_mapping({"window": {"seed_speed": -0.1}})
    with pytest.raises(DecoderConfigError, match="corners"):
        StagedConfig.from_mapping({"window": {"corners": "sometimes"}})
    assert StagedConfig.from_mapping({"window": {"corners": False}}).window.corners is False
