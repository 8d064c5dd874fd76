"""ToggleCommunications: recognising the cross, and the ROI and LVU it calibrates.

The cross is {down, left, right, down, up, right, left} from the top tip, seven strokes of
length d. The seeds accept any seven shifts whose directions match; random background
motion produces such sequences by chance, so a candidate must also have the cross's
*geometry*: straight strokes of equal length, ends that fit the cross template (which also
gives an unbiased centre, eq. 5 done right: the mean of the seven shift points lies d/7
below the centre), a plausible size and no long pause inside. The ROI radius is d / alpha
(eq. 6 with the radius ratio) and one LVU is d * lvu_length / d_m.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .shifts import Stroke

#: Unit directions of the seven strokes in image axes (x right, y down).
CROSS_DIRECTIONS = np.array([(0, 1), (-1, 0), (1, 0), (0, 1), (0, -1), (1, 0), (-1, 0)], float)
#: The start (top tip) and the seven stroke ends, relative to the centre, in units of d.
CROSS_POINTS = np.array([(0, -1), (0, 0), (-1, 0), (0, 0), (0, 1), (0, 0), (1, 0), (0, 0)], float)


@dataclass(frozen=True)
class CrossParams:
    """Acceptance tolerances for a cross."""

    #: Largest angle between a stroke and its expected direction (deg).
    angle_tolerance_deg: float = 30.0
    #: Every stroke's length within this fraction of the median...
    length_tolerance: float = 0.45
    #: ...except the first, which may measure this much shorter still (x this factor).
    first_stroke_shortfall: float = 0.6
    #: Each stroke at least this straight (chord / path).
    min_straightness: float = 0.75
    #: RMS distance of the eight points from the template, in units of d.
    max_residual: float = 0.3
    #: Plausible d in px of the measured image.
    min_d: float = 2.0
    max_d: float = 160.0
    #: Longest pause between two strokes (s) and longest whole cross (s).
    max_gap: float = 1.0
    max_duration: float = 8.0
    #: Accept the last six strokes when the first (down) one was missed: a track often
    #: starts only once the sender is moving. The geometry checks still apply.
    allow_missing_first: bool = True
    #: With ``allow_missing_first``, how many leading strokes may be missing (a passer-by
    #: can hide the first strokes of the cross from the search).
    max_missing_first: int = 1


@dataclass(frozen=True)
class CrossFit:
    """A recognised cross: its centre, stroke length and quality."""

    centre: tuple[float, float]
    d: float
    residual: float
    strokes: tuple[Stroke, ...]
    #: Cross strokes (1-7) that ``strokes`` are, in order: all seven (or the last six)
    #: for a whole cross; fewer for a partial one (see :func:`match_partial_cross`).
    numbers: tuple[int, ...] = ()
    #: Strokes between the matched ones that belong to none (a passer-by's pieces).
    extras: int = 0

    @property
    def partial(self) -> bool:
        """Whether this is a partial cross (a tentative opening, :func:`match_partial_cross`)."""
        return bool(self.numbers)

    @property
    def frame_start(self) -> int:
        return self.strokes[0].frame_start

    @property
    def frame_end(self) -> int:
        return self.strokes[-1].frame_end

    @property
    def t_start(self) -> float:
        return self.strokes[0].t_start

    @property
    def t_end(self) -> float:
        return self.strokes[-1].t_end


def match_cross(strokes: Sequence[Stroke], params: CrossParams | None = None,
                scale: float = 1.0, why: list[str] | None = None,
                timed: bool = True) -> CrossFit | None:
    """The cross formed by the last seven ``strokes`` (or six, see ``allow_missing_first``).

    ``scale`` converts the strokes' pixels to the size limits' pixels (a search on a frame
    downscaled by 1/2 passes 2.0). ``why``, if given, receives the reason of a rejection.
    ``timed=False`` skips the pause / duration checks (strokes without real timestamps).
    """
    p = params or CrossParams()
    reasons: list[str] = []
    fit = _match(tuple(strokes)[-7:], 0, p, scale, reasons, timed)
    if p.allow_missing_first:
        for skip in range(1, max(1, p.max_missing_first) + 1):
            if fit is not None:
                break
            fit = _match(tuple(strokes)[-(7 - skip):], skip, p, scale, reasons, timed)
    if fit is None and why is not None:
        why.extend(reasons)
    return fit


def _match(last: tuple[Stroke, ...], skip: int, p: CrossParams, scale: float,
           why: list[str], timed: bool) -> CrossFit | None:
    """Match ``last`` against the cross pattern without its first ``skip`` strokes."""
    dirs = CROSS_DIRECTIONS[skip:]
    template = CROSS_POINTS[skip:]

    def no(reason: str) -> None:
        why.append(reason)

    if len(last) < len(dirs):
        return no(f"fewer than {len(dirs)} strokes")
    cos_tol = math.cos(math.radians(p.angle_tolerance_deg))
    for k, (s, e) in enumerate(zip(last, dirs, strict=True)):
        if not _points_along(s, e, cos_tol):
            return no(f"stroke {k + 1 + skip} points the wrong way")
        if s.straightness < p.min_straightness:
            return no(f"stroke {k + 1 + skip} is not straight")
    d = float(np.median([s.rho for s in last]))
    if not (p.min_d <= d * scale <= p.max_d):
        return no(f"implausible stroke length {d * scale:.1f} px")
    if not _equal_lengths(last, d, p, short_first=True):
        return no("unequal stroke lengths")
    if timed:
        for a, b in zip(last[:-1], last[1:], strict=True):
            if b.t_start - a.t_end > p.max_gap:
                return no("pause between strokes")
        if last[-1].t_end - last[0].t_start > p.max_duration:
            return no("too slow")
    centre, residual = _fit_template(last, template, d)
    if residual > p.max_residual:
        return no(f"ends do not fit a cross (residual {residual:.2f} d)")
    return CrossFit(centre=centre, d=d, residual=residual, strokes=last)


def _points_along(s: Stroke, e: np.ndarray, cos_tol: float) -> bool:
    """Whether stroke ``s`` points within the angle tolerance of unit direction ``e``."""
    return s.chord > 0 and (s.dx * e[0] + s.dy * e[1]) / s.chord >= cos_tol


def _equal_lengths(strokes: Sequence[Stroke], d: float, p: CrossParams,
                   short_first: bool) -> bool:
    """Whether every stroke is ``d`` long within the tolerance; ``short_first``: the first
    one may be shorter still (it starts from rest, and a fresh track misses its first
    frames)."""
    ratio = np.array([s.rho for s in strokes]) / d
    if short_first:
        ratio[0] = max(ratio[0], min(1.0, ratio[0] / p.first_stroke_shortfall))
    return not np.any(np.abs(ratio - 1.0) > p.length_tolerance)


def _fit_template(strokes: Sequence[Stroke], template: np.ndarray, d: float
                  ) -> tuple[tuple[float, float], float]:
    """The centre that fits the strokes' start and ends to ``template`` (units of d), and
    the RMS distance left, in units of d."""
    pts = np.vstack([strokes[0].start] + [s.stop for s in strokes])
    centre = (pts - d * template).mean(axis=0)
    residual = float(np.sqrt(np.mean(np.sum((pts - centre - d * template) ** 2, axis=1))))
    return (float(centre[0]), float(centre[1])), residual / d


def match_partial_cross(strokes: Sequence[Stroke], params: CrossParams | None = None,
                        min_matched: int = 5, max_extras: int = 2,
                        why: list[str] | None = None) -> CrossFit | None:
    """The cross that the last ``strokes`` end, with some of its strokes missing or spoiled.

    A passer-by right behind the sender hides or bends one or two strokes of its cross
    (measured on the MBC bench: a left stroke read 55 % long, a right stroke merged into
    the down one), so no seven strokes in a row fit. Here the last stroke must be the
    cross's seventh (it ends at the centre, where the session goes on), at least
    ``min_matched`` of the seven must be there in order, each pointing its way, straight
    and of the common length, with at most ``max_extras`` short strokes between them that
    are none of the cross's, and the time the missing ones need. The centre comes from
    the matched strokes after the last gap (the integrated path is intact there).

    This is weaker evidence than a whole cross: the decoder opens such a session
    tentatively and confirms it by the symbols that follow (``stages.pipeline``).
    """
    p = params or CrossParams()
    tail = tuple(strokes)[-(7 + max_extras):]

    def no(reason: str) -> None:
        if why is not None:
            why.append(reason)

    if len(tail) < min_matched:
        return no(f"fewer than {min_matched} strokes")
    cos_tol = math.cos(math.radians(p.angle_tolerance_deg))

    def fits(s: Stroke, j: int) -> bool:
        return (_points_along(s, CROSS_DIRECTIONS[j], cos_tol)
                and s.straightness >= p.min_straightness)

    n = len(tail)
    if not fits(tail[-1], 6):
        return no("the last stroke is not the cross's seventh")
    # Every way to read the strokes backwards from the last one: each is the next earlier
    # cross stroke that it fits (skipping missing ones), an extra, or the start of the run.
    readings: list[tuple[int, int, list[int | None]]] = []

    def walk(i: int, j_next: int, got: list[int | None], extras: int) -> None:
        matched = len(got) - extras
        if matched >= min_matched and got[-1] is not None:
            readings.append((matched, extras, got[::-1]))
        if i < 0 or j_next == 0:
            return
        for j in range(j_next - 1, -1, -1):
            if fits(tail[i], j):
                walk(i - 1, j, got + [j], extras)
        if extras < max_extras:
            walk(i - 1, j_next, got + [None], extras + 1)

    walk(n - 2, 6, [6], 0)
    if not readings:
        return no(f"fewer than {min_matched} strokes of the cross in order")
    # The reading with the most cross strokes, then the fewest extras, that passes.
    readings.sort(key=lambda r: (-r[0], r[1]))
    failures = []
    for _, _, got in readings:
        fit = _check_partial(tail[n - len(got):], got, p)
        if isinstance(fit, CrossFit):
            return fit
        failures.append(fit)
    return no(failures[0])


def _check_partial(run: tuple[Stroke, ...], got: list[int | None], p: CrossParams
                   ) -> CrossFit | str:
    """One reading of ``run`` as cross strokes ``got`` (None: an extra): the fit, or why not."""
    pairs = [(s, j) for s, j in zip(run, got, strict=True) if j is not None]
    extras = [s for s, j in zip(run, got, strict=True) if j is None]
    matched = [s for s, _ in pairs]
    d = float(np.median([s.rho for s in matched]))
    if not p.min_d <= d <= p.max_d:
        return f"implausible stroke length {d:.1f} px"
    if not _equal_lengths(matched, d, p, short_first=pairs[0][1] == 0):
        return "unequal stroke lengths"
    if any(s.rho > 2.0 * d for s in extras):
        return "a long stroke inside the cross"
    for (a, ja), (b, jb) in zip(pairs[:-1], pairs[1:], strict=True):
        if b.t_start - a.t_end > p.max_gap * (jb - ja):
            return "pause between strokes"
    if pairs[-1][0].t_end - pairs[0][0].t_start > p.max_duration:
        return "too slow"
    # The intact run at the end: matched strokes with nothing missing or extra between.
    k = len(got) - 1
    while k > 0 and got[k - 1] is not None and got[k - 1] == got[k] - 1:
        k -= 1
    centre, residual = _fit_template(run[k:], CROSS_POINTS[got[k]:], d)
    if residual > p.max_residual:
        return f"ends do not fit a cross (residual {residual:.2f} d)"
    return CrossFit(centre=centre, d=d, residual=residual, strokes=tuple(matched),
                    numbers=tuple(j + 1 for _, j in pairs), extras=len(extras))


def roi_radius(d: float, alpha: float) -> float:
    """The communication window's radius from the cross stroke (eq. 6 times 1/alpha)."""
    return d / alpha
