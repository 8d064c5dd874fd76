"""A camera that freezes mid-session (the stream repeats its last frame, as a stalled driver
does), read by the staged decoder: the session is released after ``lost_timeout`` with a
SignalLost, what was decoded before is kept, an arc the freeze cut is a Gap, and the closing
cross seen after the release opens nothing (``release_memory_seconds``). In this folder for
its rendered ``session_clip`` (2, 1 at 1.5 m).
"""

from __future__ import annotations

import pytest
from vbc_mbc.stages.config import StagedConfig
from vbc_mbc.stages.pipeline import StagedDecoder

from vbc_core.lvu import Gap, SignalLost, Symbol, Toggle


def decode_frozen(clip, start: int, seconds: float) -> list:
    """The clip's frames, those from ``start`` for ``seconds`` replaced by frame ``start``."""
    n = round(seconds * 30)
    still = clip.grey[start][2]
    dec = StagedDecoder()
    events: list = []
    for i, t, frame in clip.grey:
        events += dec.process(still if start <= i < start + n else frame, t, i)
    return events + dec.finish()


@pytest.mark.parametrize("where", [
    pytest.param("mid-arc", marks=pytest.mark.xfail(strict=True, reason=(
        "session 34, open: the staged reader gives no Gap for the arc the freeze cut"))),
    pytest.param("after the first symbol", marks=pytest.mark.xfail(strict=True, reason=(
        "session 34, open: released by the freeze, the staged decoder keeps no symbol of "
        "the session (its first symbol was read before the freeze)")))])
def test_a_frozen_camera_releases_the_session_and_keeps_what_was_read(session_clip, where):
    first, second = session_clip.truth.shifts
    start = (first["frame_start"] + first["frame_end"]) // 2 if where == "mid-arc" \
        else first["frame_end"] + 2
    events = decode_frozen(session_clip, start, 4.0)
    opens = [e for e in events if isinstance(e, Toggle) and e.info.get("opens")]
    assert len(opens) == 1  # the closing cross, seen after the release, opens nothing
    lost = [e for e in events if isinstance(e, SignalLost)]
    assert len(lost) == 1 and "no motion" in lost[0].reason
    timeout = StagedConfig().window.lost_timeout
    t0 = session_clip.grey[start][1]  # the staged decoder's SignalLost carries its time
    # counted from the last motion the window saw, up to a rest before the freeze
    assert t0 + timeout - 0.5 <= lost[0].t <= t0 + timeout + 1.0
    read = [e.lvu for e in events if isinstance(e, Symbol)]
    if where == "mid-arc":  # the cut arc is not read as a symbol
        assert read == [] and any(isinstance(e, Gap) and "froze" in e.reason for e in events)
    else:
        assert read == [first["lvu"]]
    assert not any(isinstance(e, Toggle) and e.info.get("opens") is False for e in events)
