"""Registers the camera simulator with vbc (hook ``vbc_simulators``)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

from vbc_mbc.timing import SenderTiming, TimingError, execute

from vbc_core.hookspecs import hookimpl
from vbc_core.interfaces import SimulatorSpec

from .errors import SimError
from .factors import cli_options
from .render import GroundTruth, _window_px, as_trajectory, render
from .senders import SenderSpec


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
    also = _also(options, motion)
    scale, retime = options.pop("speed_scale", None), options.pop("retime", False)
    retime_seed = options.pop("retime_seed", None)
    if scale is None and not retime:
        return render(traj, out, progress=progress, also=also, **options)
    if traj is None or not traj.segments:
        raise SimError("speed_scale and retime need an encoded session (LVUs), not a path")
    try:
        timing = SenderTiming(speed_scale=1.0 if scale is None else scale, retime=bool(retime),
                              seed=options.get("seed", 0) if retime_seed is None
                              else retime_seed)
    except TimingError as exc:
        raise SimError(str(exc)) from exc
    traj, ctl = execute(traj, timing)
    # every other sender moves at the same speed, re-timed by a controller of its own
    also = [replace(a, trajectory=execute(a.trajectory, replace(
        timing, seed=timing.seed + k))[0]) for k, a in enumerate(also, start=1)]
    meta = dict(options.pop("meta", None) or {})
    meta["sender_timing"] = {"speed_scale": timing.speed_scale, "retime": timing.retime,
                             "seed": timing.seed, **ctl.to_dict()}
    return render(traj, out, meta=meta, progress=progress, also=also, **options)


def _also(options: dict[str, Any], motion: dict[str, Any] | None) -> list[SenderSpec]:
    """The other senders of ``options`` (popped): ``also``, a list of sessions (LVUs, a
    Trajectory or a waypoint CSV each), and per sender in the same order ``also_distance``
    (m), ``also_start`` (the clip time its session starts, s) and ``also_window`` ((x, y)
    px); a missing or None entry is drawn from the seed (``vbc_sim.senders``)."""
    sessions = options.pop("also", None) or []
    per = {k: list(options.pop(f"also_{k}", None) or []) for k in ("distance", "start", "window")}
    for key, values in per.items():
        if len(values) > len(sessions):
            raise SimError(f"{len(values)} also_{key} value(s) for {len(sessions)} other "
                           "sender(s)", f"also_{key}")
    out = []
    for k, session in enumerate(sessions):
        traj = as_trajectory(session, motion)
        if traj is None:
            raise SimError("an other sender (also) needs a session")

        def nth(key: str, k: int = k) -> Any:
            return per[key][k] if k < len(per[key]) else None

        window = nth("window")
        out.append(SenderSpec(traj, window_px=None if window is None else _window_px(window),
                              distance=nth("distance"), start_s=nth("start")))
    return out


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
