"""The hot paths of the search and the windows give exactly what the plain computation gives.

Each speed-up of ``vbc_mbc.ofc`` and ``vbc_mbc.stages.frames`` must leave every decoded
result the same, so each is compared here, bit for bit, with the straightforward numpy
computation it replaced (written out below, not imported from the code under test).
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from vbc_mbc.ofc import Blob, BlobExtractor, BlobParams
from vbc_mbc.stages.frames import AreaDownscale


def _plain_split(flow: np.ndarray, labels: np.ndarray, label: int,
                 box: tuple[int, int, int, int], own_v: tuple[float, float],
                 min_pixels: int, max_speed: float, p: BlobParams
                 ) -> tuple[str | tuple | None, tuple[float, float] | None]:
    """``BlobExtractor.split`` as plain numpy: the blob's pixels in and outside ``box``, the
    intruder's median flow outside it, two passes of nearest-velocity assignment inside it,
    and the small mover's part measured (``"whole"``: the box holds all of the blob)."""
    mine = labels == label
    yy, xx = np.nonzero(mine)
    vx_all = flow[..., 0][mine].astype(np.float64)
    vy_all = flow[..., 1][mine].astype(np.float64)
    x0, y0, x1, y1 = box
    inside = (xx >= x0) & (xx < x1) & (yy >= y0) & (yy < y1)
    if inside.all():
        return "whole", None
    if not inside.any():
        return None, None
    out_v = (float(np.median(vx_all[~inside])), float(np.median(vy_all[~inside])))
    vx, vy, xi, yi = vx_all[inside], vy_all[inside], xx[inside], yy[inside]
    mag = np.hypot(vx, vy)
    own_x, own_y = float(own_v[0]), float(own_v[1])
    d_out = (vx - out_v[0]) ** 2 + (vy - out_v[1]) ** 2
    for _ in range(2):
        sel = (((vx - own_x) ** 2 + (vy - own_y) ** 2) < d_out) & (mag <= max_speed)
        k = int(np.count_nonzero(sel))
        if not k:
            break
        own_x = float(np.cumsum(vx[sel])[-1] / k)
        own_y = float(np.cumsum(vy[sel])[-1] / k)
    sel &= mag > p.floor
    if int(np.count_nonzero(sel)) < min_pixels:
        return None, out_v
    vx, vy, xi, yi, m = vx[sel], vy[sel], xi[sel], yi[sel], mag[sel]
    area = len(m)
    if p.measure == "peak" and len(m) > 1:
        p90 = float(np.sort(m)[int(math.floor(0.9 * (m.size - 1)))])
        keep = m >= p.peak_fraction * p90
        vx, vy, xi, yi, m = vx[keep], vy[keep], xi[keep], yi[keep], m[keep]
    tot = float(np.sum(m))
    return (float(np.sum(m * xi)) / tot, float(np.sum(m * yi)) / tot, area, tot / len(m),
            math.atan2(float(np.sum(vy / m)), float(np.sum(vx / m))),
            float(np.mean(vx)), float(np.mean(vy)),
            (int(xi.min()), int(yi.min()), int(xi.max() - xi.min()) + 1,
             int(yi.max() - yi.min()) + 1), len(m)), out_v


def _merged_flow(rng: np.random.Generator) -> np.ndarray:
    """A passer-by's fast, noisy flow region touching a small, slower mover (one blob)."""
    flow = np.zeros((48, 72, 2), np.float32)
    flow[6:42, 20:66] = rng.normal(rng.uniform(-3, 3, 2), 0.5, (36, 46, 2))
    y, x = rng.integers(4, 30), rng.integers(4, 24)
    flow[y:y + 12, x:x + 12] = rng.normal(rng.uniform(-0.8, 0.8, 2), 0.15, (12, 12, 2))
    return flow


