"""Timing and colour parameters of light-based communication (LBC), shared by encoder and decoder.

Why these defaults (derivation, see ``docs/protocol-lbc.md``): a camera at ``design_fps``
samples the LED every ``T = 1 / design_fps`` seconds. A state lasting ``d`` seconds holds at
least ``floor(d / T)`` samples, so ``d = 3 T`` (100 ms at 30 FPS) leaves at least two samples per
pulse and per gap even with half a frame period of timing jitter, and still one if a frame is
dropped. A run's duration is measured between the midpoints of the frames on either side of its
edges, so its error is at most one frame period plus one dropped frame (``2 T``). The decoder
tells an intra-burst gap from an inter-pulse interval (IPI) by a threshold halfway between them;
an IPI of ``4 * gap`` (400 ms) keeps both at ``>= 2.25 T`` from the threshold. The
ToggleCommunications (TC) signal uses "long" pulses six times a symbol pulse; the threshold
between short and long (350 ms) sits above two pulses run together by a lost gap (300 ms), so
neither a count of short pulses nor a lost gap can be mistaken for it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from vbc_core.params import ParamError, check_fields, param

#: OpenCV hue (0..179) ranges for the named LED colours; red wraps around 0.
NAMED_HUES: dict[str, tuple[tuple[int, int], ...]] = {
    "red": ((0, 12), (168, 179)),
    "orange": ((8, 22),),
    "yellow": ((20, 35),),
    "green": ((40, 85),),
    "cyan": ((80, 100),),
    "blue": ((100, 130),),
    "magenta": ((135, 165),),
}

#: BGR colour the renderer uses to draw each named LED (a saturated emitter colour).
NAMED_BGR: dict[str, tuple[int, int, int]] = {
    "red": (30, 30, 255),
    "orange": (0, 140, 255),
    "yellow": (0, 230, 255),
    "green": (40, 255, 40),
    "cyan": (255, 255, 0),
    "blue": (255, 60, 30),
    "magenta": (255, 40, 255),
}


#: At most this many explicit hue ranges (``hues``).
MAX_HUE_RANGES = 8


class LedParamsError(ParamError):
    """LBC parameters out of range or that cannot work together (names the key)."""


@dataclass(frozen=True)
class LedParams:
    """LBC timing (seconds) and LED colour.

    A symbol of ``k`` LVU is ``k`` pulses of ``pulse`` s separated by ``gap`` s of darkness;
    bursts are separated by ``ipi`` s of darkness. The TC signal is ``tc_pulses`` pulses of
    ``tc_pulse`` s separated by ``gap``. A session is ``lead_in`` dark, TC, IPI, symbols
    (each followed by IPI), TC, ``tail`` dark.
    """

    pulse: float = param(0.100, 0.0, 10.0, lo_open=True, unit="s")
    gap: float = param(0.100, 0.0, 10.0, lo_open=True, unit="s")
    ipi: float = param(0.400, 0.0, 30.0, lo_open=True, unit="s")
    tc_pulse: float = param(0.600, 0.0, 30.0, lo_open=True, unit="s")
    tc_pulses: int = param(2, 1, 10)
    lead_in: float = param(0.400, 0.0, 60.0, unit="s")
    tail: float = param(0.400, 0.0, 60.0, unit="s")
    color: str = param("red", choices=tuple(NAMED_HUES))
    #: Explicit hue ranges (OpenCV 0..179) overriding ``color``'s; empty means use ``color``.
    #: At most :data:`MAX_HUE_RANGES` ``(lo, hi)`` pairs, checked by ``__post_init__``.
    hues: tuple[tuple[int, int], ...] = ()
    #: Frame rate the defaults were derived for (documentation and the rate check).
    design_fps: float = param(30.0, 1.0, 1000.0, unit="Hz")

    def __post_init__(self) -> None:
        check_fields(self, LedParamsError, "LED parameter")
        object.__setattr__(self, "hues", _check_hues(self.hues))
        if self.ipi <= self.gap:
            raise LedParamsError(f"LED parameter ipi ({self.ipi} s) must exceed gap "
                                 f"({self.gap} s)", "ipi")
        if self.tc_pulse <= self.pulse:
            raise LedParamsError(
                f"LED parameter tc_pulse ({self.tc_pulse} s) must be longer than pulse "
                f"({self.pulse} s)", "tc_pulse")

    @property
    def hue_ranges(self) -> tuple[tuple[int, int], ...]:
        """The OpenCV hue ranges the decoder accepts as the LED's colour."""
        return tuple(self.hues) if self.hues else NAMED_HUES[self.color]

    @property
    def bgr(self) -> tuple[int, int, int]:
        """A BGR colour for drawing this LED (named colours only; else the first hue's)."""
        if not self.hues and self.color in NAMED_BGR:
            return NAMED_BGR[self.color]
        import colorsys

        lo, hi = self.hue_ranges[0]
        r, g, b = colorsys.hsv_to_rgb(((lo + hi) / 2.0) / 180.0, 0.9, 1.0)
        return (int(255 * b), int(255 * g), int(255 * r))

    # -- thresholds the decoder uses (halfway between the classes it separates) ------------

    @property
    def off_threshold(self) -> float:
        """A dark run at least this long ends a burst (IPI); shorter ones are gaps."""
        return 0.5 * (self.gap + self.ipi)

    @property
    def on_threshold(self) -> float:
        """A lit run at least this long is a TC pulse; shorter ones are symbol pulses."""
        return 0.5 * (self.pulse + self.tc_pulse)

    # -- rates -----------------------------------------------------------------------------

    def symbol_duration(self, k: int) -> float:
        """Seconds one symbol of ``k`` LVU takes on the wire, its trailing IPI included."""
        return k * self.pulse + (k - 1) * self.gap + self.ipi

    def tc_duration(self) -> float:
        """Seconds the TC signal takes, its trailing IPI included."""
        return self.tc_pulses * self.tc_pulse + (self.tc_pulses - 1) * self.gap + self.ipi

    def lvu_per_second(self, mean_lvu: float = 1.0) -> float:
        """Information rate in LVU/s for symbols of ``mean_lvu`` LVU on average."""
        if mean_lvu <= 0:
            raise LedParamsError(f"mean_lvu must be > 0, got {mean_lvu!r}")
        per_symbol = mean_lvu * (self.pulse + self.gap) - self.gap + self.ipi
        return mean_lvu / per_symbol

    def min_samples(self, fps: float | None = None) -> int:
        """Fewest frames any pulse or gap is guaranteed at ``fps`` (instantaneous sampling)."""
        rate = self.design_fps if fps is None else fps
        shortest = min(self.pulse, self.gap)
        return int(shortest * rate + 1e-9)

    def to_dict(self) -> dict:
        """Plain-dict form (for ``--config`` defaults and reports)."""
        out = asdict(self)
        out["hues"] = [list(h) for h in self.hues]
        return out

    @classmethod
    def from_options(cls, **options: object) -> LedParams:
        """Build from keyword options, ignoring ``None`` values (``hues`` may be lists)."""
        clean = {k: v for k, v in options.items() if v is not None}
        unknown = set(clean) - set(cls.__dataclass_fields__)
        if unknown:
            raise LedParamsError(f"unknown LED parameter(s): {', '.join(sorted(unknown))}",
                                 sorted(unknown)[0])
        return cls(**clean)  # type: ignore[arg-type]


def _check_hues(hues: Any) -> tuple[tuple[int, int], ...]:
    """``hues`` as a tuple of ``(lo, hi)`` integer pairs with 0 <= lo <= hi <= 179."""
    what = (f"LED parameter hues must be a list of at most {MAX_HUE_RANGES} [lo, hi] "
            "integer pairs within 0..179")
    if not isinstance(hues, (list, tuple)) or len(hues) > MAX_HUE_RANGES:
        raise LedParamsError(f"{what}, got {type(hues).__name__}", "hues")
    out = []
    for pair in hues:
        if (not isinstance(pair, (list, tuple)) or len(pair) != 2
                or not all(isinstance(x, int) and not isinstance(x, bool) for x in pair)):
            raise LedParamsError(f"{what}, got an item {str(pair)[:30]}", "hues")
        lo, hi = pair
        if not 0 <= lo <= hi <= 179:
            raise LedParamsError(f"hue range ({lo}, {hi}) is not within 0..179", "hues")
        out.append((lo, hi))
    return tuple(out)
