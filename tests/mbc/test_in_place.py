"""In-place tracks (``vbc_mbc.inplace``): a search track that moves like a sender (in place,
at an arm's pace) is told from a passer-by even when no stroke of it looked like the cross
(the staged search probes it, ``stages.probes``)."""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import pytest
from vbc_mbc.inplace import InPlaceParams, blob_radius, in_place

FPS = 30.0


def _history(xy: np.ndarray, radius: float = 10.0) -> deque:
    """(t, x, y, radius, speed) rows of a track whose blob centres are ``xy``."""
    speeds = np.r_[0.0, np.hypot(*np.diff(xy, axis=0).T)]
    return deque((i / FPS, float(x), float(y), radius, float(v))
                 for i, ((x, y), v) in enumerate(zip(xy, speeds, strict=True)))


def test_a_sender_drawing_arcs_moves_in_place() -> None:
    # 3 s of arcs back and forth on a circle of radius 11 px around (300, 200): 5 m.
    t = np.arange(90) / FPS
    ang = 0.6 * np.sin(2 * math.pi * t / 1.5)
    xy = np.c_[300 + 11 * np.sin(ang), 200 - 11 * np.cos(ang)]
    ip = in_place(_history(xy, radius=10.0), t[-1], 1 / FPS, InPlaceParams())
    assert ip is not None
    assert ip.centre == pytest.approx((300.0, 190.0), abs=4.0)
    assert ip.extent < 15 and ip.size == pytest.approx(10.0)


def test_a_passer_by_does_not_move_in_place() -> None:
    t = np.arange(90) / FPS
    walking = np.c_[50 + 90 * t, np.full_like(t, 200.0)]  # 90 px/s across the view
    assert in_place(_history(walking, radius=25.0), t[-1], 1 / FPS, InPlaceParams()) is None


def test_a_still_or_rarely_seen_track_does_not_count() -> None:
    t = np.arange(90) / FPS
    still = np.c_[np.full_like(t, 300.0), np.full_like(t, 200.0)]
    assert in_place(_history(still), t[-1], 1 / FPS, InPlaceParams()) is None
    ang = 0.6 * np.sin(2 * math.pi * t / 1.5)
    xy = np.c_[300 + 11 * np.sin(ang), 200 - 11 * np.cos(ang)]
    sparse = deque(list(_history(xy))[::4])  # a blob in a quarter of the frames
    assert in_place(sparse, t[-1], 1 / FPS, InPlaceParams()) is None
    assert in_place(_history(xy), t[-1], 1 / FPS, InPlaceParams(seconds=0.0)) is None


def test_blob_radius_is_full_resolution() -> None:
    assert blob_radius(math.pi * 25, 0.5) == pytest.approx(10.0)
