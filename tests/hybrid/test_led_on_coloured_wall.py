"""An LED in front of a wall of its own colour: white highlights there are not the LED.

The light decoder takes a saturated core with the LED's colour around it for a light. On a red
wall every white highlight (the arm's bolt heads) has red around it too, a few pixels out,
beyond a pale rim; the LED's own bloom touches its core. Before the rim test, the bolt heads
beside a moving LED read as the LED lit in its gaps and IPIs, and no session decoded.
"""

from __future__ import annotations

import cv2
import numpy as np
from vbc_hybrid.decoder import LBC_ON_ARM
from vbc_hybrid.encoder import encode
from vbc_hybrid.simulate import iter_hybrid_frames
from vbc_lbc.decoder import LbcDecoder, make_decoder

from vbc_core.lvu import Symbol, Toggle

#: BGR of a red / magenta wall: HSV hue ~173, saturation ~90, value ~150, inside the red LED's
#: colour test (s >= 60, v >= 100).
RED_WALL = (95, 70, 150)


def _red_wall(shape: tuple[int, int], seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    img = np.empty((*shape, 3), np.float64)
    img[:] = RED_WALL
    return np.clip(img + rng.normal(0, 8, img.shape), 0, 255).astype(np.uint8)


def test_a_highlight_on_a_red_wall_is_not_a_light_but_the_led_is() -> None:
    img = _red_wall((120, 160))
    # a white highlight with a pale, unsaturated rim 3 px wide: red only beyond it
    cv2.circle(img, (40, 60), 6, (200, 200, 205), -1)
    cv2.circle(img, (40, 60), 3, (250, 250, 250), -1)
    # an LED: a blown-out core with its red bloom touching it
    cv2.circle(img, (120, 60), 5, (40, 40, 255), -1)
    cv2.circle(img, (120, 60), 3, (255, 255, 255), -1)
    hsv = cv2.cvtColor(img, cv2.COLOR_BGR2HSV)
    assert hsv[60, 52, 1] >= 60 and hsv[60, 52, 2] >= 100  # the wall passes the colour test
    lights, _ = LbcDecoder()._detect(img, 0, 0, 230.0)
    assert len(lights) == 1
    assert abs(lights[0, 0] - 120) < 1.0 and abs(lights[0, 1] - 60) < 1.0


def test_led_on_a_moving_arm_in_front_of_a_red_wall(tmp_path) -> None:
    wall = tmp_path / "red_wall.png"
    cv2.imwrite(str(wall), _red_wall((480, 640)))
    decoder = make_decoder(fps=30.0, **LBC_ON_ARM)
    events = []
    for i, t, f in iter_hybrid_frames(encode([2, 1, 3]), distance=2.0, seed=0,
                                      background=str(wall)):
        events += decoder.process(f, t, i)
    events += decoder.finish()
    assert [type(e).__name__ if not isinstance(e, Symbol) else e.lvu for e in events] == [
        "Toggle", 2, 1, 3, "Toggle"]
    assert all(isinstance(e, Symbol | Toggle) for e in events)


def test_the_blob_mask_leaves_a_highlight_on_a_red_wall_alone() -> None:
    from vbc_hybrid.mask import BlobMasker

    img = _red_wall((120, 160))
    cv2.circle(img, (40, 60), 6, (200, 200, 205), -1)
    cv2.circle(img, (40, 60), 3, (250, 250, 250), -1)
    mask, boxes = BlobMasker().find(img)
    assert boxes == [] and not mask.any()
    cv2.circle(img, (120, 60), 5, (40, 40, 255), -1)
    cv2.circle(img, (120, 60), 3, (255, 255, 255), -1)
    mask, boxes = BlobMasker().find(img)
    assert len(boxes) == 1 and mask[60, 120] and not mask[60, 40]


def test_the_motion_decoder_is_told_the_painted_pixels() -> None:
    from vbc_hybrid.decoder import HybridDecoder

    img = _red_wall((120, 160))
    cv2.circle(img, (120, 60), 5, (40, 40, 255), -1)
    cv2.circle(img, (120, 60), 3, (255, 255, 255), -1)
    for mark in (True, False):
        dec = HybridDecoder(fps=30.0, mark_invalid=mark)
        seen = []
        real = dec.mbc.process

        def spy(frame, t, index, invalid=None, real=real, seen=seen):
            seen.append(invalid)
            return real(frame, t, index, invalid=invalid)

        dec.mbc.process = spy
        dec.process(img, 0.0, 0)
        assert dec.last_mask is not None and dec.last_mask[60, 120]
        assert (seen[0] is dec.last_mask) if mark else seen[0] is None
