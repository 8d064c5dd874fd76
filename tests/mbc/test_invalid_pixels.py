"""Pixels the caller marks invalid (a masked LED) are no sender's motion."""

from __future__ import annotations

import numpy as np
import pytest
from vbc_mbc.config import DecoderConfigError, MBCDecoderConfig
from vbc_mbc.decoder import DecoderInputError, MBCDecoder

D = 12.0  # cross stroke (px): circle radius 36 px


def _scene(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    background = rng.integers(60, 120, (480, 640)).astype(np.uint8)
    tool = rng.integers(120, 250, (24, 24)).astype(np.uint8)
    return background, tool


def _lit(i: int) -> bool:
    return (i // 3) % 2 == 1  # an LED on for 3 frames, off for 3


def _measure(invalid_at: tuple[int, int] | None, steps: int = 26
             ) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame sender flow of a tool moving 1 px/frame right, with the pixels of a 32 px
    box at ``invalid_at`` (offset from the tool) marked invalid while the LED is lit; and
    whether the mask appeared or vanished at each of those frames."""
    rng = np.random.default_rng(3)
    background, tool = _scene(rng)
    dec = MBCDecoder()
    dec._shape = (480, 640)
    lock = dec._make_lock(1, np.array([320.0, 240.0]), D, 6.0)
    x0, y0, x1, y1 = lock.box
    out = []
    for i in range(steps):
        x, y = 300 + i, 250
        frame = background.copy()
        frame[y:y + 24, x:x + 24] = tool
        invalid = None
        if invalid_at is not None and _lit(i):
            invalid = np.zeros((480, 640), np.uint8)
            ox, oy = x + invalid_at[0], y + invalid_at[1]
            invalid[oy - 4:oy + 28, ox - 4:ox + 28] = 255
        dec._note_invalid(invalid, i)
        v, _ = dec._window_step(lock, frame[y0:y1, x0:x1], i / 30.0, i)
        out.append(v)
    first = 10  # past the change gate's start (the tool's sudden appearance)
    step = np.array([_lit(i) != _lit(i - 1) for i in range(first, steps)])
    return np.array(out[first:]), step


def test_flow_is_left_out_where_the_painting_begins_or_ends() -> None:
    blind, step = _measure(None)
    # the tool's 1 px a frame, right
    assert np.median(np.abs(blind[:, 0] - 1.0)) < 0.1 and np.abs(blind[:, 1]).max() < 0.2
    told, _ = _measure((0, 0))
    assert step.sum() >= 5
    # the tool under a mask that appeared or vanished: nothing of it is measured there...
    assert np.all(told[step] == 0.0)
    # ...while a mask held over both frames steps nowhere, and is measured through (the
    # tool's corners are seeded again after each step, so not to the last bit)
    np.testing.assert_allclose(told[~step], blind[~step], atol=0.1)
    # invalid pixels away from the tool change nothing
    np.testing.assert_array_equal(_measure((-70, -60))[0], blind)


def test_invalid_must_match_the_frame() -> None:
    dec = MBCDecoder()
    frame = np.zeros((48, 64), np.uint8)
    dec.process(frame, 0.0, 0)
    with pytest.raises(DecoderInputError):
        dec.process(frame, 1 / 30, 1, invalid=np.zeros((10, 10), np.uint8))
    assert dec.process(frame, 2 / 30, 2, invalid=np.zeros((48, 64), bool)) == []
    with pytest.raises(DecoderConfigError):
        MBCDecoderConfig(invalid_margin=-1)


def test_old_invalid_masks_are_dropped() -> None:
    """Masks are kept only while their frame may still be measured (the replay buffer,
    or the look-back's if longer)."""
    frame = np.zeros((48, 64), np.uint8)
    mask = np.zeros((48, 64), np.uint8)
    mask[10:20, 10:20] = 1
    for buffer_s, lookback_s, n in ((1.0, 0.0, 90), (1.0, 2.0, 150), (2.0, 1.0, 150)):
        dec = MBCDecoder(MBCDecoderConfig(buffer_seconds=buffer_s, lookback_seconds=lookback_s))
        for i in range(n):
            dec.process(frame, i / 30, i, invalid=mask)
        kept = 30 * max(buffer_s, lookback_s) + 4
        assert min(dec._invalid) >= n - kept and len(dec._invalid) <= kept
        assert len(dec._invalid) >= kept - 8
