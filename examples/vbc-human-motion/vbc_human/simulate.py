"""The simulator's human sender: ``vbc_sim.render`` with a humanised path and a person's body.

Registered (``vbc_simulators``) as ``human-camera`` for the ``human`` modality, so
``vbc simulate MSG --modality human --out v.mp4`` renders a person tracing the session.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from vbc_mbc.encoder import Trajectory, encode, read_waypoints_csv
from vbc_sim import GroundTruth, Scene, SimParams, render

from .body import HumanBody
from .errors import HumanError
from .params import human_motion
from .profile import HumanProfile, humanise


def ideal_path(session: Any, motion: Mapping[str, Any] | None = None) -> Trajectory:
    """The ideal path of ``session``: LVUs (ints / Symbols), a Trajectory or a waypoint CSV."""
    if session is None:
        raise HumanError("nothing to simulate: give LVUs, a Trajectory or a waypoint CSV")
    if isinstance(session, Trajectory):
        return session
    if isinstance(session, (str, Path)):
        return read_waypoints_csv(session, human_motion(motion))
    if isinstance(session, Sequence):
        return encode(list(session), human_motion(motion))
    raise HumanError(f"cannot simulate a {type(session).__name__}; give LVUs or a Trajectory")


def human_path(session: Any, *, seed: int = 0, profile: HumanProfile | Mapping | None = None,
               motion: Mapping[str, Any] | None = None, humanised: bool = True) -> Trajectory:
    """The path a person traces for ``session``.

    An encoder path (with segments) is humanised; a waypoint CSV (a recorded path, no
    segments) or ``humanised=False`` is rendered as given.
    """
    traj = ideal_path(session, motion)
    if not humanised or not traj.segments:
        return traj
    if not isinstance(profile, HumanProfile):
        profile = HumanProfile.from_mapping(dict(profile or {}))
    return humanise(traj, profile, seed=seed)


def _sim_options(options: dict[str, Any]) -> dict[str, Any]:
    opts = dict(options)
    opts.setdefault("sender", HumanBody())
    return opts


def render_session(session: Any, out: str | Path, *, seed: int = 0,
                   profile: HumanProfile | Mapping | None = None,
                   motion: Mapping[str, Any] | None = None, humanised: bool = True,
                   **options: Any) -> GroundTruth:
    """Render a person tracing ``session`` to ``out`` (+ ground truth ``<stem>.json``).

    ``profile`` (a :class:`HumanProfile` or a mapping of its fields) sets how irregular the
    person is, ``motion`` the ideal path's :class:`MotionParams` fields; every other option is
    ``vbc_sim.render``'s (distance, lighting, fps, background, distractors, SimParams fields).
    The humanised path uses the same ``seed`` as the scene.
    """
    path = human_path(session, seed=seed, profile=profile, motion=motion, humanised=humanised)
    meta = dict(options.pop("meta", None) or {})
    meta.setdefault("sender", "human")
    return render(path, out, meta=meta, seed=seed, **_sim_options(options))


def human_scene(session: Any, *, seed: int = 0, profile: HumanProfile | Mapping | None = None,
                motion: Mapping[str, Any] | None = None, distance: float = 3.0,
                lighting: str = "nominal", fps: float = 30.0, background: str = "texture",
                distractors: int = 0, **params: Any) -> Scene:
    """A ``vbc_sim.Scene`` of a person tracing ``session``: ``.frames()``, ``.ground_truth()``.

    For tests and the benchmark (frames in memory, exact ground truth, no video file).
    """
    path = human_path(session, seed=seed, profile=profile, motion=motion)
    try:
        sim = SimParams.from_options(_sim_options(params))
    except ValueError as exc:
        raise HumanError(str(exc)) from exc
    return Scene(path, distance=distance, lighting=lighting, fps=fps, background=background,
                 distractors=distractors, seed=seed, params=sim)
