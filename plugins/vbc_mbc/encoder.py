"""MBC encoder: an LVU stream -> the timed TCP path an arm follows in the window plane.

The path is the protocol's (docs/protocol-mbc-encoder.md): opening cross, radial lead-in,
alternating CCW/CW arcs of ``k * lvu_length``, straight lead-out to the cross's top tip,
closing cross. Every straight stroke and every arc is driven with an acceleration-limited
trapezoidal speed profile that starts and ends at rest, followed by a dwell, because that is
what a real arm controller does at a corner or reversal (and what the decoder must survive).

Output is a :class:`Trajectory`: uniformly sampled ``t``/``xy`` arrays plus the list of
:class:`Segment` that produced them (ground truth for the simulator and the tests).
"""

from __future__ import annotations

import csv
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .params import MotionParams

log = logging.getLogger(__name__)

#: Segment kinds, in the order a session uses them ("move": a :func:`polyline` stroke).
SEGMENT_KINDS = ("tc_open", "lead_in", "symbol", "lead_out", "tc_close", "dwell", "move")

#: The cross's 7 strokes as unit-free tip sequences (multiplied by d): top -> centre -> left ->
#: centre -> bottom -> centre -> right -> centre.
_CROSS_POINTS = ((0, 1), (0, 0), (-1, 0), (0, 0), (0, -1), (0, 0), (1, 0), (0, 0))

CSV_HEADER = ("t", "x", "y")


class EncodeError(ValueError):
    """The LVU stream cannot be encoded (e.g. a symbol that is not a whole number >= 1)."""


class WaypointsError(ValueError):
    """A waypoint CSV is malformed (wrong header, non-numeric or non-monotonic time)."""


@dataclass(frozen=True)
class Segment:
    """One piece of the path: a straight stroke, an arc or a dwell, over ``[t0, t1]``."""

    kind: str
    t0: float
    t1: float
    start: tuple[float, float]
    end: tuple[float, float]
    #: Path length (m); 0 for a dwell.
    length: float = 0.0
    #: LVU count of a symbol arc, else None.
    lvu: int | None = None
    #: Index of the symbol in the session (arcs, and the dwell after an arc), else None.
    symbol: int | None = None
    #: "ccw" / "cw" for arcs, None otherwise.
    direction: str | None = None
    #: Stroke index 0..6 within a cross, else None.
    stroke: int | None = None

    @property
    def duration(self) -> float:
        """Length of the segment in time (s)."""
        return self.t1 - self.t0

    def to_dict(self) -> dict[str, Any]:
        """A JSON-friendly dict (drops None fields)."""
        out: dict[str, Any] = {
            "kind": self.kind,
            "t0": self.t0,
            "t1": self.t1,
            "start": list(self.start),
            "end": list(self.end),
            "length": self.length,
        }
        for name in ("lvu", "symbol", "direction", "stroke"):
            value = getattr(self, name)
            if value is not None:
                out[name] = value
        return out


