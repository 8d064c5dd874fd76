"""Registers the camera simulator with vbc (hook ``vbc_simulators``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from vbc_mbc.timing import SenderTiming, TimingError, execute

from vbc_core.hookspecs import hookimpl
from vbc_core.interfaces import SimulatorSpec

from .errors import SimError
from .factors import cli_options
from .render import GroundTruth, as_trajectory, render


def render_session(session: Any, out: str | Path, progress: bool = False,
                   **options: Any) -> GroundTruth:
    """``render`` for the CLI: ``session`` is LVUs, a Trajectory or a waypoint CSV path.

    ``motion`` (a mapping of MotionParams fields) sets the encoder's parameters;
    ``speed_scale``, ``retime`` and ``retime_seed`` (default: ``seed``) how the sender times
    the encoded path (:class:`vbc_mbc.timing.SenderTiming`; the controller drawn goes into
    the ground truth's ``meta["sender_timing"]``); every other option is
    :func:`vbc_sim.render.render`'s (``progress``: a bar on a terminal).
    """
    motion = options.pop("motion", None)
    traj = as_trajectory(session, motion)
    scale, retime = options.pop("speed_scale", None), options.pop("retime", False)
    retime_seed = options.pop("retime_seed", None)
    if scale is None and not retime:
        return render(traj, out, progress=progress, **options)
    if traj is None or not traj.segments:
        raise SimError("speed_scale and retime need an encoded session (LVUs), not a path")
    try:
        timing = SenderTiming(speed_scale=1.0 if scale is None else scale, retime=bool(retime),
                              seed=options.get("seed", 0) if retime_seed is None
                              else retime_seed)
    except TimingError as exc:
        raise SimError(str(exc)) from exc
    traj, ctl = execute(traj, timing)
    meta = dict(options.pop("meta", None) or {})
    meta["sender_timing"] = {"speed_scale": timing.speed_scale, "retime": timing.retime,
                             "seed": timing.seed, **ctl.to_dict()}
    return render(traj, out, meta=meta, progress=progress, **options)


@hookimpl
def vbc_simulators() -> list[SimulatorSpec]:
    return [
        SimulatorSpec(
            name="camera",
            description="Logitech C270-like webcam (640x480, 60 deg HFOV) watching an arm: motion "
            "blur, sensor noise, dim light, MJPEG, moving distractors; other arm makes, rooms, "
            "walking people, camera angle, lens distortion, rolling shutter, auto exposure",
            modalities=["mbc"],
            render=render_session,
            cli_options=cli_options(),
        )
    ]
