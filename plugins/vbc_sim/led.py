"""An LED on the sender's end effector, drawn through the simulator's effector hook.

Joins the light modality's own LED model (``vbc_lbc.render.draw_led``: saturated core,
coloured bloom) and schedule (``LedSchedule.on_fraction``: what an exposure integrates) to the
camera simulator: pass ``effector_drawers=[led_drawer(schedule)]`` to ``iter_frames``/``render``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .arm import EffectorDrawer, EffectorView
from .errors import SimError


def led_drawer(
    schedule: Any, *, offset_m: tuple[float, float] = (0.0, 0.0), radius_m: float = 0.004,
    color: tuple[int, int, int] = (30, 30, 255), bloom: float = 1.5, gain: float = 1.0,
    time_offset: float = 0.0,
) -> EffectorDrawer:
    """A drawer lighting an LED at ``offset_m`` from the TCP as ``schedule`` says.

    ``schedule`` needs ``on_fraction(t0, t1)`` (a ``vbc_lbc`` LedSchedule); its time is the
    trajectory's time plus ``time_offset``. The LED's radius scales with the distance but
    never drops below 0.7 px (a point source still lights a pixel).
    """
    if not hasattr(schedule, "on_fraction"):
        raise SimError("an LED schedule needs on_fraction(t0, t1) (a vbc_lbc LedSchedule)")
    if radius_m <= 0 or gain < 0:
        raise SimError("LED radius_m must be > 0 and gain >= 0")
    from vbc_lbc.render import draw_led

    def draw(canvas: np.ndarray, view: EffectorView) -> None:
        t = view.t + time_offset
        level = float(np.asarray(schedule.on_fraction(t - view.dt / 2, t + view.dt / 2))
                      .reshape(-1)[0]) if view.dt > 0 else float(
                          np.asarray(schedule.on_fraction(t, t)).reshape(-1)[0])
        if level <= 0:
            return
        u = view.u + offset_m[0] * view.px_per_m
        v = view.v - offset_m[1] * view.px_per_m
        draw_led(canvas, (u, v), level, color=color, radius=max(0.7, radius_m * view.px_per_m),
                 bloom=bloom, gain=gain)

    draw.__name__ = "led_drawer"
    return draw
