"""The plugin's one exception type, so callers (the vbc CLI) can report bad input in a line."""

from __future__ import annotations


class HumanError(ValueError):
    """Bad input to the human modality (an option out of range, an unusable path)."""
