"""The light decoder's brightness thresholds, set from the video itself (no hand-set levels).

Pure state, no image code: the decoder measures, these classes decide.

* :class:`SceneLevel` — before any LED is known (search mode): a light's core is what stands
  ``margin`` grey levels above the scene's own bright level (a high percentile of the frame's
  brightest channel, smoothed over frames), never above ``ceiling`` (a blown-out core, the
  classic ``core_v``) nor below ``floor``. In a bright room that is the ceiling, as before;
  in a dim one (the simulator's dim preset scales the whole image, emitters included, so a
  red LED's centre tops out near 155-180 where the ceiling is 230) it follows the room down.
* :class:`LedLevels` — one light's own on and off levels: the peak brightness of its core in
  the frames it is lit, and the brightest pixel where it sits in the frames it is dark; its
  threshold is their midpoint once they are ``min_contrast`` apart: the scene's threshold
  would sit at its very peak (149 against peaks of 135-162 for an LED moving on an arm at
  2 m, dim), its core shrinks to a few pixels, and so does the reach the tracker allows it
  (12 core radii): it was lost between two pulses. A saturating LED's threshold sits three
  quarters of the way up (the ceiling in a bright room, where a midpoint of 215-225 took a
  moving arm's white bolt heads, lit red by the LED's bloom, for the LED in front of a red
  wall at 2 m; well under it in a dim room, where an LED that saturated in its TC and dimmed
  after it was lost under the ceiling). Until calibrated, the scene's threshold. The levels
  follow the light over the session (exponential averages), so a light that dims or
  brightens as it moves, or a room whose exposure changes, keeps its threshold in the middle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: How far up from its off level towards its on level a saturating light's threshold sits
#: over a bright background (an off level of _BRIGHT_OFF of the ceiling or more); over a dark
#: one (_DARK_OFF of it or less) halfway, as for any light; in between, in proportion.
_SATURATED_UP = 0.75
_DARK_OFF = 0.35
_BRIGHT_OFF = 0.7


class LevelError(ValueError):
    """Bad level settings (floor above ceiling, a smoothing factor outside (0, 1])."""


def _check(floor: float, ceiling: float, alpha: float) -> None:
    if not (0.0 <= floor <= ceiling <= 255.0):
        raise LevelError(f"need 0 <= floor <= ceiling <= 255, got {floor}, {ceiling}")
    if not (0.0 < alpha <= 1.0):
        raise LevelError(f"the smoothing factor must be in (0, 1], got {alpha}")


@dataclass
class SceneLevel:
    """The search-mode core threshold: the scene's bright level plus ``margin``."""

    floor: float
    ceiling: float
    margin: float = 8.0
    alpha: float = 0.2
    level: float | None = None

    def __post_init__(self) -> None:
        _check(self.floor, self.ceiling, self.alpha)

    def update(self, bright: float) -> float:
        """Feed one frame's bright level (e.g. its 99.9th percentile of V); the threshold."""
        if not math.isfinite(bright):
            return self.threshold
        self.level = bright if self.level is None else (
            self.level + self.alpha * (bright - self.level))
        return self.threshold

    @property
    def threshold(self) -> float:
        if self.level is None:
            return self.ceiling
        return min(self.ceiling, max(self.floor, self.level + self.margin))


@dataclass
class LedLevels:
    """One light's on / off brightness and the threshold halfway between them."""

    floor: float
    ceiling: float
    min_contrast: float = 16.0
    alpha: float = 0.2
    on: float | None = None
    off: float | None = None

    def __post_init__(self) -> None:
        _check(self.floor, self.ceiling, self.alpha)

    def seen(self, lit: bool, peak: float) -> None:
        """Feed the light's peak brightness in a frame it was ``lit`` (or dark) in."""
        if not math.isfinite(peak):
            return
        old = self.on if lit else self.off
        new = peak if old is None else old + self.alpha * (peak - old)
        if lit:
            self.on = new
        else:
            self.off = new

    @property
    def calibrated(self) -> bool:
        """Whether both levels are known and far enough apart to put a threshold between."""
        return (self.on is not None and self.off is not None
                and self.on - self.off >= self.min_contrast)

    def threshold(self, scene: float) -> float:
        """The light's core threshold: halfway between its on and off levels, three quarters
        of the way up for a saturating light (on level at the ceiling), at most the ceiling;
        ``scene`` (the scene's threshold) until calibrated."""
        level = scene
        if self.calibrated:
            assert self.on is not None and self.off is not None
            # halfway between its on and off levels; for a saturating light (its true peak
            # unknown) three quarters of the way up from its off level, at most the ceiling:
            # in a bright room (off 180-200) that is the ceiling, the blown-out-core test
            # that keeps the arm's white bolt heads, lit by the LED's bloom, from passing for
            # it (a midpoint of 215-225 took them for the LED in front of a red wall at 2 m);
            # in a dim one it sits well under the ceiling, so an LED that saturated in its
            # TC and dims or turns away after it is still seen (its peaks fall under the
            # ceiling; at the ceiling every symbol would be lost)
            span = self.on - self.off
            up = 0.5
            if self.on >= self.ceiling:
                # (from halfway over a dark background to 3/4 over a bright one)
                lo, hi = _DARK_OFF * self.ceiling, _BRIGHT_OFF * self.ceiling
                up += (_SATURATED_UP - 0.5) * min(1.0, max(0.0, (self.off - lo) / (hi - lo)))
            level = self.off + up * span
        return min(self.ceiling, max(self.floor, level))
