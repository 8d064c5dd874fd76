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


@pytest.fixture(scope="module")
def frozen(session_clip):
    """``where`` -> (freeze start frame, events) of the clip frozen 4 s there: "mid-arc"
    (inside the first symbol's arc) or "after" (just after it). Each decoded once."""
    first = session_clip.truth.shifts[0]
    starts = {"mid-arc": (first["frame_start"] + first["frame_end"]) // 2,
              "after": first["frame_end"] + 2}
    runs: dict[str, tuple[int, list]] = {}

    def get(where: str) -> tuple[int, list]:
        if where not in runs:
            runs[where] = (starts[where], decode_frozen(session_clip, starts[where], 4.0))
        return runs[where]
    return get


@pytest.mark.parametrize("where", ["mid-arc", "after"])
def test_a_frozen_camera_releases_the_session(session_clip, frozen, where):
    start, events = frozen(where)
    opens = [e for e in events if isinstance(e, Toggle) and e.info.get("opens")]
    assert len(opens) == 1  # the closing cross, seen after the release, opens nothing
    lost = [e for e in events if isinstance(e, SignalLost)]
    assert len(lost) == 1 and "no motion" in lost[0].reason
    timeout = StagedConfig().window.lost_timeout
    t0 = session_clip.grey[start][1]  # the staged decoder's SignalLost carries its time
    # counted from the last motion the window saw, up to a rest before the freeze
    assert t0 + timeout - 0.5 <= lost[0].t <= t0 + timeout + 1.0
    assert not any(isinstance(e, Toggle) and e.info.get("opens") is False for e in events)
    if where == "mid-arc":  # the cut arc is not read as a symbol
        assert not any(isinstance(e, Symbol) for e in events)


@pytest.mark.xfail(strict=True, reason=(
        "session 34, open: the staged reader gives no Gap for the arc the freeze cut (its "
        "only Gap says the stream ended inside an arc)"))
def test_the_arc_a_freeze_cuts_is_a_gap(frozen):
    _, events = frozen("mid-arc")
    assert any(isinstance(e, Gap) and "froze" in e.reason for e in events)


@pytest.mark.xfail(strict=True, reason=(
        "session 34, open: released by the freeze, the staged decoder keeps no symbol of "
        "the session (its first symbol was read before the freeze)"))
def test_a_symbol_read_before_the_freeze_is_kept(session_clip, frozen):
    _, events = frozen("after")
    read = [e.lvu for e in events if isinstance(e, Symbol)]
    assert read == [session_clip.truth.shifts[0]["lvu"]]
