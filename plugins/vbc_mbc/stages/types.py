"""Plain values passed between the stages of the staged MBC decoder.

Only data lives here (no pixels are read, nothing is measured): the window stage produces
:class:`ToolStroke` values, the calibration and the reader consume them. Fields may be added
(with defaults) but never change meaning, because both sides are tested against them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class ToolStroke:
    """One move of the sender's tool point between two rests, as the camera saw it.

    ``points`` holds the tool point in *frame* pixels (x right, y down, sub-pixel), one row per
    frame from ``frame_start`` to ``frame_end`` inclusive, with ``times`` the frames' times in
    seconds. ``measured`` says which rows were observed; the others were bridged (predicted
    through an occlusion or a lost frame), so a reader can weigh them less. ``flow_length`` is
    the path length in px that the window's dense flow integrated over the same frames, an
    independent second measurement (``nan`` when the window stage did not measure it).
    ``end`` says how the move ended: ``"rest"`` (the tool stopped), ``"flush"`` (the stream
    ended or the session was cut) or ``"lost"`` (the tool could not be followed).
    """

    frame_start: int
    frame_end: int
    times: np.ndarray
    points: np.ndarray
    measured: np.ndarray
    flow_length: float = math.nan
    end: str = "rest"
    #: Stage-specific facts for traces (never needed to read the stroke).
    info: dict = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        n = self.frame_end - self.frame_start + 1
        if n < 1 or self.points.shape != (n, 2) or self.times.shape != (n,) \
                or self.measured.shape != (n,):
            raise ValueError(f"a ToolStroke of frames {self.frame_start}-{self.frame_end} needs "
                             f"{n} rows of times, points and measured")

    @property
    def t_start(self) -> float:
        return float(self.times[0])

    @property
    def t_end(self) -> float:
        return float(self.times[-1])

    @property
    def duration(self) -> float:
        return self.t_end - self.t_start

    @property
    def chord(self) -> float:
        """Straight-line distance from the first to the last point (px)."""
        return float(np.hypot(*(self.points[-1] - self.points[0])))

    @property
    def path_length(self) -> float:
        """Length of the polyline through the points (px)."""
        return float(np.hypot(*np.diff(self.points, axis=0).T).sum()) if len(self.points) > 1 \
            else 0.0

    @property
    def measured_fraction(self) -> float:
        return float(np.mean(self.measured))


@dataclass(frozen=True)
class CrossCandidate:
    """An opening cross the full-frame search saw: where, how big, and when.

    ``centre`` and ``d`` (the stroke length) are in frame pixels, as the downscaled search
    measured them (coarse: the look-back re-measures the cross at full resolution).
    ``strokes`` holds each matched stroke's first and last frame, in order; ``first`` is the
    number (1-7) of the first of them (2 or 3 when the search missed the leading strokes).
    ``size`` is the sender's radius in px (its blob's), which pads the window.
    """

    centre: tuple[float, float]
    d: float
    strokes: tuple[tuple[int, int], ...]
    size: float
    track_id: int = 0
    residual: float = 0.0
    first: int = 1
    #: The frame and time at which the search recognised it.
    index: int = 0
    t: float = 0.0
    #: A probe's own measurement of the cross, handed over with it: ``(window stage, its
    #: moves)``, the stage fed up to ``index`` and owned by no one else from then on (the
    #: look-back goes on with it); None for a track's cross.
    measured: Any = field(default=None, compare=False, repr=False)

    @property
    def frame_start(self) -> int:
        return self.strokes[0][0]

    @property
    def frame_end(self) -> int:
        return self.strokes[-1][1]
