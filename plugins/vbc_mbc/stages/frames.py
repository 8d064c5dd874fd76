"""The frame buffer: the last grey frames of the stream, their times and indices.

A preallocated ring (one ``(capacity, H, W)`` uint8 block, allocated on the first frame),
so searching costs one copy per frame and no allocation. The look-back reads it
(:func:`~vbc_mbc.stages.lookback.look_back`); views it hands out stay valid only until
the ring wraps past them, which is why :meth:`FrameBuffer.since` copies nothing but is
meant to be consumed before the next :meth:`FrameBuffer.push`.
"""

from __future__ import annotations

from collections.abc import Iterator

import cv2
import numpy as np

#: Downscales by at least this factor on both axes go through :class:`AreaDownscale`'s
#: integral image; smaller ones through ``cv2.resize`` (faster there).
INTEGRAL_MIN_FACTOR = 4.0


def _cuts(n_src: int, n_dst: int) -> tuple[np.ndarray, np.ndarray]:
    """The source pixel each destination pixel's edge falls in, and how far into it:
    the edges of an area downscale, ``n_dst + 1`` of them."""
    edges = np.arange(n_dst + 1, dtype=np.float64) * (n_src / n_dst)
    edges[-1] = n_src
    whole = np.minimum(edges.astype(np.int64), n_src - 1)
    return whole, edges - whole


class FrameBuffer:
    """The last ``capacity`` grey frames (all of one size), oldest first."""

    def __init__(self, capacity: int) -> None:
        if capacity < 1:
            raise ValueError(f"a frame buffer holds at least one frame, got {capacity}")
        self.capacity = int(capacity)
        self._frames: np.ndarray | None = None
        self._times = np.zeros(self.capacity, np.float64)
        self._indices = np.zeros(self.capacity, np.int64)
        self._next = 0  # slot the next frame goes to
        self._count = 0

    def __len__(self) -> int:
        return self._count

    @property
    def shape(self) -> tuple[int, int] | None:
        return None if self._frames is None else self._frames.shape[1:3]

    def reset(self) -> None:
        """Forget every frame (the block stays allocated)."""
        self._next = 0
        self._count = 0

    def push(self, index: int, t: float, grey: np.ndarray) -> None:
        """Copy ``grey`` (uint8, 2-D, the size of every other frame) in as the newest."""
        if grey.ndim != 2 or grey.dtype != np.uint8:
            raise ValueError("the frame buffer holds 2-D uint8 grey frames")
        if self._frames is None or self._frames.shape[1:3] != grey.shape:
            if self._frames is not None and self._count:
                raise ValueError(f"frame size {grey.shape} differs from the buffer's "
                                 f"{self._frames.shape[1:3]}")
            self._frames = np.empty((self.capacity, *grey.shape), np.uint8)
        np.copyto(self._frames[self._next], grey)
        self._times[self._next] = t
        self._indices[self._next] = index
        self._next = (self._next + 1) % self.capacity
        self._count = min(self._count + 1, self.capacity)

    def _slots(self) -> range:
        first = (self._next - self._count) % self.capacity
        return range(first, first + self._count)

    @property
    def first_index(self) -> int | None:
        """The oldest frame's index (None: empty)."""
        return None if not self._count else int(self._indices[self._slots()[0] % self.capacity])

    @property
    def last_index(self) -> int | None:
        """The newest frame's index (None: empty)."""
        return None if not self._count else int(self._indices[(self._next - 1) % self.capacity])

    def since(self, index: int) -> Iterator[tuple[int, float, np.ndarray]]:
        """``(index, t, grey view)`` of the frames from ``index`` on (all if older than
        the oldest), oldest first. The views are the ring's own memory: read-only, and
        valid until the next :meth:`push`."""
        assert self._frames is not None or not self._count
        for k in self._slots():
            slot = k % self.capacity
            i = int(self._indices[slot])
            if i >= index:
                view = self._frames[slot]  # type: ignore[index]
                view.flags.writeable = False
                yield i, float(self._times[slot]), view


class AreaDownscale:
    """``cv2.resize(img, dst, interpolation=cv2.INTER_AREA)`` for images of one size.

    OpenCV's area resize takes its slow generic path when the factor is not a whole
    number: most of a probe's window step when the window is large and its working image
    small (docs/decoder-staged.md, "Speed: session 31"). The same box averages come from the
    image's integral (exact integer sums), which is bilinear within every pixel, so
    sampling it bilinearly at the destination pixels' fractional edges gives each area
    sum exactly; the sums are then taken in float64 rather than OpenCV's float32, so an
    average within rounding of a half grey level may come out one level apart. Downscales
    below ``INTEGRAL_MIN_FACTOR`` keep ``cv2.resize`` (faster there).
    """

    def __init__(self, src: tuple[int, int], dst: tuple[int, int]) -> None:
        (sw, sh), (dw, dh) = src, dst
        self.src, self.dst = (int(sw), int(sh)), (int(dw), int(dh))
        self._fast = sw >= INTEGRAL_MIN_FACTOR * dw and sh >= INTEGRAL_MIN_FACTOR * dh
        xi, xf = _cuts(self.src[0], self.dst[0])
        yi, yf = _cuts(self.src[1], self.dst[1])
        # The integral's four neighbours of every edge crossing, as flat indices (only
        # those are read, not whole rows), and the bilinear weights.
        stride = self.src[0] + 1
        top, bottom = (yi * stride)[:, None], ((yi + 1) * stride)[:, None]
        self._corners = (top + xi, top + xi + 1, bottom + xi, bottom + xi + 1)
        self._xw = (1.0 - xf, xf)
        self._yw = (1.0 - yf[:, None], yf[:, None])
        self._inv_area = (dw / sw) * (dh / sh)
        self._total = np.empty((self.src[1] + 1, stride), np.int32)

    def __call__(self, img: np.ndarray) -> np.ndarray:
        """``img`` (uint8, 2-D, ``src``'s size) at ``dst``'s size."""
        if img.shape[1] != self.src[0] or img.shape[0] != self.src[1]:
            raise ValueError(f"image of {img.shape[1]}x{img.shape[0]} px, expected "
                             f"{self.src[0]}x{self.src[1]}")
        if not self._fast:
            return cv2.resize(img, self.dst, interpolation=cv2.INTER_AREA)
        # (h + 1, w + 1) int32: exact for any uint8 frame; written into one buffer
        total = cv2.integral(img, self._total, cv2.CV_32S).ravel()
        a, b, c, d = (total[k] for k in self._corners)
        (x0, x1), (y0, y1) = self._xw, self._yw
        # the integral interpolated along x on the rows above and below each edge, then
        # along y: bilinear in every pixel, so exact at the edges' fractional positions
        f = (a * x0 + b * x1) * y0 + (c * x0 + d * x1) * y1
        sums = f[1:, 1:] - f[:-1, 1:] - f[1:, :-1] + f[:-1, :-1]
        return cv2.convertScaleAbs(sums, alpha=self._inv_area)
