"""ToggleCommunications recognition: directions, geometry, size; ROI arithmetic."""

from __future__ import annotations

import numpy as np
import pytest
from vbc_mbc.shifts import Stroke
from vbc_mbc.toggle import (
    CROSS_DIRECTIONS,
    CrossParams,
    match_cross,
    match_partial_cross,
    roi_radius,
)


def _strokes(dirs: np.ndarray, d: float, start: tuple[float, float],
             lengths: list[float] | None = None, t0: float = 0.0) -> list[Stroke]:
    out = []
    p = np.array(start, float)
    t = t0
    for k, u in enumerate(dirs):
        L = d if lengths is None else lengths[k]
        q = p + L * np.asarray(u, float)
        pts = np.linspace(p, q, 8)
        out.append(Stroke(frame_start=k * 12, frame_end=k * 12 + 8, t_start=t, t_end=t + 0.3,
                          rho=L, dx=float(q[0] - p[0]), dy=float(q[1] - p[1]), points=pts))
        p, t = q, t + 0.45
    return out


def test_a_clean_cross_gives_centre_and_d() -> None:
    centre, d = (200.0, 150.0), 12.0
    fit = match_cross(_strokes(CROSS_DIRECTIONS, d, (centre[0], centre[1] - d)))
    assert fit is not None
    assert fit.centre == pytest.approx(centre, abs=1e-6)
    assert fit.d == pytest.approx(d)
    assert fit.residual == pytest.approx(0.0, abs=1e-9)


def test_the_cross_is_found_at_the_end_of_a_longer_history() -> None:
    noise = _strokes(np.array([(1, 0), (0, 1)]), 30.0, (0.0, 0.0), t0=-2.0)
    fit = match_cross(noise + _strokes(CROSS_DIRECTIONS, 8.0, (50.0, 42.0)))
    assert fit is not None and fit.centre == pytest.approx((50.0, 50.0))


def test_a_missing_first_stroke_is_tolerated_but_geometry_still_counts() -> None:
    s = _strokes(CROSS_DIRECTIONS, 10.0, (0.0, -10.0))[1:]
    assert match_cross(s) is not None
    assert match_cross(s, CrossParams(allow_missing_first=False)) is None


@pytest.mark.parametrize("case", ["direction", "lengths", "size", "pause", "rotated"])
def test_lookalikes_are_rejected(case: str) -> None:
    d = 10.0
    dirs = CROSS_DIRECTIONS.copy()
    lengths = None
    start = (0.0, -d)
    t0 = 0.0
    strokes = None
    if case == "direction":
        dirs[3] = (1, 0)
    elif case == "lengths":
        lengths = [d, d, 3 * d, d, d, d, d]
    elif case == "size":
        d = 0.5
    elif case == "rotated":
        c, s = np.cos(0.9), np.sin(0.9)
        dirs = dirs @ np.array([[c, s], [-s, c]])
    if case == "pause":
        strokes = _strokes(dirs, d, start)
        strokes[4:] = _strokes(dirs[4:], d, tuple(strokes[3].stop), t0=strokes[3].t_end + 3.0)
    strokes = strokes or _strokes(dirs, d, start, lengths, t0)
    why: list[str] = []
    assert match_cross(strokes, CrossParams(allow_missing_first=False), why=why) is None
    assert why


def test_ends_that_do_not_close_are_rejected() -> None:
    s = _strokes(CROSS_DIRECTIONS, 10.0, (0.0, -10.0))
    bent = [Stroke(frame_start=x.frame_start, frame_end=x.frame_end, t_start=x.t_start,
                   t_end=x.t_end, rho=x.rho, dx=x.dx, dy=x.dy,
                   points=x.points + (0 if k < 4 else 9.0) * np.array([1.0, 1.0]))
            for k, x in enumerate(s)]
    why: list[str] = []
    assert match_cross(bent, CrossParams(allow_missing_first=False), why=why) is None
    assert "fit a cross" in why[-1]


def test_roi_arithmetic() -> None:
    assert roi_radius(10.0, 1 / 3) == pytest.approx(30.0)


