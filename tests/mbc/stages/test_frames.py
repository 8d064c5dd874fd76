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