@dataclass
class Trajectory:
    """A sampled TCP path in the window plane (metres, seconds).

    Any ``t``/``xy`` path works (encoder output, a CSV, an arm's executed path); ``segments``
    and ``params`` are present when the encoder made it.
    """

    t: np.ndarray
    xy: np.ndarray
    segments: list[Segment] = field(default_factory=list)
    params: MotionParams | None = None
    lvus: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        self.t = np.ascontiguousarray(self.t, dtype=np.float64)
        self.xy = np.ascontiguousarray(self.xy, dtype=np.float64)
        if self.t.ndim != 1 or self.xy.shape != (self.t.size, 2):
            raise WaypointsError(
                f"a trajectory needs t of shape (N,) and xy of shape (N, 2), got "
                f"{self.t.shape} and {self.xy.shape}"
            )
        if self.t.size == 0:
            raise WaypointsError("a trajectory needs at least one sample")
        if self.t.size > 1 and not np.all(np.diff(self.t) > 0):
            raise WaypointsError("trajectory time must be strictly increasing")

    @property
    def duration(self) -> float:
        """Time from the first to the last sample (s)."""
        return float(self.t[-1] - self.t[0])

    def position(self, times: np.ndarray | float) -> np.ndarray:
        """TCP position at arbitrary ``times`` (linear interpolation; held beyond the ends)."""
        times = np.asarray(times, dtype=np.float64)
        x = np.interp(times, self.t, self.xy[:, 0])
        y = np.interp(times, self.t, self.xy[:, 1])
        return np.stack([x, y], axis=-1)

    def symbol_segments(self) -> list[Segment]:
        """The arcs, one per symbol, in order."""
        return [s for s in self.segments if s.kind == "symbol"]

    def write_csv(self, path: str | Path) -> Path:
        """Write the waypoints as CSV with the header exactly ``t,x,y``."""
        path = Path(path)
        data = np.column_stack([self.t, self.xy])
        with path.open("w", newline="") as fh:
            fh.write(",".join(CSV_HEADER) + "\n")
            np.savetxt(fh, data, fmt="%.6f", delimiter=",")
        return path

    def summary(self) -> dict[str, Any]:
        """Facts about the path: timings per part, LVU/s, measured peak speed and acceleration."""
        dt = np.diff(self.t)
        if dt.size:
            v = np.linalg.norm(np.diff(self.xy, axis=0), axis=1) / dt
            peak_speed = float(v.max())
            path_length = float(np.sum(v * dt))
        else:
            peak_speed = path_length = 0.0
        out: dict[str, Any] = {
            "duration_s": self.duration,
            "samples": int(self.t.size),
            "path_length_m": path_length,
            "peak_speed_m_s": peak_speed,
        }
        if self.segments:
            per_kind: dict[str, float] = {}
            for seg in self.segments:
                per_kind[seg.kind] = per_kind.get(seg.kind, 0.0) + seg.duration
            symbols = self.symbol_segments()
            total_lvu = sum(s.lvu or 0 for s in symbols)
            # The time the symbols occupy, each with the dwell that ends it.
            sym_time = sum(s.duration for s in symbols) + len(symbols) * (
                self.params.dwell if self.params else 0.0
            )
            out.update(
                {
                    "symbols": len(symbols),
                    "lvus": list(self.lvus),
                    "total_lvu": total_lvu,
                    "time_per_kind_s": per_kind,
                    "symbol_time_s": sym_time,
                    "lvu_per_second": total_lvu / sym_time if sym_time > 0 else 0.0,
                    "session_lvu_per_second": total_lvu / self.duration if self.duration else 0.0,
                }
            )
        if self.params is not None:
            out["params"] = self.params.to_dict()
        return out


def read_waypoints_csv(path: str | Path, params: MotionParams | None = None) -> Trajectory:
    """Read a ``t,x,y`` waypoint CSV; raise :class:`WaypointsError` on a bad header or time."""
    path = Path(path)
    try:
        with path.open(newline="") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            if header is None or tuple(h.strip() for h in header) != CSV_HEADER:
                raise WaypointsError(f"{path}: header must be exactly 't,x,y', got {header!r}")
            rows = [row for row in reader if row]
    except OSError as exc:
        raise WaypointsError(f"{path}: cannot read waypoints ({exc.strerror})") from exc
    try:
        data = np.array(rows, dtype=np.float64)
    except ValueError as exc:
        raise WaypointsError(f"{path}: non-numeric waypoint value") from exc
    if data.ndim != 2 or data.shape[0] == 0 or data.shape[1] != 3:
        raise WaypointsError(f"{path}: expected rows of 3 numbers t,x,y")
    if not np.all(np.isfinite(data)):
        raise WaypointsError(f"{path}: waypoint values must be finite")
    bad = np.flatnonzero(np.diff(data[:, 0]) <= 0)
    if bad.size:
        raise WaypointsError(
            f"{path}: time must be strictly increasing (row {int(bad[0]) + 3} goes back)"
        )
    return Trajectory(t=data[:, 0], xy=data[:, 1:], params=params)


# -- the encoder ---------------------------------------------------------------------------


#: Shape of a rest-to-rest speed profile: "trapezoid" (constant acceleration) or "scurve"
#: (raised-cosine acceleration phases, jerk-limited). For a shape, the acceleration phase
#: lasts ``shape * v_peak / accel`` and covers ``v_peak * t_acc / 2`` either way; peak
#: acceleration stays ``accel``.
PROFILES = {"trapezoid": 1.0, "scurve": math.pi / 2.0}


@dataclass(frozen=True)
class Kinematics:
    """How one move is driven: cruise speed (m/s), acceleration limit (m/s^2), profile."""

    speed: float
    accel: float
    profile: str = "trapezoid"


