"""Camera clips of an LED sender (``lbc``) and of an arm carrying a blinking LED (``hybrid``).

Built on the camera simulator's public API: ``vbc_sim.Scene`` renders the arm, and
``vbc_sim.led_drawer`` draws the LED on the end effector at every sub-frame instant (saturated
core, coloured bloom, integrated over the exposure), so the flicker is in the frames exactly as
a webcam would record it, motion blur, lens blur, mosaic, noise and JPEG included. For ``lbc``
alone the arm holds still at the window centre (a static end effector) while the LED plays.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from vbc_lbc.encoder import LedSchedule
from vbc_lbc.encoder import encode as encode_led
from vbc_sim import GroundTruth, Scene, SimParams, led_drawer, render
from vbc_sim.camera import Camera
from vbc_sim.render import frame_of

from .encoder import HybridSession, static_trajectory

#: LED defaults: a 5 mm red indicator LED on the wrist link, 4 cm right of and 4.5 cm above the
#: TCP: the flange around the TCP has white bolt heads that saturate and, lit red by the LED's
#: bloom, would look like a second light beside it.
#: ``led_halo_px`` is the least glare radius (Gaussian sigma, px) of the coloured bloom: a lens
#: spreads a bright point source over a few pixels however far away it is, so a distant LED
#: still shows its colour around the blown-out core.
LED_DEFAULTS: dict[str, Any] = {"led_offset_m": (0.04, 0.045), "led_radius_m": 0.005,
                                "led_gain": 1.0, "led_bloom": 1.5, "led_halo_px": 2.0}


class HybridSimError(ValueError):
    """Something the hybrid simulator cannot render (wrong session type, bad LED option)."""


@dataclass(frozen=True)
class Prepared:
    """What one clip is made of: the arm path, the LED schedule and the simulator options."""

    trajectory: Any
    schedule: LedSchedule
    options: dict[str, Any]
    lbc_truth: dict[str, Any]


def _prepare(session: Any, lbc_lvus: Any = None, **options: Any) -> Prepared:
    led = {k: options.pop(k, v) for k, v in LED_DEFAULTS.items()}
    if isinstance(session, HybridSession):
        traj, sched = session.trajectory, session.schedule
        if lbc_lvus is not None:
            sched = encode_led([int(getattr(k, "lvu", k)) for k in lbc_lvus], sched.params)
    elif isinstance(session, LedSchedule):
        if lbc_lvus is not None:
            raise HybridSimError("lbc_lvus needs a hybrid session (the LED alone has one)")
        sched = session
        traj = static_trajectory(float(sched.duration))
    else:
        raise HybridSimError(f"cannot simulate a {type(session).__name__}: give a "
                             "HybridSession (hybrid) or an LedSchedule (lbc)")
    if float(led["led_radius_m"]) <= 0 or float(led["led_gain"]) < 0:
        raise HybridSimError("led_radius_m must be > 0 and led_gain >= 0")
    p = sched.params
    sim = SimParams.from_options({k: v for k, v in options.items()
                                  if k in SimParams.__dataclass_fields__})
    px_per_m = Camera(sim.width, sim.height, sim.hfov_deg).px_per_m(
        float(options.get("distance", 3.0)))
    radius_px = max(0.7, float(led["led_radius_m"]) * px_per_m)
    bloom = max(float(led["led_bloom"]), float(led["led_halo_px"]) / radius_px)
    color = p.bgr if p is not None else (30, 30, 255)
    drawer = led_drawer(sched, offset_m=tuple(led["led_offset_m"]),
                        radius_m=float(led["led_radius_m"]), color=color,
                        bloom=bloom, gain=float(led["led_gain"]),
                        time_offset=-float(traj.t[0]))
    tail = float(options.get("tail_s", SimParams.tail_s))
    overrun = float(sched.duration) - traj.duration  # the LED may outlast the arm
    options["tail_s"] = max(tail, overrun + 0.5)
    drawers = tuple(options.pop("effector_drawers", ())) + (drawer,)
    options["effector_drawers"] = drawers
    options["effector_margin_px"] = max(float(options.get("effector_margin_px", 0.0)), 14.0)
    lead = float(options.get("lead_s", SimParams.lead_s))
    fps = float(options.get("fps", 30.0))
    edges = [(lead + float(t), int(v)) for t, v in sched.rows()]
    truth = {"lvus": list(sched.lvus), "schedule": sched.summary(),
             "led": {k: list(v) if isinstance(v, tuple) else v for k, v in led.items()},
             "first_pulse_frame": next((frame_of(t, fps) for t, v in edges if v), None),
             "last_edge_frame": frame_of(edges[-1][0], fps)}
    return Prepared(traj, sched, options, truth)


def hybrid_scene(session: Any, lbc_lvus: Any = None, **options: Any) -> tuple[Scene, Prepared]:
    """The simulator scene of a hybrid / LED session.

    ``options``: ``vbc_sim.iter_frames``' and :data:`LED_DEFAULTS`' keys.
    """
    prep = _prepare(session, lbc_lvus, **options)
    opts = dict(prep.options)
    scene_args = {k: opts.pop(k) for k in ("distance", "lighting", "fps", "background",
                                            "distractors", "seed") if k in opts}
    scene = Scene(prep.trajectory, params=SimParams.from_options(opts), **scene_args)
    return scene, prep


def iter_hybrid_frames(session: Any, lbc_lvus: Any = None,
                       **options: Any) -> Iterator[tuple[int, float, np.ndarray]]:
    """Frames ``(index, t, bgr)`` of a hybrid session or an LED schedule.

    Options as :func:`render_session`'s.
    """
    scene, _ = hybrid_scene(session, lbc_lvus, **options)
    return scene.frames()


def render_session(session: Any, out: str | Path, meta: dict[str, Any] | None = None,
                   lbc_lvus: Any = None, progress: bool = False, **options: Any) -> GroundTruth:
    """Write the clip and its ground truth (``vbc_sim`` format plus ``meta["lbc"]``).

    ``session`` is the ``hybrid`` encoder's :class:`HybridSession` or the ``lbc`` encoder's
    ``LedSchedule``; ``lbc_lvus`` puts another session on the LED (hybrid only); options are
    ``vbc_sim.render``'s plus ``led_offset_m``, ``led_radius_m``, ``led_gain``, ``led_bloom``.
    """
    prep = _prepare(session, lbc_lvus, **options)
    meta = dict(meta or {})
    meta["lbc"] = prep.lbc_truth
    if isinstance(session, LedSchedule):
        meta["mbc"] = None  # the arm holds still: nothing on the motion channel
    gt = render(prep.trajectory, out, meta=meta, progress=progress, **prep.options)
    return gt
