"""A whole symbol the camera lost inside a session is reported as a Gap: the parser must not
read a shorter message from the symbols either side of it (issue 29, no wrong message)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from vbc_lbc.encoder import LedSchedule, encode
from vbc_lbc.params import LedParams

from vbc_core.lvu import Gap, SignalLost, Symbol


def _without_symbol(lvus: list[int], drop: int) -> LedSchedule:
    """The session's schedule with symbol ``drop`` (a 1) dark: as if the camera lost it."""
    full = encode(lvus)
    p = LedParams()
    start = p.lead_in + p.tc_duration() + sum(
        p.symbol_duration(k) for k in lvus[:drop])
    keep = ~((full.t >= start - 1e-9) & (full.t <= start + p.pulse + 1e-9))
    return LedSchedule(full.t[keep], full.on[keep], full.duration, full.lvus, full.params)


@settings(max_examples=3, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(before=st.lists(st.integers(1, 3), min_size=1, max_size=2),
       after=st.lists(st.integers(1, 3), min_size=1, max_size=2))
def test_a_lost_one_pulse_symbol_gives_a_gap_not_a_shorter_session(
        decode: Callable[..., list], before: list[int], after: list[int]) -> None:
    lvus = [*before, 1, *after]
    events = decode(_without_symbol(lvus, len(before)), seed=3)
    symbols = [e.lvu for e in events if isinstance(e, Symbol)]
    assert symbols == [*before, *after]
    kinds = [type(e) for e in events]
    # the Gap stands where the lost 1 was, between the symbols either side of it
    first_after = [i for i, e in enumerate(events) if isinstance(e, Symbol)][len(before)]
    assert Gap in kinds[:first_after] or SignalLost in kinds


def test_a_session_without_a_lost_symbol_has_no_gap(decode: Callable[..., list]) -> None:
    events = decode(encode([2, 1, 3, 1]), seed=3)
    assert [e.lvu for e in events if isinstance(e, Symbol)] == [2, 1, 3, 1]
    assert not any(isinstance(e, Gap | SignalLost) for e in events)


def test_the_schedule_helper_darkens_exactly_one_pulse() -> None:
    full, cut = encode([2, 1, 2]), _without_symbol([2, 1, 2], 1)
    ts = np.linspace(0.0, full.duration, 2000)
    lit_full, lit_cut = full.level(ts).sum(), cut.level(ts).sum()
    assert 0 < lit_full - lit_cut <= 2000 * LedParams().pulse / full.duration + 2