def _trapezoid(length: float, speed: float, accel: float, profile: str = "trapezoid"
               ) -> tuple[float, float, float, float]:
    """Rest-to-rest profile of ``length``: (t_acc, t_cruise, v_peak, total time)."""
    k = PROFILES[profile]
    v_peak = min(speed, math.sqrt(accel * length / k))
    t_acc = k * v_peak / accel
    d_acc = 0.5 * v_peak * t_acc
    t_cruise = max(0.0, (length - 2.0 * d_acc) / v_peak) if v_peak > 0 else 0.0
    return t_acc, t_cruise, v_peak, 2.0 * t_acc + t_cruise


def _ramp(tau: np.ndarray, t_acc: float, v_peak: float, profile: str) -> np.ndarray:
    """Distance covered ``tau`` s into an acceleration phase of ``t_acc`` s to ``v_peak``."""
    if t_acc <= 0:
        return np.zeros_like(tau)
    if profile == "scurve":
        return 0.5 * v_peak * (tau - t_acc / math.pi * np.sin(math.pi * tau / t_acc))
    return 0.5 * (v_peak / t_acc) * tau * tau


def _arc_length_at(tau: np.ndarray, length: float, kin: Kinematics) -> np.ndarray:
    """Distance travelled along a segment at local times ``tau`` (vectorised profile)."""
    t_acc, t_cruise, v_peak, total = _trapezoid(length, kin.speed, kin.accel, kin.profile)
    tau = np.clip(tau, 0.0, total)
    d_acc = 0.5 * v_peak * t_acc
    s = np.where(
        tau < t_acc,
        _ramp(np.minimum(tau, t_acc), t_acc, v_peak, kin.profile),
        np.where(
            tau < t_acc + t_cruise,
            d_acc + v_peak * (tau - t_acc),
            length - _ramp(np.clip(total - tau, 0.0, t_acc), t_acc, v_peak, kin.profile),
        ),
    )
    return np.clip(s, 0.0, length)


@dataclass
class _Move:
    """A motion before timing: straight (start->end) or an arc (centre origin)."""

    kind: str
    start: tuple[float, float]
    end: tuple[float, float]
    length: float
    theta0: float | None = None  # arcs: start angle
    sign: float = 0.0  # arcs: +1 ccw, -1 cw
    radius: float = 0.0  # arcs: radius about the origin
    lvu: int | None = None
    symbol: int | None = None
    stroke: int | None = None


def _cross_moves(kind: str, d: float) -> list[_Move]:
    """The 7 strokes of a ToggleCommunications cross of stroke length ``d``."""
    pts = [(px * d, py * d) for px, py in _CROSS_POINTS]
    return [_Move(kind, pts[i], pts[i + 1], d, stroke=i) for i in range(len(pts) - 1)]


def _as_lvus(lvus: Sequence[Any]) -> list[int]:
    """Validated LVU counts from ints or Symbol-like objects (anything with ``.lvu``)."""
    out: list[int] = []
    for i, item in enumerate(lvus):
        k = getattr(item, "lvu", item)
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
            raise EncodeError(f"symbol {i} must be a whole number >= 1 of LVU, got {k!r}")
        out.append(int(k))
    return out


def encode(lvus: Sequence[int], params: MotionParams | None = None) -> Trajectory:
    """The timed TCP path of one session carrying ``lvus`` (ints or ``Symbol`` objects)."""
    params = params or MotionParams()
    ks = _as_lvus(lvus)
    d, r = params.d, params.r_c

    moves: list[_Move] = _cross_moves("tc_open", d)
    moves.append(_Move("lead_in", (0.0, 0.0), (r, 0.0), r))
    theta = 0.0
    for i, k in enumerate(ks):
        sign = 1.0 if i % 2 == 0 else -1.0
        length = k * params.lvu_length
        theta1 = theta + sign * length / r
        start = (r * math.cos(theta), r * math.sin(theta))
        end = (r * math.cos(theta1), r * math.sin(theta1))
        moves.append(_Move("symbol", start, end, length, theta0=theta, sign=sign, radius=r,
                           lvu=k, symbol=i))
        theta = theta1
    last = moves[-1].end
    top = (0.0, d)
    moves.append(_Move("lead_out", last, top, math.dist(last, top)))
    moves.extend(_cross_moves("tc_close", d))

    times, xy, segments = _sample_moves(moves, params)
    log.debug("encoded %d symbols into %.2f s (%d samples)", len(ks), times[-1], times.size)
    return Trajectory(t=times, xy=xy, segments=segments, params=params, lvus=tuple(ks))


