"""A pinhole camera like a Logitech C270: 640x480, ~60 degree horizontal field of view.

The sender's window plane is fronto-parallel at ``distance`` metres, so one metre in the
window plane is ``fx / distance`` pixels everywhere in it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import SimError


@dataclass(frozen=True)
class Camera:
    """Intrinsics of an ideal pinhole camera with square pixels and a centred principal point."""

    width: int = 640
    height: int = 480
    hfov_deg: float = 60.0

    def __post_init__(self) -> None:
        if self.width < 16 or self.height < 16:
            raise SimError(f"camera size must be at least 16x16 px, got {self.width}x{self.height}")
        if not 5.0 <= self.hfov_deg <= 150.0:
            raise SimError(f"hfov_deg must be in [5, 150], got {self.hfov_deg}")

    @property
    def fx(self) -> float:
        """Focal length in pixels (also fy)."""
        return (self.width / 2.0) / math.tan(math.radians(self.hfov_deg) / 2.0)

    @property
    def centre(self) -> tuple[float, float]:
        """Principal point (px)."""
        return (self.width / 2.0, self.height / 2.0)

    def px_per_m(self, distance: float) -> float:
        """Pixels per metre in a fronto-parallel plane at ``distance`` metres."""
        if distance <= 0:
            raise SimError(f"distance must be > 0 m, got {distance}")
        return self.fx / distance

    def view_size_m(self, distance: float) -> tuple[float, float]:
        """Width and height (m) of the visible window plane at ``distance``."""
        s = self.px_per_m(distance)
        return (self.width / s, self.height / s)
