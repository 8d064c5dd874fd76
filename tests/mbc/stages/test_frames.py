"""The frame buffer: a bounded ring of the newest frames, read oldest first."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from vbc_mbc.stages.frames import FrameBuffer


def _frame(k: int) -> np.ndarray:
    return np.full((4, 6), k % 256, np.uint8)


@given(capacity=st.integers(1, 12), n=st.integers(0, 40), since=st.integers(-5, 45))
def test_it_holds_the_newest_frames_oldest_first(capacity, n, since):
    buf = FrameBuffer(capacity)
    for k in range(n):
        buf.push(k, k / 30.0, _frame(k))
    kept = list(range(max(0, n - capacity), n))
    assert len(buf) == len(kept)
    got = list(buf.since(since))
    assert [i for i, _, _ in got] == [k for k in kept if k >= since]
    for i, t, f in got:
        assert t == pytest.approx(i / 30.0)
        assert (f == i % 256).all()
    assert buf.first_index == (kept[0] if kept else None)
    assert buf.last_index == (kept[-1] if kept else None)


def test_frames_are_copied_in_and_read_only_out():
    buf = FrameBuffer(3)
    src = _frame(7)
    buf.push(0, 0.0, src)
    src[:] = 0  # the caller reuses its frame
    (_, _, view), = buf.since(0)
    assert (view == 7).all()
    with pytest.raises(ValueError):
        view[0, 0] = 1


def test_reset_empties_it_and_a_frame_of_another_size_is_refused():
    buf = FrameBuffer(3)
    buf.push(0, 0.0, _frame(1))
    with pytest.raises(ValueError, match="differs"):
        buf.push(1, 0.1, np.zeros((5, 6), np.uint8))
    buf.reset()
    assert len(buf) == 0 and list(buf.since(0)) == []
    buf.push(5, 1.0, np.zeros((5, 6), np.uint8))  # empty: a new size is fine
    assert [i for i, _, _ in buf.since(0)] == [5]


def test_bad_frames_and_capacity_are_refused():
    with pytest.raises(ValueError):
        FrameBuffer(0)
    buf = FrameBuffer(2)
    with pytest.raises(ValueError):
        buf.push(0, 0.0, np.zeros((4, 6, 3), np.uint8))
    with pytest.raises(ValueError):
        buf.push(0, 0.0, np.zeros((4, 6), np.float32))


@given(seed=st.integers(0, 2**32 - 1), src_w=st.integers(12, 400), src_h=st.integers(12, 300),
       fx=st.floats(1.0, 24.0), fy=st.floats(1.0, 24.0))
def test_area_downscale_is_opencvs_area_resize(seed, src_w, src_h, fx, fy):
    """Every pixel within one grey level of ``cv2.resize(INTER_AREA)``, and almost all
    equal (a box average within float rounding of a half level may round the other way)."""
    import cv2
    from vbc_mbc.stages.frames import AreaDownscale

    rng = np.random.default_rng(seed)
    # a smooth image with texture, like a camera's (pure noise averages to mid-grey)
    img = cv2.GaussianBlur(rng.integers(0, 256, (src_h, src_w), np.uint8), (0, 0), 2.0)
    dst = (max(1, int(src_w / fx)), max(1, int(src_h / fy)))
    got = AreaDownscale((src_w, src_h), dst)(img)
    ref = cv2.resize(img, dst, interpolation=cv2.INTER_AREA)
    assert got.shape == ref.shape and got.dtype == np.uint8
    diff = np.abs(got.astype(np.int16) - ref)
    assert diff.max() <= 1
    assert np.count_nonzero(diff) <= max(1, ref.size // 100)


def test_area_downscale_refuses_another_size():
    from vbc_mbc.stages.frames import AreaDownscale

    with pytest.raises(ValueError, match="expected 80x60"):
        AreaDownscale((80, 60), (10, 10))(np.zeros((61, 80), np.uint8))