@settings(max_examples=80, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 60), st.integers(0, 40), st.integers(3, 30),
       st.sampled_from(["mean", "peak"]), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0),
       st.sampled_from([math.inf, 0.6, 1.5, 4.0]), st.integers(1, 12))
def test_split_is_the_plain_computation_bit_for_bit(seed: int, x0: int, y0: int, side: int,
                                                    measure: str, ox: float, oy: float,
                                                    max_speed: float, min_pixels: int
                                                    ) -> None:
    """A small mover merged with a passer-by's blob, a track's box on it: the part and the
    intruder's velocity ``split`` returns are the plain computation's, every field equal."""
    rng = np.random.default_rng(seed)
    flow = _merged_flow(rng)
    p = BlobParams(measure=measure, peak_fraction=0.8)
    ext = BlobExtractor(p)
    blobs = ext.extract(flow)
    assert blobs
    blob = blobs[0]
    box = (x0, y0, x0 + side, y0 + side)
    part, out_v = ext.split(blob, box, (ox, oy), min_pixels, max_speed)
    assert ext.last_labels is not None
    want, want_v = _plain_split(flow, ext.last_labels, blob.label, box, (ox, oy), min_pixels,
                                max_speed, p)
    if want == "whole":
        assert part is blob
        return
    if want_v is not None:
        assert out_v == want_v
    if want is None:
        assert part is None
        return
    assert isinstance(part, Blob)
    assert (part.cx, part.cy, part.area, part.magnitude, part.angle, part.vx, part.vy,
            part.bbox, part.n) == want
    # asked again (the pixels are gathered once per blob), the same answer
    assert ext.split(blob, box, (ox, oy), min_pixels, max_speed) == (part, out_v)


def _plain_area_sums(img: np.ndarray, dst: tuple[int, int]) -> np.ndarray:
    """Area averages of ``img`` at ``dst`` from its integral image sampled bilinearly at
    the destination pixels' fractional edges (whole rows of the integral interpolated
    along x, then the rows along y), rounded to uint8 as ``convertScaleAbs`` does."""
    (h, w), (dw, dh) = img.shape, dst
    total = cv2.integral(img)

    def cuts(n_src: int, n_dst: int) -> tuple[np.ndarray, np.ndarray]:
        edges = np.arange(n_dst + 1, dtype=np.float64) * (n_src / n_dst)
        edges[-1] = n_src
        whole = np.minimum(edges.astype(np.int64), n_src - 1)
        return whole, edges - whole

    xi, xf = cuts(w, dw)
    yi, yf = cuts(h, dh)
    yf = yf[:, None]
    cols = total[:, xi] * (1.0 - xf) + total[:, xi + 1] * xf
    f = cols[yi] * (1.0 - yf) + cols[yi + 1] * yf
    sums = f[1:, 1:] - f[:-1, 1:] - f[1:, :-1] + f[:-1, :-1]
    return cv2.convertScaleAbs(sums, alpha=(dw / w) * (dh / h))


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(16, 320), st.integers(16, 240),
       st.floats(4.0, 24.0), st.floats(4.0, 24.0), st.booleans())
def test_area_downscale_is_the_plain_integral_computation_bit_for_bit(
        seed: int, src_w: int, src_h: int, fx: float, fy: float, view: bool) -> None:
    """Downscales by 4 or more (the integral path), of contiguous images and of views into
    a larger frame (a window's crop), called twice on one object (its buffer reused)."""
    rng = np.random.default_rng(seed)
    dst = (max(1, int(src_w / fx)), max(1, int(src_h / fy)))
    down = AreaDownscale((src_w, src_h), dst)
    for _ in range(2):
        frame = cv2.GaussianBlur(rng.integers(0, 256, (src_h + 9, src_w + 7), np.uint8),
                                 (0, 0), 2.0)
        img = frame[4:4 + src_h, 3:3 + src_w] if view else np.ascontiguousarray(
            frame[:src_h, :src_w])
        assert np.array_equal(down(img), _plain_area_sums(img, dst))
