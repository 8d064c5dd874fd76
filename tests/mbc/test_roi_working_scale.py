"""The locked window is measured at a working resolution, reported in full-resolution px."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from vbc_mbc.config import MBCDecoderConfig
from vbc_mbc.decoder import MBCDecoder
from vbc_mbc.toggle import roi_radius


def _scene(shift: float, rng_seed: int = 3) -> np.ndarray:
    """A textured square 'tool' shifted by ``shift`` px to the right on a textured background."""
    rng = np.random.default_rng(rng_seed)
    bg = cv2.GaussianBlur((rng.random((480, 640)) * 60 + 90).astype(np.uint8), (0, 0), 2.0)
    tool = cv2.GaussianBlur((rng.random((40, 40)) * 255).astype(np.uint8), (0, 0), 1.5)
    m = np.float32([[1, 0, 300 + shift], [0, 1, 180]])
    warped = cv2.warpAffine(tool, m, (640, 480), flags=cv2.INTER_LINEAR)
    mask = cv2.warpAffine(np.ones_like(tool), m, (640, 480), flags=cv2.INTER_NEAREST)
    return np.where(mask > 0, warped, bg).astype(np.uint8)


@pytest.mark.parametrize("work_radius", [0.0, 10.0])
def test_window_flow_is_reported_in_full_resolution_pixels(work_radius: float) -> None:
    dec = MBCDecoder(MBCDecoderConfig(roi_work_radius=work_radius))
    dec._shape = (480, 640)
    # Still frames before the lock: the window's gate noise is measured on them.
    dec._buffer.extend((i, i / 30.0, _scene(0.0)) for i in range(5))
    d = 18.0  # a sender at about 1 m: circle radius 54 px
    lock = dec._make_lock(1, np.array([320.0, 200.0]), d, 10.0)
    expected_scale = 1.0 if work_radius == 0 else work_radius / roi_radius(d, 1.0 / 3.0)
    assert lock.sx == pytest.approx(expected_scale, rel=0.05)
    assert lock.sy == pytest.approx(expected_scale, rel=0.05)
    # The tool sits where the integrated position says the sender is.
    lock.pos = np.array([0.0, 0.0])
    x0, y0, x1, y1 = lock.box
    vs = []
    for k in range(8):
        frame = _scene(2.0 * k)
        v = dec._roi_motion(lock, frame[y0:y1, x0:x1])
        lock.pos = np.array([2.0 * k, 0.0])
        vs.append(v)
    moving = np.array(vs[4:])
    # Not 2 * scale (working px) nor 0 (lost in the gate): full-resolution px per frame.
    assert abs(float(np.median(moving[:, 0])) - 2.0) < 0.25, moving
    assert np.all(np.abs(moving[:, 0] - 2.0) < 0.7), moving
    assert np.all(np.abs(moving[:, 1]) < 0.5), moving


@pytest.mark.parametrize(("d", "resampled"), [(3.7, False), (4.0, False), (4.6, True),
                                               (18.0, True)])
def test_a_window_just_over_the_work_radius_is_not_resampled(d: float, resampled: bool
                                                             ) -> None:
    # At 5 m (d ~3.7 px, R ~11 px) a 0.9 downscale saved nothing and its interpolation
    # blurred the sender's sub-pixel motion away (measured in dim light); at 4 m (R ~14 px)
    # and nearer the window is measured at the working radius.
    dec = MBCDecoder(MBCDecoderConfig(roi_work_radius=10.0))
    dec._shape = (480, 640)
    lock = dec._make_lock(1, np.array([320.0, 200.0]), d, 4.0)
    if resampled:
        assert lock.sx == pytest.approx(10.0 / roi_radius(d, 1.0 / 3.0), rel=0.05)
    else:
        assert lock.sx == 1.0 and lock.sy == 1.0
