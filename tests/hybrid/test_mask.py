"""LED suppression before the flow: what each mask finds and what the fill leaves."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from vbc_hybrid.mask import BlobMasker, FlickerMasker, MaskError, fill_masked
from vbc_lbc.render import draw_led


def _scene(seed: int = 0) -> np.ndarray:
    """A grey, blotchy wall (like the simulator's: muted, little colour)."""
    rng = np.random.default_rng(seed)
    grey = rng.uniform(80, 130, (4, 5)).astype(np.float32)
    img = cv2.resize(grey, (160, 120), interpolation=cv2.INTER_CUBIC)
    return np.repeat(np.clip(img, 0, 255).astype(np.uint8)[..., None], 3, axis=2)


def test_blob_mask_covers_a_red_led_and_not_a_white_lamp():
    frame = _scene()
    frame[20:26, 20:26] = 255  # a small white lamp: no red bloom
    draw_led(frame, (100.0, 60.0), 1.0, radius=2.0)
    mask, boxes = BlobMasker(margin_px=2).find(frame)
    assert len(boxes) == 1
    assert mask[60, 100] == 255 and mask[23, 23] == 0
    assert mask.sum() / 255 < 400  # the LED's neighbourhood only


def test_blob_mask_is_empty_without_an_led():
    mask, boxes = BlobMasker().find(_scene(1))
    assert boxes == [] and not mask.any()


def test_fill_replaces_the_led_with_its_surroundings():
    base = _scene(2)
    lit = base.copy()
    draw_led(lit, (80.0, 60.0), 1.0, radius=2.0)
    mask, boxes = BlobMasker(margin_px=3).find(lit)
    out = lit.copy()
    fill_masked(out, mask, boxes, radius=5)
    sel = mask > 0
    glow = np.abs(lit.astype(int) - base).max(axis=2) > 40  # where the LED shows
    assert glow.any() and sel[glow].all()
    before = np.abs(lit[glow].astype(int) - base[glow]).mean()
    after = np.abs(out[glow].astype(int) - base[glow]).mean()
    assert after < 0.2 * before
    assert (out[~sel] == lit[~sel]).all()  # nothing else touched


def test_fft_mask_finds_a_blinking_spot_and_not_a_moving_edge():
    fm = FlickerMasker(fps=30.0, frames=8, scale=2, min_amplitude=60.0)
    found = []
    for i in range(24):
        frame = _scene(3)
        x = 40 + i // 2  # a dark bar moving right at half a pixel a frame
        frame[:, x:x + 10] = 30
        if (i // 3) % 2 == 0:  # an LED blinking 3 frames on, 3 off (5 Hz)
            draw_led(frame, (120.0, 60.0), 1.0, radius=2.0)
        mask, boxes = fm.find(frame)
        found.append(bool(boxes))
        if i >= 8:
            assert mask[60, 120] == 255
            assert not mask[:, 30:70].any()
    assert not any(found[:7])  # needs a full buffer first
    assert all(found[8:])  # and keeps masking through the LED's dark frames


def test_fft_mask_ignores_a_still_scene():
    fm = FlickerMasker()
    rng = np.random.default_rng(4)
    base = _scene(4).astype(np.int16)
    for _ in range(12):
        noisy = np.clip(base + rng.normal(0, 3, base.shape), 0, 255).astype(np.uint8)
        _, boxes = fm.find(noisy)
        assert boxes == []


@pytest.mark.parametrize("kwargs", [{"frames": 2}, {"scale": 0}, {"min_hz": 40.0}])
def test_bad_fft_options(kwargs):
    with pytest.raises(MaskError):
        FlickerMasker(**kwargs)


def test_hold_fill_repeats_the_previous_clean_frame_under_the_mask():
    from vbc_hybrid.decoder import HybridDecoder

    dec = HybridDecoder(mask="blob", fill="hold")
    dark = _scene(5)
    assert dec.suppress(dark) is dark  # nothing to mask: the frame itself
    lit = dark.copy()
    draw_led(lit, (80.0, 60.0), 1.0, radius=2.0)
    out = dec.suppress(lit)
    assert out is not lit and (lit == dark).sum() < lit.size  # the input is left alone
    # wherever the LED showed, the pixels came back from the unlit frame
    assert (np.abs(out.astype(int) - dark).max(axis=2) <= 40).all()
    with pytest.raises(MaskError):
        HybridDecoder(fill="smear")


def test_light_mask_covers_the_glow_of_the_lights_it_is_given():
    from vbc_hybrid.mask import LightMasker

    base = _scene(6)
    lit = base.copy()
    draw_led(lit, (80.0, 60.0), 1.0, radius=2.0)
    lm = LightMasker(after_frames=1)
    lm.update(np.array([[80.0, 60.0, 12.0]]))
    mask, boxes = lm.find(lit)
    glow = np.abs(lit.astype(int) - base).max(axis=2) > 8  # where the LED shows
    assert boxes and glow.any() and (mask[glow] > 0).mean() > 0.95
    assert (mask > 0).sum() < 3 * glow.sum()  # the glow, not the whole disc
    lm.update(np.empty((0, 3)))  # dark now: still masked for after_frames
    assert lm.find(lit)[1]
    lm.update(np.empty((0, 3)))
    assert not lm.find(lit)[1]
    # a light in the next frame is masked already (the motion channel runs a frame behind)
    mask, boxes = lm.find(lit, ahead=np.array([[80.0, 60.0, 12.0]]))
    assert boxes and mask[60, 80] == 255


def test_light_mask_leaves_a_white_highlight_without_a_light():
    from vbc_hybrid.mask import LightMasker

    frame = _scene(7)
    frame[20:26, 20:26] = 255
    lm = LightMasker()
    lm.update(np.empty((0, 3)))
    mask, boxes = lm.find(frame)
    assert boxes == [] and not mask.any()


MASKS = ("light", "blob")


@pytest.fixture(scope="module")
def broken_clip_decoded() -> dict:
    """[2, 5, 1] at 3 m, nominal light, seed 5, rendered once and read by one hybrid decoder
    per mask (each given its own copy of every frame): ``{mask: (decoder, events)}``."""
    from vbc_hybrid.decoder import make_decoder
    from vbc_hybrid.encoder import encode
    from vbc_hybrid.simulate import iter_hybrid_frames

    decoders = {m: make_decoder(fps=30.0, mode="redundant", mask=m) for m in MASKS}
    events: dict[str, list] = {m: [] for m in MASKS}
    for i, t, f in iter_hybrid_frames(encode([2, 5, 1]), distance=3.0, lighting="nominal",
                                      seed=5):
        for m, dec in decoders.items():
            events[m] += dec.process(f.copy(), t, i)
    return {m: (dec, events[m] + dec.finish()) for m, dec in decoders.items()}


@pytest.mark.parametrize("mask", MASKS)
def test_masks_keep_the_motion_channel_on_a_clip_the_led_broke(mask, broken_clip_decoded):
    """[2, 5, 1] at 3 m, nominal light (the benchmark's scene): with the frames unmasked the
    session-2 decoder saw the LED's steps during the opening cross's dwells as jitter strokes
    and never found the cross (only the closing one); masked, both channels read."""
    from vbc_hybrid.bench import channel_ok

    dec, events = broken_clip_decoded[mask]
    assert dec.mask_method == mask
    assert channel_ok(events, "mbc", [2, 5, 1])
    assert channel_ok(events, "lbc", [2, 5, 1])
    assert dec.masked_frames > 50


def test_a_callers_invalid_pixels_reach_the_motion_channel_with_the_painted_led():
    """``HybridDecoder.process(..., invalid=)`` (the Decoder protocol): the motion decoder is
    told the caller's pixels joined to the LED it painted over (``mark_invalid``); the light
    decoder gets the frame untouched."""
    from vbc_hybrid.decoder import HybridDecoder

    dec = HybridDecoder(mask="blob", fill="blur", mark_invalid=True)
    told = []
    motion, light = dec.mbc.process, dec.lbc.process
    dec.mbc.process = lambda f, t, i, invalid=None: told.append(invalid) or motion(f, t, i)
    dec.lbc.process = lambda f, t, i, invalid=None: told.append(("lbc", invalid)) or light(
        f, t, i)
    lit = _scene(5)
    draw_led(lit, (80.0, 60.0), 1.0, radius=2.0)
    theirs = np.zeros(lit.shape[:2], np.uint8)
    theirs[:10, :20] = 1
    dec.process(lit, 0.0, 0, invalid=theirs)
    assert told[0][0] == "lbc" and told[0][1] is theirs
    got = told[1]
    assert got is not None and got.shape == theirs.shape
    assert (got[:10, :20] == 255).all()  # the caller's pixels
    assert (got[55:66, 75:86] == 255).any()  # and the LED's
    assert (got[80:, 100:] == 0).all()  # nothing else
    dec.process(_scene(5), 1 / 30, 1)  # no caller mask, no LED: the motion channel is told
    assert told[-1] is None  # nothing
