"""Per-session geometry and clock of an MBC sender, fitted on its own strokes (pure numpy).

The sender draws in its *window plane* (metres, origin at the window centre, x to the
receiver's right, y up). The camera sees that plane through an unknown rotation (azimuth,
elevation, in-image roll) at an unknown distance. Over a window of 2 r_c (20 cm) seen from
1-5 m, perspective is an affine map to within a fraction of a pixel, so a session's geometry
is ``px = centre + axes @ m``: a 2x2 ``axes`` (metres -> px; its columns are where the plane's
unit x and unit y land, foreshortened by cos(azimuth) and cos(elevation), sheared by both,
rotated by the roll, y flipped) and the ``centre`` in frame px.

* :func:`calibrate_cross` fits it on the opening cross: the start and end of each of its
  seven strokes are known points of the plane (0, d), (0, 0), (-d, 0) ... so 14 point
  equations fix the 6 unknowns, and the residual says whether the strokes are a cross at all.
* :meth:`Calibration.refined` refits it jointly on those points, the lead-in's end (the
  known point (r_c, 0)) and points of the arcs (a circle of r_c in the plane, an ellipse in
  px), which are many more and span the whole window, so the axes' errors from a cross of a
  few px shrink as the session goes on. The cross fixes what an ellipse cannot (its rotation).
* The sender's clock: its *pace* (how many times faster than the protocol it moves, 1.0 at the
  protocol's speed), the least-squares ratio of the protocol's rest-to-rest durations to the
  measured ones on strokes of known length, with its uncertainty; :meth:`Calibration.with_clock`
  refits it on more strokes (the lead-in, confidently read arcs).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from vbc_core.params import ParamError, check_fields, check_mapping, param

from ..params import MotionParams
from .types import ToolStroke

#: The cross's eight tips in units of d (window plane, y up): top, centre, left, centre,
#: bottom, centre, right, centre; stroke i runs from tip i to tip i + 1.
CROSS_TIPS = np.array([(0, 1), (0, 0), (-1, 0), (0, 0), (0, -1), (0, 0), (1, 0), (0, 0)], float)


class CalibrationConfigError(ParamError):
    """A calibration parameter is out of range."""


@dataclass(frozen=True)
class CalibrationConfig:
    """What makes seven strokes a cross, and how the later fits weigh their evidence."""

    #: Largest RMS distance of the cross's 14 stroke ends from the fitted affine cross, in
    #: units of d: the ends of a cross drawn rest to rest repeat to within tracking noise;
    #: strokes of something else (a passer-by, a wave) do not fit a cross this well.
    max_residual: float = param(0.25, 0.01, 2.0)
    #: Fewest measured stroke ends (of 14) to fit the cross on: 6 unknowns, and enough
    #: left over to tell a cross from something else by the residual.
    min_ends: int = param(10, 7, 14)
    #: Largest angle (deg) between a stroke and its direction under the fitted affine: a
    #: stroke that runs elsewhere is not this cross's, whatever the ends' average does.
    max_stroke_angle_deg: float = param(30.0, 1.0, 90.0, unit="deg")
    #: Ratio limits of the two axes' lengths in px (x over y): a plane at azimuth a and
    #: elevation e shows cos(a) : cos(e), i.e. 0.77-1.06 for 40 / 20 deg; the range leaves
    #: room for tracking noise on a cross of a few px.
    min_axis_ratio: float = param(0.4, 0.05, 1.0)
    max_axis_ratio: float = param(2.5, 1.0, 20.0)
    #: Smallest |sin| of the angle between the two axes in px: shear from azimuth and
    #: elevation together stays well inside this; two nearly parallel axes are no plane.
    min_axis_sine: float = param(0.5, 0.05, 1.0)
    #: Plausible one-metre size in px (a 640 px camera of 60 deg sees 1 m as 554 px at 1 m
    #: and 111 px at 5 m; generous on both sides).
    min_px_per_m: float = param(30.0, 1.0, 1e4, unit="px/m")
    max_px_per_m: float = param(5000.0, 10.0, 1e5, unit="px/m")
    #: The arcs' points together weigh at most as much as this many stroke ends in a refit:
    #: many points all round the circle fix the plane's shape better than 14 ends of strokes
    #: of a few px (a servo lag pulls the tool a little inside the circle, but evenly: the
    #: free scale of the cross's points absorbs it), yet a first short arc must not bend it.
    arc_weight: float = param(200.0, 0.0, 10000.0)
    #: How far (fraction of r_c) an arc point may lie off the circle to count in a refit.
    arc_band: float = param(0.15, 0.01, 1.0)
    #: How many times a refit takes the band again about its own circle (see
    #: :meth:`Calibration.refined`); 1 takes it once, about the plane before the refit.
    band_rounds: int = param(4, 1, 20)
    #: The lead-in's end weighs this many stroke ends (it is r_c from the centre, three
    #: times a cross stroke, so it fixes the x axis three times better per px of noise).
    lead_in_weight: float = param(3.0, 0.0, 100.0)

    def __post_init__(self) -> None:
        check_fields(self, CalibrationConfigError, "calibration parameter")

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any] | None) -> CalibrationConfig:
        """Build from a config table; an unknown key or a bad value is an error naming it."""
        return cls(**check_mapping(cls, mapping, CalibrationConfigError,
                                   "calibration parameter"))


@dataclass(frozen=True)
class Clock:
    """The sender's pace: how many times faster than the protocol it moves (1.0: as the
    protocol times it; 0.6: a speed slider at 60 %), ``sigma`` its relative uncertainty, fitted
    on ``pairs`` of (protocol seconds, measured seconds) of strokes of known length."""

    pace: float
    sigma: float
    pairs: tuple[tuple[float, float], ...] = ()

    @classmethod
    def fit(cls, pairs: Sequence[tuple[float, float]], frame_dt: float) -> Clock:
        """The least-squares pace of measured = protocol / pace, with the error of its mean
        (each duration good to a frame at best)."""
        ps = np.array([p for p, _ in pairs], float)
        ms = np.array([m for _, m in pairs], float)
        scale = float(ps @ ms / (ps @ ps))  # measured / protocol
        n = len(ps)
        scatter = float(np.sqrt(np.mean((ms / (scale * ps) - 1.0) ** 2)))
        floor = frame_dt * n / float(np.sum(ms)) if np.sum(ms) > 0 else 1.0
        sigma = max(scatter, floor) / math.sqrt(n)
        return cls(pace=1.0 / scale if scale > 0 else math.inf, sigma=sigma,
                   pairs=tuple((float(p), float(m)) for p, m in pairs))

    def seconds(self, length: float, protocol: MotionParams) -> float:
        """The time this sender takes for a rest-to-rest move of ``length`` metres."""
        return move_time(length, protocol) / self.pace

    def length(self, seconds: float, protocol: MotionParams) -> float:
        """The rest-to-rest move length (m) this sender covers in ``seconds``."""
        return move_length(seconds * self.pace, protocol)


def move_time(length: float, protocol: MotionParams) -> float:
    """The protocol's rest-to-rest time (s) of a move of ``length`` m: a trapezoid of
    ``speed`` and ``accel`` (a triangle when too short to reach cruise speed)."""
    if length <= 0:
        return 0.0
    v = min(protocol.speed, math.sqrt(protocol.accel * length))
    return length / v + v / protocol.accel


def move_length(seconds: float, protocol: MotionParams) -> float:
    """The inverse of :func:`move_time`."""
    v, a = protocol.speed, protocol.accel
    t_tri = 2.0 * v / a  # the longest triangle
    if seconds <= 0:
        return 0.0
    if seconds <= t_tri:
        return a * seconds * seconds / 4.0
    return v * (seconds - v / a)


def _none(cols: int) -> np.ndarray:
    return np.zeros((0, cols)) if cols else np.zeros(0)


@dataclass(frozen=True)
class Calibration:
    """One session's geometry and clock (see the module docstring).

    ``centre`` is the window centre in frame px, ``axes`` the 2x2 map from window-plane
    metres to px, ``lvu_angle`` one LVU's angle about the centre (rad), ``clock`` the sender's
    pace, ``strokes`` how many strokes (and ``arc_points`` how many arc points) the fit rests
    on, ``residual`` the RMS misfit of the protocol's known points in units of d.
    """

    centre: tuple[float, float]
    axes: np.ndarray
    lvu_angle: float
    clock: Clock
    r_c: float
    d: float
    strokes: int
    residual: float
    frame_dt: float
    #: The measured px of the protocol's known points and the plane points they are.
    known_px: np.ndarray = field(repr=False, compare=False, default_factory=lambda: _none(2))
    known_m: np.ndarray = field(repr=False, compare=False, default_factory=lambda: _none(2))
    known_w: np.ndarray = field(repr=False, compare=False, default_factory=lambda: _none(0))
    arc_points: int = 0
    #: How many of the known points (the first ones) are the cross's stroke ends.
    cross_points: int = 14
    #: Standard error (rad) of an angle about the centre read through this calibration (the
    #: largest over the circle), from the fit's parameter covariance.
    angle_sigma: float = 0.0
    #: When the cross's last stroke ended (s, the stream's clock; nan: unknown).
    t_end: float = math.nan

    @property
    def px_per_m(self) -> float:
        """The mean scale of the plane in px per metre (sqrt of the axes' area)."""
        return math.sqrt(abs(float(np.linalg.det(self.axes))))

    @property
    def r_c_px(self) -> float:
        """The circle's radius in px (mean over the ellipse)."""
        return self.r_c * self.px_per_m

    def to_plane(self, points_px: np.ndarray) -> np.ndarray:
        """Frame px (N, 2) -> window-plane metres (N, 2)."""
        inv = np.linalg.inv(self.axes)
        return (np.asarray(points_px, float) - np.asarray(self.centre)) @ inv.T

    def to_px(self, points_m: np.ndarray) -> np.ndarray:
        """Window-plane metres (N, 2) -> frame px (N, 2)."""
        return np.asarray(points_m, float) @ self.axes.T + np.asarray(self.centre)

    def info(self) -> dict:
        """Plain facts for a Toggle's info / a trace."""
        return {"centre": [float(self.centre[0]), float(self.centre[1])],
                "axes": self.axes.tolist(), "r_c_px": self.r_c_px,
                "lvu_angle": self.lvu_angle, "pace": self.clock.pace,
                "pace_sigma": self.clock.sigma, "strokes": self.strokes,
                "arc_points": self.arc_points, "residual": self.residual,
                "angle_sigma": self.angle_sigma}

    def with_clock(self, pairs: Sequence[tuple[float, float]]) -> Calibration:
        """This calibration with the clock refitted on its own pairs plus ``pairs``."""
        return replace(self, clock=Clock.fit(list(self.clock.pairs) + list(pairs),
                                             self.frame_dt))

    def with_known(self, px: np.ndarray, m: np.ndarray, weight: float) -> Calibration:
        """This calibration with one more known point (px where plane point ``m`` was seen),
        refitted."""
        cal = replace(self, known_px=np.vstack([self.known_px, np.asarray(px, float)[None]]),
                      known_m=np.vstack([self.known_m, np.asarray(m, float)[None]]),
                      known_w=np.append(self.known_w, weight), strokes=self.strokes + 1)
        return cal.refined(np.zeros((0, 2)))

    def refined(self, arc_px: np.ndarray, config: CalibrationConfig | None = None
                ) -> Calibration:
        """The geometry refitted on the known points and ``arc_px``, points of the symbol
        circle (frame px). Gauss-Newton on the six affine parameters from the current ones,
        on the points within ``arc_band`` of the circle; the band is taken again about each
        refit's circle, up to ``band_rounds`` times, until it holds the same points (a plane
        fitted on a stretched cross puts the arcs' far points outside a band about its own
        circle, so one band about it would keep the stretch)."""
        cfg = config or CalibrationConfig()
        arc_px = np.asarray(arc_px, float).reshape(-1, 2)
        cal, taken = self, None
        for _ in range(max(1, cfg.band_rounds)):
            if len(arc_px):
                r = np.hypot(*cal.to_plane(arc_px).T) / self.r_c
                band = np.abs(r - 1.0) <= cfg.arc_band
            else:
                band = np.zeros(0, bool)
            if taken is not None and np.array_equal(band, taken):
                break
            taken = band
            fit = self._fit(arc_px[band], cal, cfg)
            if fit is None:
                break
            cal = fit
        return cal

    def _fit(self, arc_px: np.ndarray, start: Calibration, cfg: CalibrationConfig
             ) -> Calibration | None:
        """One Gauss-Newton refit of this calibration's known points and ``arc_px`` (all
        taken), from ``start``'s geometry; None when the result is no plausible plane."""
        w_arc = min(1.0, cfg.arc_weight / len(arc_px)) if len(arc_px) else 0.0
        # The cross's stroke ends are measured short by the same slow ends of every stroke
        # (a rest is detected before the tool quite stops), so once something else fixes
        # the scale (the lead-in's end, the circle) they fix only the shape and the centre:
        # their plane points get a free common scale.
        free = np.arange(len(self.known_m)) < self.cross_points
        scaled = bool(len(arc_px)) or bool(np.any(~free))
        theta = np.array([start.centre[0], start.centre[1], *start.axes.ravel()]
                         + ([1.0] if scaled else []), float)
        kw = np.sqrt(self.known_w)
        scale = start.px_per_m

        def residuals(th: np.ndarray) -> np.ndarray:
            c, a = th[:2], th[2:6].reshape(2, 2)
            m = self.known_m * np.where(free, th[6], 1.0)[:, None] if scaled else self.known_m
            known = ((m @ a.T + c - self.known_px) * kw[:, None]).ravel()
            if not len(arc_px):
                return known
            try:
                inv = np.linalg.inv(a)
            except np.linalg.LinAlgError:
                return np.full(known.size + len(arc_px), 1e6)
            rad = np.hypot(*((arc_px - c) @ inv.T).T) - self.r_c
            return np.concatenate([known, rad * scale * math.sqrt(w_arc)])

        n_par = len(theta)
        for _ in range(8):
            res = residuals(theta)
            jac = np.empty((res.size, n_par))
            for j in range(n_par):
                step = np.zeros(n_par)
                step[j] = 1e-4 * max(1.0, abs(theta[j]))
                jac[:, j] = (residuals(theta + step) - res) / step[j]
            delta, *_ = np.linalg.lstsq(jac, -res, rcond=None)
            theta = theta + delta
            if float(np.max(np.abs(delta[2:6]))) < 1e-6 * scale and \
                    float(np.max(np.abs(delta[:2]))) < 1e-4:
                break
        axes = theta[2:6].reshape(2, 2)
        if not _plausible_axes(axes, cfg):
            return None  # a refit that breaks the plane is no refinement
        cal = replace(self, centre=(float(theta[0]), float(theta[1])), axes=axes,
                      arc_points=len(arc_px))
        m = self.known_m * np.where(free, theta[6], 1.0)[:, None] if scaled else self.known_m
        err = cal.to_px(m) - cal.known_px
        rms = float(np.sqrt(np.mean(np.sum(err * err, axis=1))))
        return replace(cal, residual=rms / (self.d * cal.px_per_m),
                       angle_sigma=_angle_sigma(cal, jac, res))


def _angle_sigma(cal: Calibration, jac: np.ndarray, res: np.ndarray) -> float:
    """The largest standard error (rad) of an angle about the centre read through ``cal``,
    over the circle: the fit's parameter covariance (``jac``, ``res``: the weighted
    Jacobian and residuals of the least squares it solved) carried to the angles of 16
    points of the circle."""
    dof = max(len(res) - jac.shape[1], 1)
    s2 = float(res @ res) / dof
    try:
        cov = (s2 * np.linalg.inv(jac.T @ jac))[:6, :6]  # the affine's (a scale aside)
    except np.linalg.LinAlgError:
        return math.pi
    phi = np.linspace(0.0, 2.0 * math.pi, 16, endpoint=False)
    px = cal.to_px(cal.r_c * np.column_stack([np.cos(phi), np.sin(phi)]))
    theta0 = np.array([cal.centre[0], cal.centre[1], *cal.axes.ravel()], float)

    def angles(th: np.ndarray) -> np.ndarray:
        m = (px - th[:2]) @ np.linalg.inv(th[2:].reshape(2, 2)).T
        return np.arctan2(m[:, 1], m[:, 0])

    base = angles(theta0)
    ja = np.empty((16, 6))
    for j in range(6):
        step = np.zeros(6)
        step[j] = 1e-6 * max(1.0, abs(theta0[j]))
        ja[:, j] = np.angle(np.exp(1j * (angles(theta0 + step) - base))) / step[j]
    var = np.einsum("ij,jk,ik->i", ja, cov, ja)
    return float(math.sqrt(max(float(var.max()), 0.0)))


def _plausible_axes(axes: np.ndarray, cfg: CalibrationConfig) -> bool:
    """Whether ``axes`` can be a plane at the angles the calibration supports."""
    if not np.all(np.isfinite(axes)):
        return False
    ax, ay = axes[:, 0], axes[:, 1]
    nx, ny = float(np.hypot(*ax)), float(np.hypot(*ay))
    if nx <= 0 or ny <= 0:
        return False
    ratio = nx / ny
    sine = abs(float(np.linalg.det(axes))) / (nx * ny)
    px_per_m = math.sqrt(nx * ny * sine)
    return (cfg.min_axis_ratio <= ratio <= cfg.max_axis_ratio and sine >= cfg.min_axis_sine
            and cfg.min_px_per_m <= px_per_m <= cfg.max_px_per_m
            and float(np.linalg.det(axes)) < 0)  # y up in the plane, down in the image


def cross_tips(strokes: Sequence[ToolStroke]) -> list[tuple[int, int]] | None:
    """The cross tips (:data:`CROSS_TIPS` rows) each of ``strokes`` runs between: those a
    mended cross's strokes carry (``info["cross_tips"]``, see
    :func:`~vbc_mbc.stages.lookback.annotate_mended`), else all seven in order or the last
    six; None when the carried ones do not run from tip 0 or 1 to tip 7, each from where
    the last ended."""
    carried = [s.info.get("cross_tips") for s in strokes]
    if all(t is None for t in carried):
        skip = 7 - len(strokes)
        return [(i, i + 1) for i in range(skip, 7)]
    if any(t is None for t in carried):
        return None
    tips = [(int(a), int(b)) for a, b in carried]
    chained = all(p[1] == q[0] for p, q in zip(tips, tips[1:], strict=False))
    if tips[0][0] not in (0, 1) or tips[-1][1] != 7 or not chained \
            or any(b <= a for a, b in tips):
        return None
    return tips


def calibrate_cross(strokes: Sequence[ToolStroke], protocol: MotionParams,
                    config: CalibrationConfig | None = None, why: list[str] | None = None
                    ) -> Calibration | None:
    """The session's geometry and clock from the opening cross's seven strokes (in order:
    down, left, right, down, up, right, left, from the top tip; or its last six, the first
    missed; or a mended cross's strokes, annotated with the tips they run between and the
    one spoiled stroke whose ends and duration are left out), or None when they are not a
    cross (``why``, if given, receives the reason)."""
    cfg = config or CalibrationConfig()

    def no(reason: str) -> None:
        if why is not None:
            why.append(reason)

    strokes = list(strokes)
    if len(strokes) not in (6, 7):
        return no(f"a cross has 7 strokes (or its last 6), got {len(strokes)}")
    tips = cross_tips(strokes)
    if tips is None:
        return no("the strokes' cross tips do not run from one to the next")
    spoiled = [bool(s.info.get("cross_spoiled", False)) for s in strokes]
    d = protocol.d
    px = np.array([p for s in strokes for p in (s.points[0], s.points[-1])], float)
    m = np.array([CROSS_TIPS[t] for ab in tips for t in ab]) * d
    # Only ends the window stage measured (a bridged end is a prediction, not a tip), of
    # strokes that count (a mended cross's spoiled one is left out).
    seen = np.array([f and not bad for s, bad in zip(strokes, spoiled, strict=True)
                     for f in (bool(s.measured[0]), bool(s.measured[-1]))])
    if int(seen.sum()) < cfg.min_ends:
        return no(f"only {int(seen.sum())} of the cross's 14 stroke ends were measured")
    px, m = px[seen], m[seen]
    # px = c + A m: linear least squares in (cx, cy, a11, a12, a21, a22).
    n = len(m)
    design = np.zeros((2 * n, 6))
    design[0::2, 0] = 1.0
    design[1::2, 1] = 1.0
    design[0::2, 2:4] = m
    design[1::2, 4:6] = m
    sol, *_ = np.linalg.lstsq(design, px.ravel(), rcond=None)
    centre = (float(sol[0]), float(sol[1]))
    axes = sol[2:].reshape(2, 2)
    if not _plausible_axes(axes, cfg):
        return no("the strokes' ends do not span a plausible window plane")
    scale = math.sqrt(abs(float(np.linalg.det(axes))))
    err = m @ axes.T + np.asarray(centre) - px
    residual = float(np.sqrt(np.mean(np.sum(err * err, axis=1)))) / (d * scale)
    if residual > cfg.max_residual:
        return no(f"the strokes' ends do not fit a cross (residual {residual:.2f} d)")
    cos_tol = math.cos(math.radians(cfg.max_stroke_angle_deg))
    for s, (a, b), bad in zip(strokes, tips, spoiled, strict=True):
        if bad:
            continue
        want = axes @ (CROSS_TIPS[b] - CROSS_TIPS[a])
        got = s.points[-1] - s.points[0]
        norm = float(np.hypot(*want) * np.hypot(*got))
        if norm <= 0 or float(want @ got) / norm < cos_tol:
            return no(f"stroke {a + 1} does not run the cross's way")
    dts = np.concatenate([np.diff(s.times) for s in strokes if len(s.times) > 1])
    frame_dt = float(np.median(dts)) if dts.size else 1.0 / 30.0
    t0 = move_time(d, protocol)
    clock = Clock.fit([(t0, max(s.duration, frame_dt))
                       for s, bad in zip(strokes, spoiled, strict=True) if not bad], frame_dt)
    cal = Calibration(centre=centre, axes=axes, lvu_angle=protocol.lvu_length / protocol.r_c,
                      clock=clock, r_c=protocol.r_c, d=d, strokes=len(strokes),
                      residual=residual,
                      frame_dt=frame_dt, known_px=px, known_m=m, known_w=np.ones(n),
                      cross_points=n, t_end=float(strokes[-1].t_end))
    return replace(cal, angle_sigma=_angle_sigma(cal, design, design @ sol - px.ravel()))
