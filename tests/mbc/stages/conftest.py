"""Rendered clips for the staged decoder's tests, rendered once per test session.

Small frames (320x240) and short sessions keep each test file to seconds; the ground truth
(``vbc_sim.GroundTruth``) knows the tool's path, the window and every segment's frames.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import pytest
from vbc_mbc.encoder import encode
from vbc_mbc.params import MotionParams
from vbc_sim import Scene, SimParams
from vbc_sim.render import GroundTruth


@dataclass
class Clip:
    frames: list[tuple[int, float, np.ndarray]]  # colour frames, as a camera gives them
    grey: list[tuple[int, float, np.ndarray]]
    truth: GroundTruth

    @property
    def tcp(self) -> np.ndarray:
        return np.asarray(self.truth.tcp_px, np.float64)

    def segments(self, kind: str) -> list[dict]:
        return [s for s in self.truth.segments if s["kind"] == kind]


def render(lvus: list[int] | None, distance: float = 1.5, seed: int = 2, lighting: str = "nominal",
           distractors: int = 0, duration: float | None = None) -> Clip:
    params = SimParams(width=320, height=240, lead_s=0.5, tail_s=0.5,
                       **({"duration_s": duration} if duration else {}))
    traj = encode(lvus, MotionParams()) if lvus is not None else None
    scene = Scene(traj, distance=distance, lighting=lighting, seed=seed, distractors=distractors,
                  params=params)
    frames = list(scene.frames())
    grey = [(i, t, cv2.cvtColor(f, cv2.COLOR_BGR2GRAY)) for i, t, f in frames]
    return Clip(frames, grey, scene.ground_truth())


@pytest.fixture(scope="session")
def session_clip() -> Clip:
    """One session of two symbols (2, 1) at 1.5 m, nominal light, nothing else moving."""
    return render([2, 1])


@pytest.fixture(scope="session")
def crowd_clip() -> Clip:
    """Ten seconds of people walking through an empty view (no sender)."""
    return render(None, distractors=4, seed=5, duration=10.0)
