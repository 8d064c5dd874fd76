"""Which hypotheses get one of the ``probe_max`` probes (``ProbeSet.propose``).

At 1 m with people behind the sender, the sender's pair of cross strokes was refused twice
on the dev clips: once because three small pairs (d 2.5-6 px, a passer-by's pieces) held
every probe, once because a probe sized for a stride (d 137 px) was near it and counted as
"looking there already". Both through the public ``propose``, on blank frames (no probe
sees a cross; only who gets a window is tested).
"""

from __future__ import annotations

import numpy as np
from vbc_mbc.stages.config import SearchConfig, WindowConfig
from vbc_mbc.stages.frames import FrameBuffer
from vbc_mbc.stages.probes import Hypothesis, ProbeSet

SHAPE = (240, 320)


def _hyp(centre: tuple[float, float], d: float, track: int) -> Hypothesis:
    return Hypothesis(centre=centre, d=d, first=5, count=2, t_start=0.1, t_end=0.5,
                      frame_start=3, track_id=track, size=4.0)


def _setup(max_probes: int = 3) -> tuple[ProbeSet, FrameBuffer]:
    cfg = SearchConfig(probe_max=max_probes)
    buffer = FrameBuffer(40)
    for i in range(20):
        buffer.push(i, i / 30.0, np.full(SHAPE, 90, np.uint8))
    return ProbeSet(cfg, WindowConfig(), cfg.cross_params()), buffer


def _propose(probes: ProbeSet, buffer: FrameBuffer, hyp: Hypothesis) -> bool:
    return probes.propose(hyp, 19 / 30.0, 1 / 30.0, SHAPE, buffer.since)


def test_a_probe_sized_for_a_stride_does_not_cover_the_senders_cross():
    probes, buffer = _setup()
    assert _propose(probes, buffer, _hyp((160.0, 120.0), 120.0, 1))
    # the sender's pair, a stroke from the big probe's centre: a cross of its own size
    assert _propose(probes, buffer, _hyp((175.0, 120.0), 10.0, 2))
    # but the same cross again (d within probe_length_ratio) is looked for already
    assert not _propose(probes, buffer, _hyp((178.0, 122.0), 12.0, 3))
    assert [p.hyp.track_id for p in probes.probes] == [1, 2]


def test_small_pairs_holding_every_probe_give_way_to_a_larger_one():
    probes, buffer = _setup(max_probes=3)
    small = [((40.0, 40.0), 2.5), ((280.0, 40.0), 6.0), ((40.0, 200.0), 6.0)]
    for k, (centre, d) in enumerate(small, start=1):
        assert _propose(probes, buffer, _hyp(centre, d, k))
    # the sender's pair (d 17.5) takes the smallest one's place
    assert _propose(probes, buffer, _hyp((160.0, 120.0), 17.5, 9))
    assert sorted(p.hyp.track_id for p in probes.probes) == [2, 3, 9]
    # one not probe_larger times the smallest left is refused: the probes stay as they are
    cfg = SearchConfig()
    d = 0.95 * cfg.probe_larger * 6.0
    assert not _propose(probes, buffer, _hyp((280.0, 200.0), d, 10))
    assert sorted(p.hyp.track_id for p in probes.probes) == [2, 3, 9]
