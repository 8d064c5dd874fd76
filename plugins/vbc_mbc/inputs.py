"""What every MBC decoder refuses at its input: frames it cannot use, named in one line."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

#: The motion modality's channel (its events' ``channel``).
CHANNEL = "mbc"


class DecoderInputError(ValueError):
    """A frame the decoder cannot use (not an image, wrong size, time going backwards)."""


def check_frame(frame: Any, t: float, last_t: float,
                shape: tuple[int, ...] | None) -> tuple[int, ...]:
    """Refuse a frame an MBC decoder cannot use (one :class:`DecoderInputError` line): not an
    8-bit image of 1, 3 or 4 channels, a time before ``last_t``, or a size other than the
    stream's ``shape`` (None before the first frame). Returns the stream's frame size."""
    if not isinstance(frame, np.ndarray) or frame.ndim not in (2, 3) or frame.size == 0:
        raise DecoderInputError("mbc decoder: frame is not an image array")
    if frame.dtype != np.uint8:
        raise DecoderInputError(f"mbc decoder: expected 8-bit frames, got {frame.dtype}")
    if frame.ndim == 3 and frame.shape[2] not in (1, 3, 4):
        raise DecoderInputError(f"mbc decoder: {frame.shape[2]} channels unsupported")
    if not math.isfinite(t) or t < last_t:
        raise DecoderInputError(f"mbc decoder: timestamp {t!r} goes backwards")
    if shape is not None and frame.shape[:2] != shape:
        raise DecoderInputError(f"mbc decoder: frame size {frame.shape[:2]} changed "
                                f"from {shape}")
    return frame.shape[:2]