def test_the_first_two_strokes_may_be_missing_when_allowed() -> None:
    # A passer-by spoiled the first two strokes (a long walk-like stroke stands in for them).
    spoiled = _strokes(np.array([(-1, 0)]), 80.0, (60.0, -10.0), t0=-0.6)
    last5 = _strokes(CROSS_DIRECTIONS[2:], 10.0, (-10.0, 0.0))
    assert match_cross(spoiled + last5) is None  # default: at most one missing
    fit = match_cross(spoiled + last5, CrossParams(max_missing_first=2))
    assert fit is not None
    assert fit.centre == pytest.approx((0.0, 0.0), abs=1e-6) and fit.d == pytest.approx(10.0)
    # Five strokes that do not fit the template still fail.
    bent = _strokes(CROSS_DIRECTIONS[2:], 10.0, (-10.0, 0.0), lengths=[10, 10, 10, 4, 10])
    assert match_cross(spoiled + bent, CrossParams(max_missing_first=2)) is None


def _path(vectors: list[tuple[float, float]], start: tuple[float, float]) -> list[Stroke]:
    """Straight strokes along ``vectors`` (px), one after another from ``start``."""
    out = []
    p = np.array(start, float)
    for k, v in enumerate(vectors):
        q = p + np.asarray(v, float)
        out.append(Stroke(frame_start=k * 14, frame_end=k * 14 + 8, t_start=k * 0.47,
                          t_end=k * 0.47 + 0.3, rho=float(np.hypot(*v)), dx=float(v[0]),
                          dy=float(v[1]), points=np.linspace(p, q, 9)))
        p = q
    return out


D = 10.0
CROSS = [tuple(D * u) for u in CROSS_DIRECTIONS]


def test_a_cross_with_a_stroke_read_long_is_a_partial_cross() -> None:
    # Measured under a passer-by (M01 at 3 m): the left stroke read 55 % long.
    vectors = list(CROSS)
    vectors[1] = (-15.5, 0.0)
    strokes = _path(vectors, (0.0, -D))
    assert match_cross(strokes) is None
    fit = match_partial_cross(strokes)
    assert fit is not None and fit.partial
    assert 2 not in fit.numbers and fit.numbers[-1] == 7 and len(fit.numbers) >= 5
    assert fit.d == pytest.approx(D)
    # The intact run after the spoiled stroke ends at the centre of the integrated path.
    assert np.allclose(fit.centre, strokes[-1].stop, atol=1e-6)
    assert not match_cross(_path(CROSS, (0.0, -D))).partial


def test_a_missing_stroke_and_a_passers_pieces_are_tolerated() -> None:
    missing = _path(CROSS[:2] + CROSS[3:], (0.0, -D))  # the right stroke did not show
    fit = match_partial_cross(missing)
    assert fit is not None and fit.numbers == (1, 2, 4, 5, 6, 7) and fit.extras == 0
    # The down stroke bent into two pieces by a passer-by's flow: the integrated path is
    # off by their sum afterwards, and the centre follows it.
    pieces = _path(CROSS[:3] + [(-5.0, 4.0), (-7.0, -1.0)] + CROSS[4:], (0.0, -D))
    fit = match_partial_cross(pieces)
    assert fit is not None and fit.numbers == (1, 2, 3, 5, 6, 7) and fit.extras == 2
    assert np.allclose(fit.centre, pieces[-1].stop, atol=1e-6)


@pytest.mark.parametrize("case", ["four", "not_ending_left", "long_extra", "unequal",
                                  "too_many_extras"])
def test_what_is_not_a_partial_cross(case: str) -> None:
    vectors = {
        "four": CROSS[3:],
        "not_ending_left": CROSS[:6] + [(0.0, D)],
        "long_extra": CROSS[:3] + [(-25.0, 0.0)] + CROSS[4:],
        "unequal": [tuple(u * (D if k % 2 == 0 else 3 * D)) for k, u in
                    enumerate(CROSS_DIRECTIONS)],
        "too_many_extras": CROSS[:2] + [(3.0, 4.0), (-4.0, 3.0), (2.0, -5.0)] + CROSS[3:],
    }[case]
    why: list[str] = []
    assert match_partial_cross(_path(vectors, (0.0, -D)), why=why) is None
    assert why
