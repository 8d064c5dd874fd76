"""vbc_sim: a camera simulator rendering what a webcam sees of a sender (``iter_frames``)."""

from .arm import ArmModel, EffectorDrawer, EffectorView, SenderModel
from .errors import SimError
from .led import led_drawer
from .render import GroundTruth, Scene, SimParams, ground_truth_path, iter_frames, render

__all__ = [
    "ArmModel", "EffectorDrawer", "EffectorView", "GroundTruth", "Scene", "SimError",
    "SenderModel", "SimParams", "ground_truth_path", "iter_frames", "led_drawer", "render",
]
