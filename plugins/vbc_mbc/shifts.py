"""Shift detection: cutting one sender's per-frame motion into strokes.

The input is pure numbers per frame: the sender's mean flow vector (px/frame) and its
integrated position. A stroke ends at a *stop* (the protocol makes the arm dwell at every
corner and reversal, so a few still frames are the strongest cue) or at a *direction shift*
(the seeds' angle history: the sum of the last three angle differences exceeds
``T_theta``), whichever comes first. Each stroke carries its shift magnitude rho (the path
length, the sum of the per-frame flow magnitudes) and its geometry, so that the cross and
the arcs are measured the same way.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ShiftParams:
    """Segmentation parameters (pixels per frame of the measured image)."""

    #: Below this speed the sender counts as still.
    v_stop: float = 0.08
    #: Still frames that end a stroke.
    stop_frames: int = 2
    #: The seeds' T_theta on the sum of the last ``angle_history`` angle differences (rad).
    t_theta: float = math.pi / 2
    angle_history: int = 3
    #: Direction of motion measured over this many frames (the integrated position's
    #: displacement) instead of one frame's flow. At 5 m the sender's per-frame flow
    #: direction jitters by ~30 degrees, so three frames' angle sum crosses T_theta by
    #: chance inside a long arc; over w frames the jitter shrinks by ~sqrt(w) while a
    #: reversal still turns the direction by 180 degrees. The stroke is then cut at the
    #: turning point (the last w positions' farthest along the old direction), not at the
    #: frame that saw the turn. 1 is the seeds' per-frame angle.
    angle_window: int = 1
    #: Angles are only trusted at speeds >= this multiple of ``v_stop`` and >= this
    #: fraction of the stroke's top speed so far (a sender accelerating out of a dwell
    #: moves slowly, with noisy directions, which would cut one arc into two).
    angle_speed_factor: float = 2.0
    angle_peak_fraction: float = 0.35
    #: Strokes shorter than this path length (px) are noise and dropped.
    min_rho: float = 0.8
    #: rho is the length of the integrated path sampled every ``rho_step`` frames: summing
    #: per-frame speeds would add the flow noise's magnitude (|v + n| > |v| on average),
    #: inflating slow, short strokes (the cross) against long cruising ones (the arcs).
    rho_step: int = 3


@dataclass(frozen=True)
class Stroke:
    """One motion segment between two shifts."""

    frame_start: int
    frame_end: int
    t_start: float
    t_end: float
    #: Shift magnitude: path length in px (of the integrated path, see ``rho_step``).
    rho: float
    #: Net displacement (px, image axes).
    dx: float
    dy: float
    #: Integrated positions: the start point then one point per frame.
    points: np.ndarray
    #: How the stroke ended: "stop", "shift" or "flush".
    end: str = "stop"

    @property
    def chord(self) -> float:
        return math.hypot(self.dx, self.dy)

    @property
    def straightness(self) -> float:
        """chord / path length: 1 for a straight stroke, less for curved or jittery ones."""
        return self.chord / self.rho if self.rho > 0 else 0.0

    @property
    def angle(self) -> float:
        """Direction of the net displacement (rad, image axes: y down)."""
        return math.atan2(self.dy, self.dx)

    @property
    def start(self) -> np.ndarray:
        return self.points[0]

    @property
    def stop(self) -> np.ndarray:
        return self.points[-1]


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


class ShiftDetector:
    """Stateful stroke segmentation for one sender; feed it one frame at a time."""

    def __init__(self, params: ShiftParams | None = None) -> None:
        self.p = params or ShiftParams()
        if self.p.stop_frames < 1 or self.p.angle_history < 1 or self.p.angle_window < 1:
            raise ValueError("stop_frames, angle_history and angle_window must be >= 1")
        self._hist: deque[float] = deque(maxlen=self.p.angle_history)
        # The trusted angles behind ``_hist`` (its oldest is the direction before a turn).
        self._angles: deque[float] = deque(maxlen=self.p.angle_history + 1)
        self._reset_stroke()
        self._still = 0
        self._pending: tuple[float, float, float, float, float, int, float] | None = None
        self._last_angle: float | None = None

    def _reset_stroke(self) -> None:
        self._pts: list[tuple[float, float]] = []
        # Per point: the frame index and time it was measured at, and the speed then.
        self._at: list[tuple[int, float, float]] = []
        self._rho = 0.0
        self._peak = 0.0

    @property
    def moving(self) -> bool:
        """Whether a stroke is in progress."""
        return bool(self._pts)

    def update(self, vx: float, vy: float, x: float, y: float, t: float,
               index: int) -> Stroke | None:
        """One frame: mean flow ``(vx, vy)`` and integrated position ``(x, y)`` after it.

        Returns the stroke this frame completed, if any.
        """
        p = self.p
        speed = math.hypot(vx, vy)
        if speed < p.v_stop:
            self._pending = None
            self._still += 1
            # Keep the stroke's last direction: a reversal after a single still frame must
            # still be seen as a shift.
            if not self._pts:
                self._last_angle = None
            self._hist.clear()
            self._angles.clear()
            if self._pts and self._still >= p.stop_frames:
                return self._close("stop")
            return None
        sample = (vx, vy, x, y, t, index, speed)
        if self._still > 0 and self._pending is None:
            # One moving frame inside a dwell is usually noise: wait for a second one.
            self._pending = sample
            return None
        done: Stroke | None = None
        if self._pending is not None:
            done = self._advance(*self._pending)
            self._pending = None
        return self._advance(*sample) or done

    def _advance(self, vx: float, vy: float, x: float, y: float, t: float, index: int,
                 speed: float) -> Stroke | None:
        """Add one moving frame to the stroke (after an angle-shift check)."""
        p = self.p
        self._still = 0
        done: Stroke | None = None
        self._peak = max(self._peak, speed) if self._pts else speed
        trusted = speed >= p.v_stop * p.angle_speed_factor
        if trusted and speed >= p.angle_peak_fraction * self._peak:
            if p.angle_window > 1 and self._pts:
                # The displacement over the last w frames (fewer at a stroke's start).
                bx, by = self._pts[max(0, len(self._pts) - p.angle_window)]
                ang = math.atan2(y - by, x - bx)
            else:
                ang = math.atan2(vy, vx)
            if self._last_angle is not None:
                self._hist.append(_wrap(ang - self._last_angle))
                if abs(sum(self._hist)) > p.t_theta and self._pts:
                    done = self._close("shift", self._turning_point())
                    self._hist.clear()
                    self._angles.clear()
            self._last_angle = ang
            self._angles.append(ang)
        if not self._pts:
            self._pts.append((x - vx, y - vy))
            self._at.append((index, t, speed))
        self._pts.append((x, y))
        self._at.append((index, t, speed))
        self._rho += speed
        return done

    def _turning_point(self) -> int:
        """Index of the stroke's point where an angle shift just seen turned.

        With per-frame angles that is the last point. Over a window of w frames the turn
        shows up to w frames late: the point of the last w farthest along the direction
        before the turn.
        """
        n = len(self._pts)
        w = self.p.angle_window
        if w <= 1 or n < 3 or not self._angles:
            return n - 1
        a = self._angles[0]
        u = np.array([math.cos(a), math.sin(a)])
        lo = max(1, n - w)
        proj = np.asarray(self._pts[lo:], np.float64) @ u
        return lo + int(np.argmax(proj))

    def peek(self) -> Stroke | None:
        """The stroke in progress as it stands (if long enough), without ending it.

        For comparing a track whose stroke is still braking with one that already stopped.
        """
        if not self._pts:
            return None
        pts = np.asarray(self._pts, np.float64)
        rho = path_length(pts, self.p.rho_step)
        if rho < self.p.min_rho:
            return None
        (f0, t0, _), (f1, t1, _) = self._at[0], self._at[-1]
        return stroke_from_points(pts, f0, f1, t0, t1, rho, "peek")

    def flush(self) -> Stroke | None:
        """End of stream: the stroke in progress, if long enough."""
        return self._close("flush") if self._pts else None

    def _close(self, why: str, upto: int | None = None) -> Stroke | None:
        """End the stroke (at its point ``upto`` for a shift; the points from ``upto`` on
        start the next stroke)."""
        last = len(self._pts) - 1 if upto is None else upto
        pts = np.asarray(self._pts[:last + 1], np.float64)
        (f0, t0, _), (f1, t1, _) = self._at[0], self._at[last]
        carry_pts, carry_at = self._pts[last:], self._at[last + 1:]
        if why != "shift":
            self._last_angle = None
        rho = path_length(pts, self.p.rho_step)
        self._reset_stroke()
        if carry_at:
            # The start point shares the first carried frame, as in ``_advance``.
            self._pts, self._at = carry_pts, [carry_at[0], *carry_at]
            self._peak = max(a[2] for a in carry_at)
            self._rho = sum(a[2] for a in carry_at)
        if rho < self.p.min_rho:
            return None
        return stroke_from_points(pts, f0, f1, t0, t1, rho, why)


def stroke_from_points(pts: np.ndarray, frame_start: int, frame_end: int, t_start: float,
                       t_end: float, rho: float, end: str) -> Stroke:
    """A :class:`Stroke` over ``pts`` (its net displacement taken from them)."""
    d = pts[-1] - pts[0]
    return Stroke(frame_start=frame_start, frame_end=frame_end, t_start=t_start, t_end=t_end,
                  rho=rho, dx=float(d[0]), dy=float(d[1]), points=pts, end=end)


def path_length(pts: np.ndarray, step: int) -> float:
    """Length of the polyline ``pts`` sampled every ``step`` points (and its last point).

    The one measure of rho for every stroke (see ``ShiftParams.rho_step``), so that pieces
    cut out of a stroke are measured exactly like whole strokes.
    """
    step = max(1, step)
    knots = pts[::step]
    if (len(pts) - 1) % step:
        knots = np.vstack([knots, pts[-1:]])
    return float(np.sum(np.hypot(*np.diff(knots, axis=0).T))) if len(knots) > 1 else 0.0


def split_stroke(s: Stroke, k: int, step: int) -> tuple[Stroke, Stroke]:
    """``s`` cut at its point ``k`` (shared by both halves), each re-measured like a stroke.

    For two motions the detector saw as one because no stop showed between them (the
    lead-in running straight into the first arc). ``points[0]`` is the start point and
    ``points[i]`` (i >= 1) the position after the i-th moving frame; the cut's frame and
    time are interpolated linearly between the stroke's ends (single still frames inside a
    stroke add no point).
    """
    n = len(s.points)
    if not 1 <= k <= n - 2:
        raise ValueError(f"split point {k} outside the stroke's inner points (1..{n - 2})")
    frac = (k - 1) / (n - 2)
    f_cut = min(s.frame_start + int(round(frac * (s.frame_end - s.frame_start))),
                s.frame_end - 1)
    t_cut = s.t_start + frac * (s.t_end - s.t_start)
    a_pts, b_pts = s.points[:k + 1], s.points[k:]
    a = stroke_from_points(a_pts, s.frame_start, f_cut, s.t_start, t_cut,
                           path_length(a_pts, step), "shift")
    b = stroke_from_points(b_pts, f_cut + 1, s.frame_end, t_cut, s.t_end,
                           path_length(b_pts, step), s.end)
    return a, b


def split_corner(s: Stroke, step: int, max_straightness: float = 0.85,
                 min_piece_straightness: float = 0.8) -> list[Stroke]:
    """``s`` cut at its corner if it is two straight strokes at an angle, else ``[s]``.

    The cross's corners are right angles at exactly the seeds' T_theta, and the arm slows
    into them, so a corner may show neither a stop nor a shift (measured at 2 m with the
    LED masked: up and right read as one 19 px stroke of straightness 0.73). The corner
    is the point farthest from the chord; both pieces must be straight and turn by
    60-120 degrees. Only for the cross, whose strokes are straight by protocol.
    """
    n = len(s.points)
    if s.straightness > max_straightness or n < 5 or s.chord <= 0:
        return [s]
    a, b = s.points[0], s.points[-1]
    u = (b - a) / s.chord
    off = np.abs((s.points[:, 0] - a[0]) * u[1] - (s.points[:, 1] - a[1]) * u[0])
    k = int(np.argmax(off[1:-1])) + 1
    if not 2 <= k <= n - 3:
        return [s]
    first, second = split_stroke(s, k, step)
    if min(first.straightness, second.straightness) < min_piece_straightness:
        return [s]
    cos = (first.dx * second.dx + first.dy * second.dy) / (first.chord * second.chord)
    if abs(cos) > 0.5:
        return [s]
    return [first, second]


def join_collinear(a: Stroke, b: Stroke, max_gap: float = 0.5,
                   cos_tolerance: float = math.cos(math.radians(30.0))) -> Stroke | None:
    """``a`` and ``b`` as one stroke if ``b`` continues ``a`` in the same direction.

    A sender whose blob drops out for a few frames mid-stroke (dim light, a passer-by)
    shows a false stop that cuts one stroke in two. No two consecutive cross strokes
    point the same way, so in a search for the cross such a pair is one stroke.
    """
    if a.chord <= 0 or b.chord <= 0 or b.t_start - a.t_end > max_gap:
        return None
    if (a.dx * b.dx + a.dy * b.dy) / (a.chord * b.chord) < cos_tolerance:
        return None
    bridge = float(np.hypot(*(b.start - a.stop)))
    return stroke_from_points(np.vstack([a.points, b.points]), a.frame_start, b.frame_end,
                              a.t_start, b.t_end, a.rho + bridge + b.rho, b.end)
