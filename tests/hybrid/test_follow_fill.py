"""The follow fill: what the LED hides on a moving tool is painted moving with it."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from vbc_hybrid.decoder import HybridDecoder
from vbc_hybrid.follow import FollowFill
from vbc_hybrid.mask import MaskError
from vbc_lbc.render import draw_led
from vbc_mbc.config import DecoderConfigError
from vbc_mbc.stages.config import StagedConfig

W, H = 160, 120
SPEED = 2.0  # px/frame, to the right (draw_led places the LED on whole pixels)


def _texture(seed: int, shape: tuple[int, int], lo: float, hi: float) -> np.ndarray:
    rng = np.random.default_rng(seed)
    small = rng.uniform(lo, hi, (shape[0] // 4, shape[1] // 4)).astype(np.float32)
    return cv2.resize(small, (shape[1], shape[0]), interpolation=cv2.INTER_CUBIC)


WALL = _texture(0, (H, W), 60, 90)
TOOL = _texture(1, (40, 40), 120, 220)


def _view(k: int) -> np.ndarray:
    """Frame ``k`` without the LED: a textured tool sliding over a textured wall."""
    x = 40.0 + SPEED * k
    img = WALL.copy()
    shift = np.float32([[1, 0, x], [0, 1, 40]])
    tool = cv2.warpAffine(TOOL, shift, (W, H), flags=cv2.INTER_LINEAR,
                          borderMode=cv2.BORDER_CONSTANT, borderValue=-1)
    img = np.where(tool >= 0, tool, img)
    return np.repeat(np.clip(img, 0, 255).astype(np.uint8)[..., None], 3, axis=2)


def _led_at(k: int) -> tuple[float, float]:
    return 40.0 + SPEED * k + 20.0, 60.0  # the middle of the tool


def _painted_error(fill: str, lit: set[int], scored: range, frames: int = 14) -> float:
    """Mean |painted - true view| over the masked pixels of the ``scored`` frames."""
    dec = HybridDecoder(fps=30.0, fill=fill)
    errs = []
    for k in range(frames):
        view = _view(k)
        frame = view.copy()
        if k in lit:
            draw_led(frame, _led_at(k), 1.0, radius=2.5)
        out = dec.suppress(frame, index=k)
        if k in lit and k in scored:
            assert dec.last_mask is not None, "the LED was not masked"
            sel = dec.last_mask > 0
            errs.append(np.abs(out[sel].astype(int) - view[sel].astype(int)).mean())
    return float(np.mean(errs))


def test_follow_paints_what_the_moving_led_hides_better_than_holding_it_still():
    # a short pulse, a gap, then six frames lit: a held patch falls 12 px behind the tool
    lit = {2, 3, *range(6, 12)}
    follow = _painted_error("follow", lit, range(6, 12))
    hold = _painted_error("hold", lit, range(6, 12))
    assert follow < 0.25 * hold, (follow, hold)
    assert follow < 5.0  # grey levels: the painting is close to the hidden view


def test_follow_uses_the_velocity_from_the_last_pulse_for_the_first_lit_frame():
    # two pulses: the second's first frame is back-dated by the velocity between them
    fill = FollowFill(core_v=230, max_gap=12)
    prev = _view(0)
    pulses = (range(2, 4), range(7, 9))
    first_error = {}
    for k in range(1, 10):
        view = _view(k)
        frame = view.copy()
        if not any(k in p for p in pulses):
            fill.unlit()
            prev = view
            continue
        draw_led(frame, _led_at(k), 1.0, radius=2.5)
        core = (frame.max(axis=2) >= 230).astype(np.uint8) * 255
        mask = cv2.dilate(core, np.ones((7, 7), np.uint8))
        x, y, bw, bh = cv2.boundingRect(mask)
        out = frame.copy()
        fill.paint(out, frame, mask, [(x, y, x + bw, y + bh)], prev, k)
        sel = mask > 0
        err = np.abs(out[sel].astype(int) - view[sel].astype(int)).mean()
        if k in (2, 7):
            first_error[k] = err
        prev = out
    # the first pulse starts with no history (held still), the second with its velocity
    assert first_error[7] < 0.6 * first_error[2], first_error


def test_centre_is_the_led_core_not_the_mask():
    frame = _view(0)
    draw_led(frame, (121.0, 99.0), 1.0, radius=2.5)  # on the wall
    mask = np.zeros((H, W), np.uint8)
    mask[90:112, 110:140] = 255  # a mask reaching well past the LED, off centre
    cx, cy = FollowFill(core_v=230).centre(frame, mask, (110, 90, 140, 112))
    assert abs(cx - 121.0) < 0.25 and abs(cy - 99.0) < 0.25  # the mask's centre: (125, 101)


def test_unknown_fill_is_refused():
    with pytest.raises(MaskError, match="fill must be one of"):
        HybridDecoder(fill="smear")


def test_the_motion_channel_is_the_staged_decoder_with_the_mbc_table():
    # the mbc table is the staged decoder's stage tables, checked by it
    assert HybridDecoder(fps=30.0).mbc.cfg.search.gate_k == StagedConfig().search.gate_k
    assert HybridDecoder(fps=30.0, mbc={"search": {"gate_k": 4.5}}).mbc.cfg.search.gate_k == 4.5
    with pytest.raises(DecoderConfigError, match="gate_k"):
        HybridDecoder(fps=30.0, mbc={"search": {"gate_k": -1}})
    with pytest.raises(MaskError, match="staged"):
        HybridDecoder(fps=30.0, mbc={"decoder": "legacy"})
