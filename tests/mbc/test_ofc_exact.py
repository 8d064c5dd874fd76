"""The flow planes repeat exactly, and the medians the hot path uses are numpy's, bit for bit."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from vbc_mbc.ofc import column_medians, flow_planes, median_1d

_finite = st.floats(-1e3, 1e3, allow_nan=False, width=32)


def test_the_same_flow_gives_the_same_magnitude_wherever_its_planes_are_allocated() -> None:
    # OpenCV rounds the elements before its output's first 32-byte boundary differently;
    # numpy places arrays on 16-byte boundaries, so unaligned outputs happen half the time.
    rng = np.random.default_rng(7)
    flow = rng.normal(0.0, 2.0, (48, 64, 2)).astype(np.float32)
    first = flow_planes(flow)[2]
    pads = []
    for k in range(32):
        pads.append(np.empty(k * 4 + 1, np.float32))  # moves where the next array lands
        mag = flow_planes(flow.copy())[2]
        assert mag.ctypes.data % 64 == 0
        assert np.array_equal(mag, first)


@settings(max_examples=200, deadline=None)
@given(arrays(np.float32, st.tuples(st.integers(1, 60), st.just(2)), elements=_finite),
       st.booleans())
def test_column_medians_are_numpys_median_along_axis_0(d: np.ndarray, wide: bool) -> None:
    d = d.astype(np.float64) if wide else d
    got, want = column_medians(d), np.median(d, axis=0)
    assert got.dtype == want.dtype
    assert np.array_equal(got, want)


@settings(max_examples=200, deadline=None)
@given(arrays(np.float64, st.integers(1, 200), elements=st.floats(-1e6, 1e6)))
def test_median_1d_is_numpys_median(a: np.ndarray) -> None:
    assert median_1d(a) == float(np.median(a))
