"""Other robot arms in the view: the most sender-like distractors a receiver faces.

An industrial cell has other arms doing pick-and-place: straight strokes with an
acceleration-limited speed profile, a stop and a pause at every corner, often along the
axes. That is exactly what an MBC cross is made of, so a decoder that validates a
ToggleCommunications by its direction sequence alone will be fooled by them. Each distractor
robot is the same UR-like arm as the sender, behind it, at a random place in the view,
following a random rest-to-rest polyline (half its moves axis-aligned) for the whole clip.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from vbc_mbc.encoder import Trajectory, polyline
from vbc_mbc.params import MotionParams

from .arm import ArmModel
from .optics import plane_px


@dataclass(frozen=True)
class RobotDistractor:
    """One other arm: its body, its TCP path (clip time) and where its workspace is seen."""

    arm: ArmModel
    path: Trajectory
    window_px: tuple[float, float]
    px_per_m: float
    depth: float
    #: The view's map of its workspace plane (``WindowView.frontal_to_view(depth)``, nested
    #: tuples; None: the fronto-parallel view, where ``window_px`` is where it is seen).
    warp: tuple | None = None

    def to_px(self, xy: np.ndarray) -> np.ndarray:
        """Its workspace metres -> frame pixels (the camera's angle included)."""
        return plane_px(self.window_px, self.px_per_m, xy, self.warp)


def _random_path(rng: np.random.Generator, duration: float) -> Trajectory:
    """Pick-and-place: random rest-to-rest moves in a 40 x 30 cm box, random pauses."""
    params = MotionParams(speed=float(rng.uniform(0.08, 0.25)), accel=float(rng.uniform(0.6, 1.5)),
                          dwell=0.0, sample_rate=100.0)
    pts = [(0.0, 0.0)]
    dwells: list[float] = []
    t = -float(rng.uniform(0.0, 2.0))  # the robot was already working when the clip starts
    while t < duration + 1.0:
        x, y = pts[-1]
        if rng.random() < 0.5:  # axis-aligned stroke
            if rng.random() < 0.5:
                nxt = (float(rng.uniform(-0.2, 0.2)), y)
            else:
                nxt = (x, float(rng.uniform(-0.15, 0.15)))
        else:
            nxt = (float(rng.uniform(-0.2, 0.2)), float(rng.uniform(-0.15, 0.15)))
        length = math.dist(pts[-1], nxt)
        if length < 0.01:
            continue
        pts.append(nxt)
        dwells.append(float(rng.uniform(0.05, 0.8)))
        t += length / params.speed + params.speed / params.accel + dwells[-1]
    path = polyline(pts, params, dwells)
    shift = -float(rng.uniform(0.0, 2.0))
    return Trajectory(t=path.t + shift, xy=path.xy, segments=[], params=params)


def robot_schedule(
    n: int, duration: float, *, seed: int, fx: float, width: int, height: int,
    sender_distance: float, sender_window_px: tuple[float, float] | None,
) -> list[RobotDistractor]:
    """``n`` distractor robots for a clip of ``duration`` s, deterministic for a seed."""
    out: list[RobotDistractor] = []
    for k in range(n):
        rng = np.random.default_rng([seed, 0x40B07, k])
        depth = sender_distance + float(rng.uniform(0.3, 2.0))
        u = float(rng.uniform(0.12, 0.88)) * width
        if sender_window_px is not None and abs(u - sender_window_px[0]) < 0.25 * width:
            # keep its workspace beside the sender's window, on the side with more room
            su = sender_window_px[0]
            u = su + 0.3 * width if su < width / 2 else su - 0.3 * width
        v = float(rng.uniform(0.3, 0.7)) * height
        arm = ArmModel(side=1 if rng.random() < 0.5 else -1,
                       elbow_follow=float(rng.uniform(0.2, 0.5)))
        out.append(RobotDistractor(arm, _random_path(rng, duration), (u, v), fx / depth, depth))
    return out