def _sample_moves(
    moves: list[_Move], params: MotionParams, dwells: Sequence[float] | None = None,
    kinematics: Sequence[Kinematics] | None = None,
) -> tuple[np.ndarray, np.ndarray, list[Segment]]:
    """Time every move rest to rest, add the dwell after it, and sample uniformly.

    ``kinematics`` gives each move's own speed, acceleration and profile (default: the
    protocol's trapezoid at ``params.speed`` and ``params.accel``)."""
    nominal = Kinematics(params.speed, params.accel)
    kins = list(kinematics) if kinematics is not None else [nominal] * len(moves)
    segments: list[Segment] = []
    t = 0.0
    for j, mv in enumerate(moves):
        kin = kins[j]
        total = (_trapezoid(mv.length, kin.speed, kin.accel, kin.profile)[3]
                 if mv.length > 0 else 0.0)
        direction = None if mv.theta0 is None else ("ccw" if mv.sign > 0 else "cw")
        segments.append(
            Segment(mv.kind, t, t + total, mv.start, mv.end, mv.length, mv.lvu, mv.symbol,
                    direction, mv.stroke)
        )
        t += total
        dwell = params.dwell if dwells is None else float(dwells[j])
        if dwell > 0:
            segments.append(Segment("dwell", t, t + dwell, mv.end, mv.end, symbol=mv.symbol))
            t += dwell
    duration = t

    n = int(math.ceil(duration * params.sample_rate - 1e-9)) + 1
    times = np.arange(n, dtype=np.float64) / params.sample_rate
    xy = np.empty((n, 2), dtype=np.float64)
    xy[:] = segments[-1].end  # samples past the end hold the final pose
    starts = np.array([s.t0 for s in segments])
    bounds = np.append(np.searchsorted(times, starts, side="left"), n)
    move_iter = iter(zip(moves, kins, strict=True))
    for j, seg in enumerate(segments):
        lo, hi = int(bounds[j]), int(bounds[j + 1])
        if j == len(segments) - 1:
            hi = int(np.searchsorted(times, seg.t1, side="right"))
        if seg.kind == "dwell":
            xy[lo:hi] = seg.end
            continue
        mv, kin = next(move_iter)
        if hi <= lo:
            continue
        if mv.length <= 0:
            xy[lo:hi] = mv.end
            continue
        s = _arc_length_at(times[lo:hi] - seg.t0, mv.length, kin)
        if mv.theta0 is not None:
            ang = mv.theta0 + mv.sign * s / mv.radius
            xy[lo:hi, 0] = mv.radius * np.cos(ang)
            xy[lo:hi, 1] = mv.radius * np.sin(ang)
        else:
            u = (s / mv.length)[:, None]
            xy[lo:hi] = np.asarray(mv.start) + u * (np.asarray(mv.end) - np.asarray(mv.start))
    return times, xy, segments


def polyline(
    points: Sequence[tuple[float, float]], params: MotionParams | None = None,
    dwells: Sequence[float] | None = None,
) -> Trajectory:
    """Straight rest-to-rest moves through ``points`` (m), each followed by a dwell.

    The same kinematics as a session (trapezoidal speed, stop at every corner); used for
    other paths an arm follows, e.g. a distractor robot's pick-and-place moves. ``dwells``
    gives one dwell per move (default ``params.dwell``).
    """
    params = params or MotionParams()
    pts = [(float(x), float(y)) for x, y in points]
    if len(pts) < 2:
        raise EncodeError("a polyline needs at least two points")
    if dwells is not None and len(dwells) != len(pts) - 1:
        raise EncodeError(f"need {len(pts) - 1} dwells, got {len(dwells)}")
    moves = [_Move("move", a, b, math.dist(a, b)) for a, b in zip(pts, pts[1:], strict=False)]
    times, xy, segments = _sample_moves(moves, params, dwells)
    return Trajectory(t=times, xy=xy, segments=segments, params=params)


def encode_options(lvus: Sequence[Any], **options: Any) -> Trajectory:
    """``encode`` for ``ModalitySpec.encoder``: options are MotionParams fields or ``params``."""
    params = options.pop("params", None)
    if params is not None and not isinstance(params, MotionParams):
        params = MotionParams.from_mapping(params)
    params = (params or MotionParams()).replace(**options) if options else params
    return encode(lvus, params)
