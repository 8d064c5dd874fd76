"""Pixels the caller painted over (``process(..., invalid=mask)``), kept per frame.

The hybrid decoder paints a blinking LED over with what those pixels showed before, and
tells the motion decoder which pixels it painted. A patch held over two frames does not
move; the step where the painting begins or ends (the held view catching up with the arm)
reads as a jump. So the flow between two frames is no one's motion exactly where one of
them was painted and the other was not (the legacy decoder's rule, kept; docs/decoder.md
has its measurement).

:class:`PaintedPixels` keeps each painted frame's mask (its bounding patch only) for as long
as the caller may still measure that frame, and answers "which pixels of this box are no
one's motion between frames ``prev`` and ``index``", grown by a margin.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..inputs import DecoderInputError

Box = tuple[int, int, int, int]


class PaintedPixels:
    """The painted pixels of recent frames; ``margin`` px (full resolution) are added around
    them in every answer (the flow smears a step over its neighbours)."""

    def __init__(self, margin: int = 1) -> None:
        self.margin = int(margin)
        self._kernel = (cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * self.margin + 1,) * 2)
                        if self.margin > 0 else None)
        self._masks: dict[int, tuple[int, int, np.ndarray]] = {}

    def __len__(self) -> int:
        return len(self._masks)

    def note(self, index: int, invalid: np.ndarray | None, shape: tuple[int, int]) -> None:
        """Frame ``index``'s mask (non-zero: painted; None: nothing painted) of a frame of
        ``shape`` (h, w)."""
        if invalid is None:
            return
        if not isinstance(invalid, np.ndarray) or invalid.ndim != 2 or invalid.shape != shape:
            raise DecoderInputError("mbc decoder: the invalid mask must be a 2-D array of the "
                                    "frame's size")
        inv = invalid if invalid.dtype == np.uint8 else (invalid != 0).astype(np.uint8)
        x, y, w, h = cv2.boundingRect(inv)
        if w and h:
            self._masks[index] = (x, y, cv2.compare(inv[y:y + h, x:x + w], 0, cv2.CMP_GT))

    def forget_before(self, index: int) -> None:
        """Drop the masks of frames before ``index`` (no longer measured)."""
        for k in [k for k in self._masks if k < index]:
            del self._masks[k]

    def between(self, box: Box, index: int, prev: int | None) -> np.ndarray | None:
        """A 0/1 uint8 mask of ``box`` (x0, y0, x1, y1, frame px; the mask has the box's
        size) where the flow from frame ``prev`` to ``index`` is no one's motion: the
        pixels painted in one of the two frames only when exactly one was painted, grown by
        the margin; None when there are none."""
        if not self._masks or (index in self._masks) == (prev in self._masks):
            return None
        x0, y0, x1, y1 = box
        out: np.ndarray | None = None
        for k in (index, prev):
            got = self._masks.get(k) if k is not None else None
            if got is None:
                continue
            px, py, patch = got
            # the margin reaches into the box from painted pixels just outside it
            m = self.margin
            ax0, ay0 = max(x0 - m, px), max(y0 - m, py)
            ax1, ay1 = min(x1 + m, px + patch.shape[1]), min(y1 + m, py + patch.shape[0])
            if ax1 <= ax0 or ay1 <= ay0:
                continue
            if out is None:
                out = np.zeros((y1 - y0 + 2 * m, x1 - x0 + 2 * m), np.uint8)
            out[ay0 - y0 + m:ay1 - y0 + m, ax0 - x0 + m:ax1 - x0 + m] |= (
                patch[ay0 - py:ay1 - py, ax0 - px:ax1 - px])
        if out is None:
            return None
        out = np.minimum(out, 1)
        if self._kernel is not None:
            out = cv2.dilate(out, self._kernel)
        m = self.margin
        out = out[m:out.shape[0] - m, m:out.shape[1] - m]
        return out if out.any() else None


def boxes_mask(boxes: list[Box] | tuple[Box, ...], shape: tuple[int, int],
               into: np.ndarray | None = None) -> np.ndarray | None:
    """A 0/1 uint8 mask of a frame of ``shape`` (h, w) set inside ``boxes`` (clipped;
    ``into``: or'ed into that mask); None when no box overlaps the frame and ``into`` is
    None."""
    h, w = shape
    out = into
    for x0, y0, x1, y1 in boxes:
        xa, ya = max(0, int(x0)), max(0, int(y0))
        xb, yb = min(w, int(np.ceil(x1))), min(h, int(np.ceil(y1)))
        if xb <= xa or yb <= ya:
            continue
        if out is None:
            out = np.zeros((h, w), np.uint8)
        out[ya:yb, xa:xb] = 1
    return out
