"""The frame buffer: the last grey frames of the stream, their times and indices.

A preallocated ring (one ``(capacity, H, W)`` uint8 block, allocated on the first frame),
so searching costs one copy per frame and no allocation. The look-back reads it
(:func:`~vbc_mbc.stages.lookback.look_back`); views it hands out stay valid only until
the ring wraps past them, which is why :meth:`FrameBuffer.since` copies nothing but is
meant to be consumed before the next :meth:`FrameBuffer.push`.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np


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
