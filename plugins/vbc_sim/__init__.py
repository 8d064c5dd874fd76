"""vbc_sim: a camera simulator rendering what a webcam sees of a sender (``iter_frames``)."""

from .arm import ArmModel, EffectorDrawer, EffectorView, SenderModel
from .camera import Camera
from .errors import SimError
from .led import led_drawer
from .render import (
    GroundTruth,
    Scene,
    SimParams,
    frame_of,
    ground_truth_path,
    iter_frames,
    render,
)
from .senders import SenderSpec

__all__ = [
    "ArmModel", "Camera", "EffectorDrawer", "EffectorView", "GroundTruth", "Scene",
    "SimError", "SenderModel", "SenderSpec", "SimParams", "frame_of", "ground_truth_path",
    "iter_frames", "led_drawer", "render",
]

#: Modules other plugin packages may import besides this package's ``__all__`` (none: the
#: names above are the simulator's public surface; ``tests/core/test_import_rules.py``).
PUBLIC_MODULES: tuple[str, ...] = ()
