"""More than one sender in a scene (``vbc simulate MSG --also MSG2``).

The first sender is the scene's own (``Scene.trajectory``, ``SimParams.window_px``); every
other one is an :class:`ExtraSender`: its own UR-like arm, its own window on the screen, its
own distance and the clip time at which its session starts. Where it is not given, each of
these is drawn from the scene's seed: the distance in the benchmarked 1-5 m, the start within
the first half of the first sender's session (so that the sessions overlap, as two robots in
one cell would), the window anywhere its circle fits in the frame and its body does not
overlap another sender's (:func:`place`).

Overlap is judged on the columns each sender's body occupies: the circle and tool
(``REACH_M`` each side of the window centre) plus the arm, which runs ``ARM_M`` towards its
base side. Bodies side by side in columns cannot hide or cross each other's windows whatever
their heights; each extra sender's base is on the side away from its nearest neighbour.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from vbc_mbc.encoder import Trajectory

from vbc_core.params import Range, check_table, spec

from .arm import ArmModel
from .errors import SimError
from .optics import plane_px

#: Half-width (m) of what a sender draws about its window centre: the circle (r_c 0.1 m),
#: the tool and gripper around the TCP on it (0.06 m), and a margin.
REACH_M = 0.2
#: How far (m) the arm runs from the window centre towards its base side (base at 0.34 m,
#: elbow at 0.40 m, plus the link's width).
ARM_M = 0.55
#: Columns (px) kept free between two senders' bodies.
GAP_PX = 8.0
#: The distances an extra sender's is drawn from when not given (m): the benchmarked ones.
DRAWN_DISTANCE = (1.0, 5.0)
#: Placements tried before giving up (each a seeded draw).
TRIES = 400

#: What may be set for each extra sender (``vbc simulate --also-distance/--also-start``);
#: None: drawn from the seed. Distance: the scene's range (``SCENE_OPTIONS``); start: the clip
#: time (s) its session begins, bounded like ``SimParams.lead_s`` plus an hour of session.
SENDER_OPTIONS: dict[str, Range] = {
    "distance": spec(None, 0.5, 10.0, kind=float, optional=True, unit="m"),
    "start_s": spec(None, 0.0, 3660.0, kind=float, optional=True, unit="s"),
}


@dataclass(frozen=True)
class SenderSpec:
    """What is asked of one extra sender; None fields are drawn from the scene's seed."""

    trajectory: Trajectory
    window_px: tuple[float, float] | None = None
    distance: float | None = None
    start_s: float | None = None
    #: Arm base side (1 lower right, -1 lower left); None: away from its nearest neighbour.
    side: int | None = None


@dataclass(frozen=True)
class ExtraSender:
    """One more sender, placed: its body, its path, where and when it is seen."""

    arm: ArmModel
    path: Trajectory
    window_px: tuple[float, float]
    distance: float
    px_per_m: float
    #: Clip time (s) at which its path starts (it holds its first pose before).
    start_s: float
    #: The view's map of its window plane (``WindowView.frontal_to_view(distance)``, nested
    #: tuples; None: the fronto-parallel view, where ``window_px`` is where it is seen).
    warp: tuple | None = None

    @property
    def offset(self) -> float:
        """Path time = clip time + offset."""
        return float(self.path.t[0]) - self.start_s

    def to_px(self, xy: np.ndarray) -> np.ndarray:
        """Its window-plane metres -> frame pixels (the camera's angle included)."""
        return plane_px(self.window_px, self.px_per_m, xy, self.warp)

    def clip_time(self, path_time: float) -> float:
        return path_time - self.offset

    @property
    def end_s(self) -> float:
        """Clip time at which its session ends."""
        return self.start_s + self.path.duration


def frame_of(t_clip: float, fps: float) -> int:
    """Index of the frame exposed around clip time ``t_clip`` (``vbc_sim.render.frame_of``)."""
    return int(round(t_clip * fps))


def _columns(u: float, ppm: float, side: int) -> tuple[float, float]:
    """The columns a sender's body occupies (px)."""
    near, arm = REACH_M * ppm, ARM_M * ppm
    return (u - near, u + arm) if side > 0 else (u - arm, u + near)


def _fits(cols: tuple[float, float], taken: Sequence[tuple[float, float]]) -> bool:
    return all(cols[1] + GAP_PX <= a or cols[0] >= b + GAP_PX for a, b in taken)


def as_spec(item: Any) -> SenderSpec:
    """A :class:`SenderSpec` from itself or a bare trajectory."""
    if isinstance(item, SenderSpec):
        return item
    if isinstance(item, Trajectory):
        return SenderSpec(item)
    raise SimError(f"an extra sender must be a SenderSpec or a Trajectory, got "
                   f"{type(item).__name__}")


