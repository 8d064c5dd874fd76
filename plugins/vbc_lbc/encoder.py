"""LVU stream -> LED schedule: a piecewise-constant on/off signal over time.

One session is ``lead_in`` dark, the TC signal, then each symbol as a burst of ``k`` pulses,
every burst (TC included) followed by the IPI, then the closing TC and ``tail`` dark. The
schedule is stored as its transitions (``t[i]``, ``on[i]``: from ``t[i]`` the LED is ``on[i]``)
and ends at ``duration`` with the LED off; that is exactly what ``write_csv`` writes (header
``t,on``) and what the LED actuator loads.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .params import LedParams


class LedScheduleError(ValueError):
    """A schedule or LVU list that cannot be encoded or read (bad CSV, LVU < 1...)."""


@dataclass(frozen=True)
class LedSchedule:
    """Transitions of the LED: from ``t[i]`` (s) on it is ``on[i]`` (0/1), until ``duration``.

    ``t`` is strictly increasing, starts at 0 and ``on`` alternates; after ``duration`` the
    LED is off. ``lvus`` are the symbols it carries (empty if read from a CSV).
    """

    t: np.ndarray
    on: np.ndarray
    duration: float
    lvus: tuple[int, ...] = ()
    params: LedParams | None = None

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=np.float64)
        on = np.asarray(self.on, dtype=np.uint8)
        if t.ndim != 1 or t.shape != on.shape or t.size == 0:
            raise LedScheduleError("a schedule needs matching, non-empty 1-D t and on arrays")
        if abs(t[0]) > 1e-9:
            raise LedScheduleError(f"a schedule starts at t=0, got t[0]={t[0]}")
        if np.any(np.diff(t) <= 0):
            raise LedScheduleError("schedule times must be strictly increasing")
        if np.any(on > 1):
            raise LedScheduleError("schedule levels must be 0 or 1")
        if self.duration < t[-1]:
            raise LedScheduleError(f"duration {self.duration} ends before the last transition")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "on", on)

    # -- sampling --------------------------------------------------------------------------

    def level(self, times: np.ndarray | float) -> np.ndarray:
        """LED level (0/1) at each time; 0 before 0 and from ``duration`` on."""
        ts = np.atleast_1d(np.asarray(times, dtype=np.float64))
        idx = np.searchsorted(self.t, ts, side="right") - 1
        out = np.where(idx >= 0, self.on[np.clip(idx, 0, None)], 0).astype(np.uint8)
        out[ts >= self.duration] = 0
        return out

    def _on_time_before(self, ts: np.ndarray) -> np.ndarray:
        """Cumulative seconds the LED has been on from 0 up to each time in ``ts``."""
        edges = np.append(self.t, self.duration)
        seg = np.diff(edges) * self.on
        cum = np.concatenate(([0.0], np.cumsum(seg)))
        clipped = np.clip(ts, 0.0, self.duration)
        idx = np.clip(np.searchsorted(edges, clipped, side="right") - 1, 0, len(self.t) - 1)
        return cum[idx] + (clipped - edges[idx]) * self.on[idx]

    def on_fraction(self, t_start: np.ndarray | float, t_end: np.ndarray | float) -> np.ndarray:
        """Fraction of ``[t_start, t_end]`` the LED is on: what a camera exposure integrates."""
        a = np.atleast_1d(np.asarray(t_start, dtype=np.float64))
        b = np.atleast_1d(np.asarray(t_end, dtype=np.float64))
        width = b - a
        frac = (self._on_time_before(b) - self._on_time_before(a)) / np.where(width > 0, width, 1)
        return np.where(width > 0, frac, self.level(b).astype(np.float64))

    # -- I/O -------------------------------------------------------------------------------

    def rows(self) -> list[tuple[float, int]]:
        """The CSV rows: every transition, then ``(duration, 0)`` (the LED off at the end)."""
        out = [(float(t), int(v)) for t, v in zip(self.t, self.on, strict=True)]
        if self.duration > self.t[-1] or self.on[-1] != 0:
            out.append((float(self.duration), 0))
        return out

    def write_csv(self, path: str | Path) -> Path:
        """Write the schedule as CSV with header exactly ``t,on`` (seconds; 0/1)."""
        p = Path(path)
        with p.open("w", newline="") as fh:
            fh.write("t,on\n")
            for t, v in self.rows():
                fh.write(f"{t:.6f},{v}\n")
        return p

    def steps(self) -> list[tuple[int, float]]:
        """``(level, seconds)`` steps in order: what the firmware executes."""
        edges = np.append(self.t, self.duration)
        return [
            (int(v), float(d)) for v, d in zip(self.on, np.diff(edges), strict=True) if d > 0
        ]

    def summary(self) -> dict:
        """Facts about the schedule: duration, pulses, LVU, and the rate in LVU/s."""
        pulses = int(np.count_nonzero(self.on))
        lvu_total = int(sum(self.lvus))
        out: dict = {
            "duration_s": round(float(self.duration), 6),
            "transitions": int(len(self.t)),
            "pulses": pulses,
            "symbols": len(self.lvus),
            "lvu": lvu_total,
        }
        if self.params is not None:
            body = sum(self.params.symbol_duration(k) for k in self.lvus)
            out["lvu_per_s"] = round(lvu_total / body, 4) if body > 0 else 0.0
            out["lvu_per_s_with_tc"] = (
                round(lvu_total / self.duration, 4) if self.duration > 0 else 0.0
            )
        return out


def _check_lvus(lvus: Iterable[int]) -> tuple[int, ...]:
    out = []
    for k in lvus:
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 1:
            raise LedScheduleError(f"a symbol is a whole number >= 1 of LVU, got {k!r}")
        out.append(int(k))
    return tuple(out)


def encode(lvus: Iterable[int], params: LedParams | None = None, **options: object) -> LedSchedule:
    """The LED schedule of one session carrying ``lvus`` (TC, bursts, TC).

    ``options`` are :class:`LedParams` fields, for callers that pass plugin options through.
    """
    if params is None:
        params = LedParams.from_options(**options)
    elif options:
        raise LedScheduleError("give either params or LedParams options, not both")
    symbols = _check_lvus(lvus)
    t: list[float] = [0.0]
    on: list[int] = [0]
    now = params.lead_in

    def burst(count: int, width: float) -> None:
        nonlocal now
        for i in range(count):
            if i:
                now += params.gap
            t.append(now)
            on.append(1)
            now += width
            t.append(now)
            on.append(0)
        now += params.ipi

    burst(params.tc_pulses, params.tc_pulse)
    for k in symbols:
        burst(k, params.pulse)
    burst(params.tc_pulses, params.tc_pulse)
    duration = now - params.ipi + max(params.tail, 0.0)
    if params.lead_in == 0.0:  # the first pulse starts at 0: drop the zero-length dark step
        t, on = t[1:], on[1:]
    return LedSchedule(np.array(t), np.array(on), duration, symbols, params)


def read_led_schedule_csv(path: str | Path) -> LedSchedule:
    """Read a ``t,on`` CSV (as ``write_csv`` writes) back into a :class:`LedSchedule`.

    Repeated levels are merged; the last row's time is the duration (its level must be 0).
    """
    p = Path(path)
    try:
        with p.open(newline="") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            if header is None or [h.strip() for h in header] != ["t", "on"]:
                raise LedScheduleError(f"{p}: header must be exactly 't,on', got {header!r}")
            rows: list[tuple[float, int]] = []
            for lineno, row in enumerate(reader, start=2):
                if not row or all(not c.strip() for c in row):
                    continue
                if len(row) != 2:
                    raise LedScheduleError(f"{p}:{lineno}: expected 2 columns, got {len(row)}")
                try:
                    tv, ov = float(row[0]), int(row[1])
                except ValueError as exc:
                    raise LedScheduleError(f"{p}:{lineno}: not a number: {exc}") from None
                if not math.isfinite(tv) or ov not in (0, 1):
                    raise LedScheduleError(f"{p}:{lineno}: need finite t and on in {{0,1}}")
                rows.append((tv, ov))
    except OSError as exc:
        raise LedScheduleError(f"cannot read LED schedule {p}: {exc.strerror}") from None
    if len(rows) < 1:
        raise LedScheduleError(f"{p}: no rows")
    times = np.array([r[0] for r in rows])
    levels = np.array([r[1] for r in rows], dtype=np.uint8)
    if np.any(np.diff(times) < 0):
        raise LedScheduleError(f"{p}: times must be non-decreasing")
    if times[0] != 0.0:
        raise LedScheduleError(f"{p}: the first row must be at t=0, got {times[0]}")
    duration = float(times[-1])
    if len(rows) > 1 and levels[-1] != 0:
        raise LedScheduleError(f"{p}: the last row ends the schedule and must have on=0")
    # drop zero-length steps (a later row at the same time wins), then merge repeated levels
    keep = np.append(np.diff(times) > 0, True)
    times, levels = times[keep], levels[keep]
    if len(times) > 1:
        times, levels = times[:-1], levels[:-1]
    change = np.concatenate(([True], levels[1:] != levels[:-1]))
    return LedSchedule(times[change], levels[change], duration)
