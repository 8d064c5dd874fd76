"""The human modality's geometry: the motion protocol at a person's scale.

A person cannot trace 5 cm arcs of a 10 cm circle repeatably, so the human modality keeps
the protocol's *angles* (one LVU = ``lvu_length / r_c`` = 0.5 rad of arc, the cross stroke
``alpha * r_c``) on a circle twice the robot's size. The decoder never needs the metric size:
the ToggleCommunications cross calibrates the centre and the scale in pixels.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from vbc_mbc.params import MotionParams

from .errors import HumanError

#: The ideal path a person is guided along (the simulator humanises it; speed is re-timed).
HUMAN_MOTION = MotionParams(r_c=0.20, lvu_length=0.10, speed=0.25, accel=1.5, dwell=0.2)


def human_motion(options: Mapping[str, Any] | None = None) -> MotionParams:
    """:data:`HUMAN_MOTION` with some :class:`MotionParams` fields changed."""
    try:
        return HUMAN_MOTION.replace(**dict(options or {}))
    except ValueError as exc:
        raise HumanError(f"bad human motion parameter: {exc}") from exc


def lvu_angle(params: MotionParams) -> float:
    """The angle one LVU sweeps about the circle's centre (rad)."""
    return params.lvu_length / params.r_c
