"""The scene factors real recordings show beyond the simulator's first model, as options.

Each field of :class:`SceneFactors` (a base of :class:`vbc_sim.render.SimParams`) is one factor
a decoder meets on a real cell and did not meet in the narrow simulator: the sender's make,
the room behind it, people walking with a gait, the camera's angle to the window, its lens,
its rolling shutter and its auto exposure. Every default is the narrow model's (so a clip
made without them is the clip it always was); the benchmark draws them per clip
(``vbc_bench.mbc.draw_scene``). The helpers here are what :class:`~vbc_sim.render.Scene`
calls to build them once per clip.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from vbc_core.params import param

from .arm import ArmModel, SenderModel
from .arms3d import ARM_KINDS, ShadedArm
from .distractors import Crossing
from .people import WalkingPerson, articulate

#: ``arm`` / ``robot_arms`` choices: the flat UR-like drawing, a shaded make, or one drawn
#: from the seed among the shaded makes.
ARM_CHOICES = ("flat", *ARM_KINDS, "random")


@dataclass(frozen=True)
class SceneFactors:
    """Options of the widened scene distribution (docs/simulator.md#scene-factors)."""

    #: The sender's body: "flat" (the first model's drawing), a shaded 3-D make ("ur" grey
    #: with blue caps, "industrial" orange box links, "cobot" slim white), or "random" (one of
    #: the makes, from the seed): real senders are other arms than the one drawing.
    arm: str = param("flat", choices=ARM_CHOICES)
    #: The body of the other arms in view (``robots``), the same choices; "random" draws
    #: each one's make: a cell mixes makes.
    robot_arms: str = param("flat", choices=ARM_CHOICES)
    #: Passers-by: "simple" stick swing, or "articulated" (a walking gait with knees and
    #: elbows, body bob, textured clothes): real people's limbs move unlike their body.
    people: str = param("simple", choices=("simple", "articulated"))
    #: Fraction of the passers-by behind the sender that walk right behind it (0.15-0.5 m
    #: behind its window plane, across its window row), where their motion and the arm's mix.
    distractor_near_fraction: float = param(0.0, 0.0, 1.0)
    #: Camera azimuth / elevation to the window plane's normal (deg): a receiver is rarely
    #: square to the sender. Beyond 60 deg the cross's strokes along the tilt are under half
    #: their size; elevation and roll are bounded tighter (a camera on a bench or a robot).
    azimuth_deg: float = param(0.0, -60.0, 60.0, unit="deg")
    elevation_deg: float = param(0.0, -45.0, 45.0, unit="deg")
    #: Camera roll about the window centre (deg): a camera not quite level.
    roll_deg: float = param(0.0, -15.0, 15.0, unit="deg")
    #: Radial lens distortion (Brown's k1, k2 on coordinates in focal lengths): a webcam's
    #: cheap lens bends straight strokes (webcams: |k1| < 0.2). Beyond these bounds the model
    #: folds over inside a 60 deg frame; within them a combination that still folds before
    #: the frame's corners (strong barrel, a wide ``hfov_deg``) is refused when the scene
    #: is made.
    lens_k1: float = param(0.0, -0.3, 0.3)
    lens_k2: float = param(0.0, -0.1, 0.1)
    #: Rolling shutter: time to read the frame's rows out, top to bottom (s; 0 = global
    #: shutter). A CMOS webcam takes most of a frame interval, so moving things shear.
    rolling_shutter_s: float = param(0.0, 0.0, 0.1, unit="s")
    #: Auto exposure: how much of a change of the scene's mean level the camera compensates
    #: (0 = fixed exposure, 1 = all), with a 0.6 s lag: a bright shirt entering darkens the rest.
    auto_exposure: float = param(0.0, 0.0, 1.0)
    #: Relative amplitude of the exposure's slow wander (periods 7-23 s): webcams hunt.
    exposure_drift: float = param(0.0, 0.0, 0.5)


def make_sender(p: Any, seed: int) -> SenderModel:
    """The sender's body for options ``p`` (a ``SimParams``)."""
    kind = _kind(p.arm, np.random.default_rng([seed, 0xA53]))
    if kind == "flat":
        return ArmModel(side=p.arm_side, elbow_follow=p.elbow_follow)
    return ShadedArm(kind, side=p.arm_side, elbow_follow=p.elbow_follow)


def _kind(choice: str, rng: np.random.Generator) -> str:
    return ARM_KINDS[int(rng.integers(len(ARM_KINDS)))] if choice == "random" else choice


def dress_robots(robots: list[Any], choice: str, seed: int) -> list[Any]:
    """The other arms with the bodies ``choice`` gives (same paths and places)."""
    if choice == "flat":
        return robots
    out = []
    for k, r in enumerate(robots):
        kind = _kind(choice, np.random.default_rng([seed, 0xA54, k]))
        if kind != "flat":
            r = dataclasses.replace(r, arm=ShadedArm(kind, side=r.arm.side,
                                                     elbow_follow=r.arm.elbow_follow))
        out.append(r)
    return out


def dress_people(crossings: list[Crossing], people: str, seed: int) -> list[Crossing]:
    """The crossings with their people drawn as ``people`` says."""
    return articulate(crossings, seed) if people == "articulated" else crossings


def body_kind(body: Any) -> str:
    """The name of a body for the ground truth: a make, "flat", or a custom class name."""
    if isinstance(body, ShadedArm):
        return body.kind
    if type(body) is ArmModel:
        return "flat"
    return type(body).__name__


def person_style(c: Crossing) -> dict[str, Any]:
    """What the ground truth records of a crossing beyond its timing."""
    if isinstance(c, WalkingPerson):
        return {"style": "articulated", "shirt": c.shirt, "depth_m": c.depth_m}
    return {"style": "simple", "depth_m": c.depth_m}


def row_weights(times: np.ndarray, rows: np.ndarray, t: float, height: int, exposure: float,
                readout: float) -> np.ndarray:
    """How much each drawing (at ``times``) counts in each image row under a rolling shutter.

    Row ``r`` integrates light over ``exposure`` around its read-out time; a drawing stands
    for the slice of time halfway to its neighbours. Weights are the overlaps, per row
    normalised; a row whose window holds no slice takes the nearest drawing. Shape
    ``(len(rows), len(times))``.
    """
    times = np.asarray(times, np.float64)
    tr = t + readout * (np.asarray(rows, np.float64) / height - 0.5)
    mids = 0.5 * (times[1:] + times[:-1])
    lo = np.concatenate([[-np.inf], mids])
    hi = np.concatenate([mids, [np.inf]])
    a = np.maximum(tr[:, None] - exposure / 2, lo[None, :])
    b = np.minimum(tr[:, None] + exposure / 2, hi[None, :])
    w = np.clip(b - a, 0.0, None)
    s = w.sum(axis=1, keepdims=True)
    nearest = np.abs(tr[:, None] - times[None, :]).argmin(axis=1)
    empty = s[:, 0] <= 0
    w[empty] = 0.0
    w[empty, nearest[empty]] = 1.0
    s[empty] = 1.0
    return (w / s).astype(np.float32)


#: ``vbc simulate`` flag of each factor whose field name is not the flag (units dropped).
_FLAGS = {"azimuth_deg": "--azimuth", "elevation_deg": "--elevation", "roll_deg": "--roll",
          "rolling_shutter_s": "--rolling-shutter", "distractor_near_fraction": "--near-behind"}


def cli_options() -> tuple[Any, ...]:
    """One ``vbc simulate`` option per factor (and ``--robots``), with its range in the help."""
    from vbc_core.interfaces import CliOption
    from vbc_core.params import RANGE

    fields = [f for f in dataclasses.fields(SceneFactors)]
    out = []
    for f in fields:
        rng = f.metadata[RANGE]
        doc = _FIELD_HELP[f.name]
        out.append(CliOption(_FLAGS.get(f.name, "--" + f.name.replace("_", "-")),
                             f"{doc}: {rng.describe()}", ("simulate",), dest=f.name,
                             type=rng.kind, metavar=rng.unit.upper() or "X"))
    out.append(CliOption("--robots", "other robot arms doing pick-and-place behind the sender",
                         ("simulate",), dest="robots", type=int, metavar="N"))
    return tuple(out)


_FIELD_HELP = {
    "arm": "the sender's body", "robot_arms": "the other arms' bodies (--robots)",
    "people": "how passers-by are drawn",
    "distractor_near_fraction": "fraction of passers-by walking right behind the sender",
    "azimuth_deg": "camera azimuth to the window plane", "elevation_deg": "camera elevation",
    "roll_deg": "camera roll", "lens_k1": "radial lens distortion k1",
    "lens_k2": "radial lens distortion k2", "rolling_shutter_s": "row read-out time, s",
    "auto_exposure": "auto exposure strength", "exposure_drift": "exposure wander amplitude",
}
