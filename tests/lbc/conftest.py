"""Shared helpers for the LBC decoder tests: render a schedule on a small noisy frame, decode it.

Fixtures that return the helper, so every test file decodes clips the same way.
"""

from __future__ import annotations

from collections.abc import Callable

import pytest
from vbc_lbc.decoder import LbcDecoder
from vbc_lbc.encoder import LedSchedule
from vbc_lbc.params import LedParams
from vbc_lbc.render import render_clip

from vbc_core.lvu import Symbol

#: A small frame with the LED in its centre: fast to render, big enough for the decoder.
SMALL = {"size": (160, 120), "led_center": (80.0, 60.0)}


def decode_clip(schedule: LedSchedule, params: LedParams | None = None, **render_opts) -> list:
    """Every event the decoder reports for ``schedule`` rendered with ``render_opts`` (on the
    small frame, noise 3 unless overridden), including what ``finish()`` flushes."""
    decoder = LbcDecoder(params)
    opts = {**SMALL, "noise": 3.0, **render_opts}
    events = []
    for index, t, frame in render_clip(schedule, **opts):
        events.extend(decoder.process(frame, t, index))
    return events + decoder.finish()


def event_kinds(events: list) -> list:
    """Symbols as their LVU, other events by class name: one comparable list."""
    return [e.lvu if isinstance(e, Symbol) else type(e).__name__ for e in events]


@pytest.fixture
def decode() -> Callable[..., list]:
    return decode_clip


@pytest.fixture
def kinds() -> Callable[[list], list]:
    return event_kinds
