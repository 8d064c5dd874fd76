"""Registers the camera simulator with vbc (hook ``vbc_simulators``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from vbc_core.hookspecs import hookimpl
from vbc_core.interfaces import SimulatorSpec

from .render import GroundTruth, as_trajectory, render


def render_session(session: Any, out: str | Path, progress: bool = False,
                   **options: Any) -> GroundTruth:
    """``render`` for the CLI: ``session`` is LVUs, a Trajectory or a waypoint CSV path.

    ``motion`` (a mapping of MotionParams fields) sets the encoder's parameters; every other
    option is :func:`vbc_sim.render.render`'s (``progress``: a bar on a terminal).
    """
    motion = options.pop("motion", None)
    return render(as_trajectory(session, motion), out, progress=progress, **options)


@hookimpl
def vbc_simulators() -> list[SimulatorSpec]:
    return [
        SimulatorSpec(
            name="camera",
            description="Logitech C270-like webcam (640x480, 60 deg HFOV) watching an arm: motion "
            "blur, sensor noise, dim light, MJPEG, moving distractors",
            modalities=["mbc"],
            render=render_session,
        )
    ]
