"""The simulator's exception type, so callers (the CLI) can report bad options in one line."""

from __future__ import annotations

from vbc_core.params import ParamError


class SimError(ParamError):
    """A simulator option or input is invalid (unknown lighting, unreadable background...)."""
