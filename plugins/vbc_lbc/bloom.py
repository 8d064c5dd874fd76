"""An LED's bloom: what tells a lit LED from a white highlight on a wall of its colour.

Public (``vbc_lbc.PUBLIC_MODULES``): the light decoder uses it to accept a light, the hybrid
decoder's blob mask to find the LED it paints over.
"""

from __future__ import annotations

import cv2
import numpy as np


def bloom_kernel(bloom_px: int) -> np.ndarray:
    """The structuring element reaching ``bloom_px`` around a core (see :func:`bloom_touches`)."""
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * bloom_px + 1, 2 * bloom_px + 1))


def bloom_touches(colour: np.ndarray, core: np.ndarray, kernel: np.ndarray,
                  min_px: int) -> bool:
    """Whether ``min_px`` pixels of the LED's ``colour`` lie within ``kernel`` of the core
    blob ``core`` (0/255 masks of one box).

    An LED's bloom touches its core; a white highlight on a wall of the LED's colour has a
    pale, unsaturated rim between them (measured on a red wall at 2 m: the arm's bolt heads
    20 px from the LED, the wall's colour 3-4 px out, read as the LED lit in its gaps and
    IPIs; the hybrid decoder's blob mask had them masked in 737 of 746 frames at 1 m).
    """
    return cv2.countNonZero(colour & cv2.dilate(core, kernel)) >= min_px
