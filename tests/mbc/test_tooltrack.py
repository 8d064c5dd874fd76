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


CART_FROM = 16


def _window_readings(tool_track: str, frames: int = 30, cart_speed: float = 2.5,
                     flows: list | None = None) -> np.ndarray:
    """Per-frame sender motion a session window reads: a textured tool moving 1 px a frame
    right and, from frame ``CART_FROM`` on, a textured band (a cart) coming in from the left
    right behind it (``cart_speed`` px a frame; 2.5 is below the speed cap, so its flow merges with
    the tool's and no passer-by is flagged: "passers_by" reads the blob's flow there,
    "always" the corners). ``flows``: gets, per frame, whether the window's dense flow
    was computed."""
    from vbc_mbc.config import MBCDecoderConfig
    from vbc_mbc.decoder import MBCDecoder

    rng = np.random.default_rng(5)
    background = cv2.GaussianBlur(rng.integers(40, 140, (480, 640)).astype(np.uint8),
                                  (0, 0), 1.0)
    cart = cv2.GaussianBlur(rng.integers(60, 200, (60, 1400)).astype(np.uint8), (0, 0), 1.5)
    tool = cv2.GaussianBlur(rng.integers(0, 255, (24, 24)).astype(np.uint8), (0, 0), 0.8)
    dec = MBCDecoder(MBCDecoderConfig(tool_track=tool_track))
    dec._shape = (480, 640)
    lock = dec._make_lock(1, np.array([320.0, 240.0]), 12.0, 6.0)
    x0, y0, x1, y1 = lock.box
    out = []
    for i in range(frames):
        frame = background.copy()
        if i >= CART_FROM:  # the tool moves alone first: its corners are seeded
            shift = int(round(cart_speed * i))
            front = 280 + int(round(cart_speed * (i - CART_FROM)))  # it comes in from the left
            frame[225:285, :front] = cart[:, 700 - shift:700 - shift + front]
        x = 300 + i
        frame[238:262, x:x + 24] = tool
        dec._flow_vis = None
        v, _ = dec._window_step(lock, frame[y0:y1, x0:x1], i / 30.0, i)
        if flows is not None:
            flows.append(dec._flow_vis is not None)
        out.append(v)
    return np.array(out[CART_FROM + 12:])  # the cart has reached the tool


def test_a_window_reads_the_tools_corners_not_the_cart_behind_it() -> None:
    flow_only = _window_readings("off")
    np.testing.assert_array_equal(_window_readings("passers_by"), flow_only)
    corners = _window_readings("always")
    # the tool's 1 px a frame, right, read from its corners...
    np.testing.assert_allclose(np.median(corners, axis=0), (1.0, 0.0), atol=0.1)
    assert np.abs(corners[:, 0] - 1.0).max() < 0.3
    # ...where the blob's flow, merged with the cart's, is pulled away from it
    assert np.abs(flow_only[:, 0] - 1.0).max() > 0.5


def test_with_a_passer_by_flagged_the_window_reads_the_tools_corners() -> None:
    # A passer-by faster than the speed cap (8 px a frame) right behind the tool.
    flow_only = _window_readings("off", 40, cart_speed=8.0)
    corners = _window_readings("passers_by", 40, cart_speed=8.0)
    np.testing.assert_allclose(np.median(corners, axis=0), (1.0, 0.0), atol=0.1)
    assert np.abs(corners[:, 0] - 1.0).max() < 0.3
    assert np.abs(flow_only[:, 0] - 1.0).max() > 0.5


def test_the_dense_flow_is_computed_only_while_the_corners_fail() -> None:
    """With "always" the corners' reading replaces the blob's, so the window's DIS flow
    (most of its time) is computed only to seed them: on the first frames, not after."""
    flows: list = []
    corners = _window_readings("always", flows=flows)
    np.testing.assert_allclose(np.median(corners, axis=0), (1.0, 0.0), atol=0.1)
    first = flows.index(True)  # the first measured frame: no corners yet, the flow seeds
    assert first < CART_FROM
    assert not any(flows[first + 1:])  # then the corners alone, cart or not
    off: list = []
    _window_readings("off", flows=off)
    assert all(off[first:])


def test_shift_moves_the_corners_and_ages_them() -> None:
    tracker = ToolTracker()
    tracker.points = np.float32([[[10.0, 20.0]], [[12.0, 22.0]]])
    tracker.shift(np.array([0.5, -1.0]))
    np.testing.assert_allclose(tracker.points.reshape(-1, 2), [[10.5, 19.0], [12.5, 21.0]])
    assert tracker.age == 1


def test_tool_seed_speed_is_checked() -> None:
    from vbc_mbc.config import DecoderConfigError, MBCDecoderConfig

    with pytest.raises(DecoderConfigError, match="tool_seed_speed"):
        MBCDecoderConfig(tool_seed_speed=-0.1)
    with pytest.raises(DecoderConfigError, match="tool_reseed_frames"):
        MBCDecoderConfig(tool_reseed_frames=0)
    with pytest.raises(DecoderConfigError, match="tool_track"):
        MBCDecoderConfig(tool_track="sometimes")
    assert MBCDecoderConfig.from_mapping({"tool_track": "off"}).tool_track == "off"
