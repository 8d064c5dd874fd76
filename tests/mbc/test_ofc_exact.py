"""The flow planes repeat exactly, and the medians the hot path uses are numpy's, bit for bit."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from vbc_mbc.ofc import BlobExtractor, column_medians, flow_planes, median_1d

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


@settings(max_examples=200, deadline=None)
@given(arrays(np.float32, st.integers(1, 200), elements=_finite))
def test_median_1d_of_float32_is_numpys_median_of_it_as_float64(a: np.ndarray) -> None:
    assert median_1d(a) == float(np.median(a.astype(np.float64)))


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 30), st.integers(0, 22), st.integers(4, 20))
def test_split_gives_the_median_flow_outside_the_box_as_the_intruders(seed: int, x0: int,
                                                                       y0: int, side: int
                                                                       ) -> None:
    """A passer-by's blob (one connected mover, its flow noisy) and a box on it: the
    intruder's velocity ``split`` returns is numpy's median of the blob's flow outside
    the box, bit for bit."""
    rng = np.random.default_rng(seed)
    flow = np.zeros((40, 60, 2), np.float32)
    flow[5:35, 5:55] = rng.normal((1.5, -0.7), 0.4, (30, 50, 2)).astype(np.float32)
    ext = BlobExtractor()
    blobs = ext.extract(flow)
    assert len(blobs) == 1
    blob = blobs[0]
    box = (x0, y0, x0 + side, y0 + side)
    _part, out_v = ext.split(blob, box, (0.0, 0.0), 3)
    mine = ext.last_labels == blob.label
    yy, xx = np.nonzero(mine)
    inside = (xx >= box[0]) & (xx < box[2]) & (yy >= box[1]) & (yy < box[3])
    if inside.all() or not inside.any():
        return  # the whole blob, or none of it: no split
    vx = flow[..., 0][mine].astype(np.float64)[~inside]
    vy = flow[..., 1][mine].astype(np.float64)[~inside]
    assert out_v == (float(np.median(vx)), float(np.median(vy)))


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(2, 9))
def test_a_blobs_peak_measure_does_not_depend_on_the_other_movers_in_view(seed: int,
                                                                          movers: int
                                                                          ) -> None:
    """Each mover's blob, measured by its fastest part ("peak"), is the same bit for bit
    with the other movers in the field as alone in it."""
    from vbc_mbc.ofc import BlobParams

    rng = np.random.default_rng(seed)
    flow = np.zeros((60, 30 * movers, 2), np.float32)
    for i in range(movers):  # separate movers of their own speed, noisy
        flow[10:50, 30 * i + 5:30 * i + 25] = rng.normal(
            rng.uniform(-2, 2, 2), 0.5, (40, 20, 2)).astype(np.float32)
    ext = BlobExtractor(BlobParams(measure="peak", peak_fraction=0.5))
    every = {b.bbox: b for b in ext.extract(flow)}
    assert len(every) == movers
    for i in range(movers):
        alone = np.zeros_like(flow)
        alone[:, 30 * i:30 * i + 30] = flow[:, 30 * i:30 * i + 30]
        (b,) = ext.extract(alone)
        other = every[b.bbox]
        assert (b.cx, b.cy, b.vx, b.vy, b.magnitude, b.angle, b.n) == (
            other.cx, other.cy, other.vx, other.vy, other.magnitude, other.angle, other.n)
