"""The human profile perturbs the ideal path the way people do, exactly and reproducibly."""

from __future__ import annotations

import math

import numpy as np
import pytest
from vbc_human import HUMAN_MOTION, HumanError, HumanProfile, humanise
from vbc_mbc.encoder import encode

LVUS = [3, 1, 2, 4]


def _arc_sweeps(traj) -> list[float]:
    """The swept angle of every symbol arc, in LVU."""
    out = []
    for seg in traj.symbol_segments():
        sel = (traj.t >= seg.t0) & (traj.t <= seg.t1)
        th = np.unwrap(np.arctan2(traj.xy[sel, 1], traj.xy[sel, 0]))
        out.append(abs(th[-1] - th[0]) / (HUMAN_MOTION.lvu_length / HUMAN_MOTION.r_c))
    return out


def test_humanised_path_keeps_the_protocol() -> None:
    ideal = encode(LVUS, HUMAN_MOTION)
    human = humanise(ideal, seed=4)
    assert np.all(np.diff(human.t) > 0)
    assert [s.kind for s in human.segments] == [s.kind for s in ideal.segments]
    assert human.lvus == ideal.lvus
    # Each arc still sweeps its LVU count about the figure's centre (people err by a
    # fraction of an LVU; the figure's drift is left out here as it moves that centre).
    steady = humanise(ideal, HumanProfile(drift_m=0.0), seed=4)
    assert np.allclose(_arc_sweeps(steady), LVUS, atol=0.35)
    # Segment end points are where the path really is (the ground truth stays exact).
    for seg in human.segments:
        assert np.allclose(human.position(seg.t1), seg.end, atol=5e-3)


def test_humans_are_irregular() -> None:
    ideal = encode(LVUS, HUMAN_MOTION)
    human = humanise(ideal, seed=1)
    arcs = human.symbol_segments()
    speeds = [s.length / s.duration for s in arcs]
    assert max(speeds) / min(speeds) > 1.1  # speed varies between arcs
    radii = np.hypot(*human.xy[(human.t > arcs[0].t0) & (human.t < arcs[-1].t1)].T)
    assert radii.std() > 0.003  # arcs wobble off the circle
    pauses = [s.duration for s in human.segments if s.kind == "dwell"]
    assert len(set(np.round(pauses, 3))) > 3  # pauses differ
    p = HumanProfile()
    assert all(p.pause_corner[0] - 1e-3 <= d <= p.pause_reversal[1] + 1e-3 for d in pauses)


def test_seeded_and_reproducible() -> None:
    ideal = encode(LVUS, HUMAN_MOTION)
    a, b, c = humanise(ideal, seed=2), humanise(ideal, seed=2), humanise(ideal, seed=3)
    assert np.array_equal(a.xy, b.xy) and np.array_equal(a.t, b.t)
    assert a.t.size != c.t.size or not np.allclose(a.xy, c.xy)


def test_a_perfect_person_is_the_ideal_geometry() -> None:
    calm = HumanProfile(speed_spread=0, speed_wobble=0, radial_wobble=0, arc_error_lvu=0,
                        stroke_bow=0, tip_error=0, drift_m=0, tremor_m=0)
    human = humanise(encode(LVUS, HUMAN_MOTION), calm, seed=0)
    assert np.allclose(_arc_sweeps(human), LVUS, atol=1e-3)
    arc = human.symbol_segments()[0]
    sel = (human.t >= arc.t0) & (human.t <= arc.t1)
    assert np.allclose(np.hypot(*human.xy[sel].T), HUMAN_MOTION.r_c, atol=1e-6)
    assert math.isclose(arc.length, 3 * HUMAN_MOTION.lvu_length, rel_tol=1e-9)


def test_bad_profiles_are_rejected() -> None:
    with pytest.raises(HumanError):
        HumanProfile(speed=0.0)
    with pytest.raises(HumanError):
        HumanProfile(pause_reversal=(0.5, 0.1))
    with pytest.raises(HumanError, match="unknown"):
        HumanProfile.from_mapping({"sped": 0.3})
    with pytest.raises(HumanError):
        humanise(encode([1], HUMAN_MOTION).__class__(t=np.arange(3.0), xy=np.zeros((3, 2))))
