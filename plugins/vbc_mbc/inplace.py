"""A search track that moves in place: where a sender may be when its crosses were spoilt.

A sender draws its cross and its arcs inside a circle a few of its own sizes wide, at the
speed of an arm; a person or a machine crossing the view moves many of its sizes a second
and leaves. When passers-by spoil every stroke of the sender's search track (they walk
right behind it through both crosses), the track itself still stays where the sender is:
:func:`in_place` tells such a track from its last few seconds of blobs, and the decoder
then measures a window there like a probe's (``stages.probes``).

Measured on the bench's clips (the sender's search tracks, 3 s of blobs): the centres of
its blobs stay within 1.7-3.8 of its sizes of their median (clean, 1-5 m; 2-4.8 with
passers-by merging, mostly under 3), its blobs' speeds add up to 2-6 sizes; a
passer-by's to 15-21 sizes, and its extent is 4.5 or more of its (larger) sizes. A big
machine far behind the sender, as slow as 54 px/s, stays within 3 of its sizes, but its
blobs' centres travel one way by several sizes; the sender's come back. The sender's size
(the equivalent radius of its search blob) is 2.4-3.3 times the cross's stroke d.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class InPlaceParams:
    """What makes a track's recent blobs a sender moving in place."""

    #: Seconds of the track's blobs looked at (0: off).
    seconds: float = 3.0
    #: Share of those seconds' search frames in which the track had a blob.
    min_cover: float = 0.5
    #: The blobs' centres within this many sizes of their median.
    max_extent: float = 4.0
    #: The median centre of the first third of those blobs within this many sizes of the
    #: last third's: a slow machine far behind the sender is as confined, but goes one way.
    max_travel: float = 1.5
    #: The blobs' speeds (full-resolution px/frame, summed) between these many sizes.
    min_path: float = 2.0
    max_path: float = 8.0


@dataclass(frozen=True)
class InPlace:
    """A track moving in place: where (full-resolution px), how widely, its size."""

    centre: tuple[float, float]
    extent: float
    size: float
    path: float


def in_place(history: deque, now: float, frame_interval: float, params: InPlaceParams
             ) -> InPlace | None:
    """Whether the blobs in ``history`` ((t, x, y, radius, speed) per search frame, full
    resolution) over the last ``params.seconds`` describe a sender moving in place."""
    p = params
    if p.seconds <= 0 or not history:
        return None
    since = now - p.seconds
    rows = [r for r in history if r[0] > since]
    if len(rows) < p.min_cover * p.seconds / max(frame_interval, 1e-6):
        return None
    a = np.asarray(rows, np.float64)
    if a[-1, 0] - a[0, 0] < 0.9 * p.seconds:  # a track younger than that says too little
        return None
    size = float(np.median(a[:, 3]))
    if size <= 0:
        return None
    med = np.median(a[:, 1:3], axis=0)
    extent = float(np.max(np.hypot(a[:, 1] - med[0], a[:, 2] - med[1])))
    path = float(a[:, 4].sum())
    if extent > p.max_extent * size or not p.min_path * size <= path <= p.max_path * size:
        return None
    k = max(1, len(a) // 3)
    travel = np.median(a[-k:, 1:3], axis=0) - np.median(a[:k, 1:3], axis=0)
    if float(np.hypot(*travel)) > p.max_travel * size:
        return None
    return InPlace(centre=(float(med[0]), float(med[1])), extent=extent, size=size,
                   path=path)


def blob_radius(n: float, scale: float) -> float:
    """The equivalent radius (full-resolution px) of a search blob of ``n`` pixels."""
    return math.sqrt(max(n, 1.0) / math.pi) / scale
