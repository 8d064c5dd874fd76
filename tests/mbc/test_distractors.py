"""People walking right behind the sender while it signals."""

from __future__ import annotations

import pytest
from vbc_mbc.encoder import encode
from vbc_mbc.stages.pipeline import StagedDecoder
from vbc_sim.render import Scene

from vbc_core.lvu import Symbol, Toggle


def test_cross_is_found_while_a_person_passes_right_behind_the_sender() -> None:
    # The quick bench's M05 clip at 3 m, dim, 2 lanes (seed 8): a person 1.4x the window's
    # height walks right behind the sender during its opening cross, another one passes
    # close by; their blobs merge with the arm's in the search.
    scene = Scene(encode([3, 2, 1, 1, 1, 1]), distance=3.0, lighting="dim", distractors=2,
                  seed=8)
    truth = scene.ground_truth()
    cross = truth.toggles[0]
    wx = scene.window_px[0]
    behind = [c for c in scene.crossings if not c.in_front and any(
        abs(float(c.x_at(cross["t_start"] + 0.1 * k)) - wx) < c.half_width_px
        for k in range(int(10 * (cross["t_end"] - cross["t_start"]))))]
    assert len(behind) == 1, "the scene no longer has a person passing during the cross"
    dec = StagedDecoder()
    events = []
    for index, t, frame in scene.frames():
        events += dec.process(frame, t, index)
        if sum(isinstance(e, Symbol) for e in events) == 2:
            break
    opening = events[0]
    assert isinstance(opening, Toggle) and opening.info["opens"]
    # the staged decoder opens once its window has cut the cross's last stroke (pending mode)
    assert opening.frame <= cross["frame_end"] + 30
    assert opening.info["d_px"] == pytest.approx(truth.d_px, rel=0.2)
    assert [e.lvu for e in events if isinstance(e, Symbol)] == [3, 2]