def place(
    specs: Sequence[SenderSpec], *, seed: int, width: int, height: int, fx: float,
    first: tuple[tuple[float, float], float, int], first_span: tuple[float, float],
    window_jitter: float,
) -> list[ExtraSender]:
    """Place every extra sender (deterministic for ``seed``).

    ``first``: the first sender's window centre (px), px per metre and base side;
    ``first_span``: the clip times its session starts and ends. A sender that cannot be
    placed (no free columns at its distance) is a :class:`SimError` naming it.
    """
    (u0, _v0), ppm0, side0 = first
    taken = [_columns(u0, ppm0, side0)]
    placed_u = [u0]
    out: list[ExtraSender] = []
    for k, sp in enumerate(specs, start=1):
        opts = check_table(SENDER_OPTIONS, {"distance": sp.distance, "start_s": sp.start_s},
                           SimError, f"sender {k + 1} option")
        if sp.side not in (None, 1, -1):
            raise SimError(f"sender {k + 1}: side must be 1 or -1, got {sp.side!r}", "side")
        rng = np.random.default_rng([seed, 0x5E4D, k])
        got = None
        for _ in range(TRIES):
            dist = opts["distance"] or float(rng.uniform(*DRAWN_DISTANCE))
            ppm = fx / dist
            half = REACH_M * ppm
            if sp.window_px is not None:
                u, v = (float(x) for x in sp.window_px)
            else:
                if width - 2 * half <= 0:
                    continue
                u = float(rng.uniform(half, width - half))
                jv = float(rng.uniform(-window_jitter, window_jitter))
                v = float(np.clip(height / 2 + jv * height, half, max(half, height - half)))
            nearest = min(placed_u, key=lambda x: abs(x - u))
            side = sp.side or (1 if u >= nearest else -1)
            cols = _columns(u, ppm, side)
            if sp.window_px is not None or _fits(cols, taken):
                got = (u, v, dist, ppm, side, cols)
                break
        if got is None:
            what = (f"at {opts['distance']:g} m" if opts["distance"] is not None
                    else "at any distance in 1-5 m")
            raise SimError(f"no room for sender {k + 1} {what} beside the others in a "
                           f"{width} px wide view: give its window or a larger distance",
                           "window_px")
        u, v, dist, ppm, side, cols = got
        taken.append(cols)
        placed_u.append(u)
        t_start, t_end = first_span
        start = (opts["start_s"] if opts["start_s"] is not None
                 else float(rng.uniform(t_start * 0.5, t_start + 0.5 * (t_end - t_start))))
        out.append(ExtraSender(ArmModel(side=side), sp.trajectory, (u, v), dist, ppm, start))
    return out


def session_truth(path: Trajectory, clip_time: Callable[[float], float], fps: float,
                  px_per_m: float) -> dict[str, Any]:
    """One sender's session as the ground truth lists it: its LVUs, its protocol sizes in
    px, and its segments, symbols (``shifts``) and crosses (``toggles``) in clip times and
    frames."""
    out: dict[str, Any] = {"lvus": list(path.lvus), "r_c_px": None, "d_px": None,
                           "lvu_px": None, "segments": [], "shifts": [], "toggles": []}
    if path.params is not None:
        mp = path.params
        out.update(r_c_px=mp.r_c * px_per_m, d_px=mp.d * px_per_m,
                   lvu_px=mp.lvu_length * px_per_m)
    for seg in path.segments:
        a, b = clip_time(seg.t0), clip_time(seg.t1)
        rec = seg.to_dict()
        rec.update(t_start=a, t_end=b, frame_start=frame_of(a, fps), frame_end=frame_of(b, fps))
        out["segments"].append(rec)
        if seg.kind == "symbol":
            out["shifts"].append({k: rec[k] for k in ("symbol", "lvu", "direction", "t_start",
                                                      "t_end", "frame_start", "frame_end")})
    for kind, name in (("tc_open", "open"), ("tc_close", "close")):
        parts = [s for s in out["segments"] if s["kind"] == kind]
        if parts:
            out["toggles"].append({
                "kind": name, "t_start": parts[0]["t_start"], "t_end": parts[-1]["t_end"],
                "frame_start": parts[0]["frame_start"], "frame_end": parts[-1]["frame_end"]})
    return out


def extra_truth(x: ExtraSender, fps: float) -> dict[str, Any]:
    """An extra sender's ground-truth entry (``GroundTruth.senders``); ``window_px`` is where
    its window centre is seen (the camera's angle included, before the lens)."""
    seen = x.to_px(np.zeros(2))
    return {"window_px": [float(seen[0]), float(seen[1])], "distance": x.distance,
            "px_per_m": x.px_per_m, "side": x.arm.side, "start_s": x.start_s,
            "end_s": x.end_s, **session_truth(x.path, x.clip_time, fps, x.px_per_m)}


def clip_end(extras: Sequence[ExtraSender], tail_s: float) -> float:
    """The clip time every extra sender's session has ended and been held ``tail_s``."""
    return max((x.end_s + tail_s for x in extras), default=0.0)
