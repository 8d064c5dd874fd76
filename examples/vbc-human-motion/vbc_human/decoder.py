"""The human decoder: frames -> LVU events, measuring symbols as the angle swept.

A person's speed varies within and between arcs, arcs wobble off the circle, pauses come at
reversals and the arm and body move too, so the robot decoder's "summed flow magnitude" is
the wrong measure. This decoder tracks the held marker (:mod:`vbc_human.tracker`), finds
the ToggleCommunications cross in the track's sequence of straight runs (down, left, right,
down, up, right, left) and checks its geometry (the four returns meet at one centre, the four
tips lie one stroke length away in the right directions). The cross calibrates the circle's
centre and its radius (``d / alpha``). A symbol is then the angle the marker sweeps about
that centre between two reversals, counted only while the marker is on the circle (outside
``gate_radius``) and moving along it rather than across it; one LVU is
``lvu_length / r_c`` radians. That is independent of speed, pauses and radial wobble.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from vbc_core.lvu import LVUEvent, SignalLost, Symbol, Toggle

from .errors import HumanError
from .params import HUMAN_MOTION, lvu_angle
from .tracker import MarkerTracker

log = logging.getLogger(__name__)

CHANNEL = "human"

#: The cross's seven strokes in image directions (y down): D L R D U R L.
_CROSS = ("D", "L", "R", "D", "U", "R", "L")
_AXIS = {"R": (1.0, 0.0), "U": (0.0, -1.0), "L": (-1.0, 0.0), "D": (0.0, 1.0)}


@dataclass(frozen=True)
class HumanDecoderConfig:
    """Every decoder parameter (``--config`` may set them); defaults fit the guide's sender."""

    #: The protocol's cross stroke as a fraction of the radius, and one LVU's angle (rad).
    alpha: float = HUMAN_MOTION.alpha
    lvu_angle: float = lvu_angle(HUMAN_MOTION)
    #: Marker colour: OpenCV hue range (0-180) and minimum saturation / value.
    hue: tuple[int, int] = (5, 25)
    min_saturation: int = 150
    min_value: int = 50
    #: Velocity baseline (frames) and the speed (px/frame) below which the marker is at rest.
    baseline: int = 3
    min_speed_px: float = 0.2
    #: A rest of more than this many frames ends a run even if the direction is the same.
    pause_frames: int = 4
    #: Shortest cross stroke accepted (px) and the cross's geometric tolerance (fraction of d).
    min_stroke_px: float = 2.5
    #: Runs shorter than this fraction of the recent runs' median length are twitches.
    twitch_fraction: float = 0.3
    cross_tolerance: float = 0.5
    #: Longest time a cross may take (s).
    max_cross_s: float = 15.0
    #: Angle counts only outside this fraction of the radius ...
    gate_radius: float = 0.55
    #: ... and while the motion along the circle is at least this fraction of that across it.
    tangential_ratio: float = 1.5
    #: A reversal is declared once the angle came back this many LVU from its extreme.
    reversal_lvu: float = 0.4
    #: The marker may go unseen this long inside a session before it is lost (s).
    lost_after_s: float = 2.5
    #: A session longer than this is abandoned (s).
    max_session_s: float = 240.0

    def __post_init__(self) -> None:
        if not 0.0 < self.alpha < 1.0 or self.lvu_angle <= 0:
            raise HumanError("alpha must be in (0, 1) and lvu_angle > 0")
        if self.baseline < 1 or self.min_speed_px <= 0 or self.min_stroke_px <= 0:
            raise HumanError("baseline must be >= 1, min_speed_px and min_stroke_px > 0")
        if not 0.0 < self.cross_tolerance < 1.0 or not 0.0 < self.gate_radius < 1.0:
            raise HumanError("cross_tolerance and gate_radius must be in (0, 1)")
        if not 0.0 < self.reversal_lvu < 1.0:
            raise HumanError(f"reversal_lvu must be in (0, 1), got {self.reversal_lvu}")
        if self.lost_after_s <= 0 or self.max_session_s <= 0 or self.max_cross_s <= 0:
            raise HumanError("lost_after_s, max_cross_s and max_session_s must be > 0")

    @classmethod
    def from_mapping(cls, options: Mapping[str, Any] | None) -> HumanDecoderConfig:
        """Build from a config mapping; unknown keys are a :class:`HumanError`."""
        opts = dict(options or {})
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(opts) - names)
        if unknown:
            raise HumanError(f"unknown human decoder option(s): {', '.join(unknown)}")
        if "hue" in opts:
            opts["hue"] = tuple(int(v) for v in opts["hue"])
        try:
            return cls(**opts)
        except TypeError as exc:
            raise HumanError(f"bad human decoder option: {exc}") from exc

    def to_dict(self) -> dict[str, Any]:
        """The fields as a plain dict (TOML/JSON friendly)."""
        out = dataclasses.asdict(self)
        out["hue"] = list(self.hue)
        return out


@dataclass
class _Run:
    """A stretch of the track moving in one of four directions."""

    label: str
    f0: int
    f1: int
    t0: float
    t1: float
    start: np.ndarray
    end: np.ndarray

    @property
    def disp(self) -> np.ndarray:
        return self.end - self.start


@dataclass(frozen=True)
class Cross:
    """A validated ToggleCommunications cross: centre and stroke length in pixels."""

    centre: tuple[float, float]
    d_px: float
    frame_start: int
    frame_end: int
    t_start: float
    t_end: float


def find_cross(runs: list[_Run], cfg: HumanDecoderConfig) -> Cross | None:
    """The cross formed by the last seven runs, if their order and geometry fit."""
    if len(runs) < 7:
        return None
    last = runs[-7:]
    if tuple(r.label for r in last) != _CROSS:
        return None
    if last[-1].t1 - last[0].t0 > cfg.max_cross_s:
        return None
    lengths = np.array([float(np.hypot(*r.disp)) for r in last])
    # The first stroke may have merged with the move that led to the top tip (the lead-out
    # goes down too): it only has to be long enough, and the top tip is not checked.
    d = float(np.median(lengths[1:]))
    if d < cfg.min_stroke_px or lengths.min() < 0.35 * d or lengths[1:].max() > 1.8 * d:
        return None
    for r, n in zip(last, lengths, strict=True):
        if float(np.dot(r.disp, _AXIS[r.label])) < math.cos(math.radians(35)) * n:
            return None
    centres = np.array([last[i].end for i in (0, 2, 4, 6)])
    c = centres.mean(axis=0)
    tol = cfg.cross_tolerance * d
    if np.max(np.hypot(*(centres - c).T)) > tol:
        return None
    tips = {"L": last[1].end, "D": last[3].end, "R": last[5].end}
    for label, tip in tips.items():
        if float(np.hypot(*(tip - (c + d * np.array(_AXIS[label]))))) > tol:
            return None
    # The left and right tips straddle the centre horizontally; every return marks it.
    centre = np.array([0.5 * (c[0] + 0.5 * (tips["L"][0] + tips["R"][0])), c[1]])
    return Cross((float(centre[0]), float(centre[1])), d, last[0].f0, last[-1].f1,
                 last[0].t0, last[-1].t1)


def _merge_same(runs: list[_Run]) -> list[_Run]:
    """Adjacent runs in the same direction merged into one."""
    out: list[_Run] = []
    for r in runs:
        if out and out[-1].label == r.label:
            prev = out[-1]
            out[-1] = _Run(r.label, prev.f0, r.f1, prev.t0, r.t1, prev.start, r.end)
        else:
            out.append(r)
    return out


class HumanDecoder:
    """A :class:`vbc_core.interfaces.Decoder` for the ``human`` modality."""

    channel = CHANNEL

    def __init__(self, config: HumanDecoderConfig | None = None, *, fps: float = 30.0,
                 width: int = 640, height: int = 480) -> None:
        if fps <= 0 or width <= 0 or height <= 0:
            raise HumanError(f"bad stream geometry: fps={fps}, {width}x{height}")
        self.cfg = config or HumanDecoderConfig()
        self.fps, self.width, self.height = float(fps), int(width), int(height)
        self.tracker = MarkerTracker(width, height, hue=self.cfg.hue,
                                     min_saturation=self.cfg.min_saturation,
                                     min_value=self.cfg.min_value,
                                     window_px=max(12.0, 0.07 * width))
        self._track: list[tuple[int, float, np.ndarray]] = []
        self._runs: list[_Run] = []
        self._unseen_since: float | None = None
        self.cross: Cross | None = None
        #: Last frame of the latest accepted cross (a cross is never used twice).
        self._used_until: int | None = None
        #: Every symbol measured, for :meth:`trace`.
        self._symbols: list[Symbol] = []
        self._reset_session()

    # -- the Decoder protocol ------------------------------------------------------------
    def process(self, frame: Any, t: float, index: int,
                invalid: Any | None = None) -> list[LVUEvent]:
        """Track the marker in one frame; returns the events it completed.

        ``invalid`` is not used: the marker is found by its colour in each frame.
        """
        point = self.tracker.update(np.asarray(frame))
        events: list[LVUEvent] = []
        if point is None:
            return events
        if not point.seen:
            if self._unseen_since is None:
                self._unseen_since = t
            if self.cross is not None and t - self._unseen_since > self.cfg.lost_after_s:
                events.append(SignalLost("the marker left the view", t, index, CHANNEL))
                self._close()
            return events
        self._unseen_since = None
        pos = np.array([point.x, point.y])
        self._track.append((index, t, pos))
        del self._track[: max(0, len(self._track) - 4 * self.cfg.baseline)]
        closed = self._update_runs()
        if self.cross is not None:
            events.extend(self._measure(index, t, pos))
            if t - self.cross.t_end > self.cfg.max_session_s:
                events.append(SignalLost("the session went on too long", t, index, CHANNEL))
                self._close()
                return events
        if closed or self._still_for(5):
            events.extend(self._check_cross())
        return events

    def finish(self) -> list[LVUEvent]:
        """End of stream: an open session is lost (its closing cross never came)."""
        if self.cross is None:
            return []
        t, f = (self._track[-1][1], self._track[-1][0]) if self._track else (0.0, None)
        self._close()
        return [SignalLost("the stream ended inside a session", t, f, CHANNEL)]

    def trace(self) -> list[dict[str, Any]]:
        """One row per symbol measured (``vbc decode --plot``)."""
        return [{"measured": s.raw, "lvu": s.lvu, "confidence": s.confidence, "t": s.t_start,
                 "frame_start": s.frame_start, "frame_end": s.frame_end}
                for s in self._symbols]

    def annotate(self, frame: Any) -> Any:
        """A copy of ``frame`` with the session's circle (centre and radius) once a cross
        opened it."""
        out = np.array(frame, copy=True)
        if self.cross is not None and out.ndim == 3:
            import cv2

            centre = tuple(int(round(c)) for c in self.cross.centre)
            cv2.circle(out, centre, int(round(self.cross.d_px / self.cfg.alpha)),
                       (0, 255, 0), 1)
            cv2.drawMarker(out, centre, (0, 255, 0), cv2.MARKER_CROSS, 8)
        return out

    # -- runs and crosses ----------------------------------------------------------------
    def _update_runs(self) -> bool:
        """Extend or start the current direction run; True when a run was closed."""
        b = self.cfg.baseline
        if len(self._track) <= b:
            return False
        f, t, pos = self._track[-1]
        _, t_b, pos_b = self._track[-1 - b]
        v = (pos - pos_b) / b
        if float(np.hypot(*v)) < self.cfg.min_speed_px:
            return False
        label = ("R" if v[0] > 0 else "L") if abs(v[0]) >= abs(v[1]) else ("D" if v[1] > 0
                                                                          else "U")
        runs = self._runs
        # The same direction continues the run unless the marker rested in between (a pause
        # at a corner ends a stroke: the lead-out and the first cross stroke both go down).
        if runs and runs[-1].label == label and f - runs[-1].f1 <= self.cfg.pause_frames:
            runs[-1].f1, runs[-1].t1, runs[-1].end = f, t, pos
            return False
        closed = bool(runs)
        if runs and float(np.hypot(*runs[-1].disp)) < self.cfg.min_stroke_px:
            runs.pop()  # a twitch, not a stroke; the run before may continue
            if runs and runs[-1].label == label:
                runs[-1].f1, runs[-1].t1, runs[-1].end = f, t, pos
                return False
        runs.append(_Run(label, f, f, t_b, t, pos_b.copy(), pos.copy()))
        del runs[:-16]
        return closed

    def _still_for(self, frames: int) -> bool:
        return bool(self._runs) and self._track[-1][0] - self._runs[-1].f1 == frames

    def _check_cross(self) -> list[LVUEvent]:
        lengths = np.array([float(np.hypot(*r.disp)) for r in self._runs])
        if lengths.size == 0:
            return []
        # Twitches at corners (tremor, a pause) are short next to the strokes around them;
        # a cross's strokes are all about d long, so raise the floor until the pattern shows.
        scale = float(np.median(lengths[-9:]))
        cross = None
        for fraction in (self.cfg.twitch_fraction, 0.45, 0.6):
            floor = max(self.cfg.min_stroke_px, fraction * scale)
            runs = [r for r, n in zip(self._runs, lengths, strict=True) if n >= floor]
            # A stroke interrupted by a hesitation is two runs in the same direction.
            for candidate in (runs, _merge_same(runs)):
                cross = find_cross(candidate, self.cfg)
                if cross is not None:
                    break
            if cross is not None:
                break
        if cross is None:
            return []
        if self._used_until is not None and cross.frame_start <= self._used_until:
            return []
        self._used_until = cross.frame_end
        if self.cross is None:
            return self._open(cross)
        if math.dist(cross.centre, self.cross.centre) > 2 * self.cfg.cross_tolerance * \
                self.cross.d_px:
            return []
        events = self._flush_symbol()
        events.append(Toggle(cross.t_end, cross.frame_end, CHANNEL,
                             info=self._info(cross, "close")))
        self._close()
        return events

    def _info(self, cross: Cross, kind: str) -> dict[str, Any]:
        return {"kind": kind, "roi_centre_px": list(cross.centre), "d_px": cross.d_px,
                "r_c_px": cross.d_px / self.cfg.alpha, "frame_start": cross.frame_start}

    def _open(self, cross: Cross) -> list[LVUEvent]:
        self.cross = cross
        self._reset_session()
        r_c = cross.d_px / self.cfg.alpha
        self.tracker.set_region(cross.centre, 2.0 * r_c)
        self.tracker.window_px = max(8.0, 0.6 * r_c)
        log.debug("session opened at frame %d: centre %s, d %.1f px", cross.frame_end,
                  cross.centre, cross.d_px)
        return [Toggle(cross.t_end, cross.frame_end, CHANNEL, info=self._info(cross, "open"))]

    def _close(self) -> None:
        self.cross = None
        self.tracker.set_region(None)
        self.tracker.window_px = max(12.0, 0.07 * self.width)
        self._runs.clear()

    # -- symbols -------------------------------------------------------------------------
    def _reset_session(self) -> None:
        self._theta = 0.0          # accumulated angle on the circle (rad, CCW positive)
        self._prev_polar: tuple[float, float] | None = None
        self._turn = (0.0, None, None)   # angle, frame, t of the last reversal
        self._ext = (0.0, None, None)    # extreme angle since then
        self._sense = 0

    def _measure(self, index: int, t: float, pos: np.ndarray) -> list[LVUEvent]:
        """Accumulate the swept angle; a reversal completes the symbol before it."""
        assert self.cross is not None
        r_c = self.cross.d_px / self.cfg.alpha
        rel = (pos[0] - self.cross.centre[0], self.cross.centre[1] - pos[1])
        r, th = math.hypot(*rel), math.atan2(rel[1], rel[0])
        prev, self._prev_polar = self._prev_polar, (r, th)
        if prev is None:
            return []
        b = self.cfg.baseline
        if r < self.cfg.gate_radius * r_c or prev[0] < self.cfg.gate_radius * r_c:
            return []
        dth = (th - prev[1] + math.pi) % (2 * math.pi) - math.pi
        if len(self._track) > b:
            old = self._track[-1 - b][2]
            rel_b = (old[0] - self.cross.centre[0], self.cross.centre[1] - old[1])
            r_b, th_b = math.hypot(*rel_b), math.atan2(rel_b[1], rel_b[0])
            along = abs((th - th_b + math.pi) % (2 * math.pi) - math.pi) * 0.5 * (r + r_b)
            if along < self.cfg.tangential_ratio * abs(r - r_b):
                return []
        self._theta += dth
        if self._turn[1] is None:
            self._turn = (self._theta - dth, index, t)
            self._ext = self._turn
        return self._reversal(index, t)

    def _reversal(self, index: int, t: float) -> list[LVUEvent]:
        h = self.cfg.reversal_lvu * self.cfg.lvu_angle
        th = self._theta
        if self._sense == 0:
            if abs(th - self._turn[0]) > h:
                self._sense = 1 if th > self._turn[0] else -1
                self._ext = (th, index, t)
            return []
        if (th - self._ext[0]) * self._sense > 0:
            self._ext = (th, index, t)
            return []
        if (self._ext[0] - th) * self._sense <= h:
            return []
        event = self._symbol(self._turn, self._ext)
        self._turn, self._ext = self._ext, (th, index, t)
        self._sense = -self._sense
        return [event] if event else []

    def _flush_symbol(self) -> list[LVUEvent]:
        """The last arc, ended by the lead-out rather than by a reversal."""
        if self._sense == 0 or self._turn[1] is None:
            return []
        event = self._symbol(self._turn, self._ext)
        self._sense = 0
        return [event] if event else []

    def _symbol(self, a: tuple, b: tuple) -> Symbol | None:
        raw = abs(b[0] - a[0]) / self.cfg.lvu_angle
        if raw < 0.5:
            return None
        k = max(1, int(round(raw)))
        confidence = max(0.0, min(1.0, 1.0 - 2.0 * abs(raw - k)))
        symbol = Symbol(k, raw=raw, confidence=confidence, t_start=a[2], t_end=b[2],
                        frame_start=a[1], frame_end=b[1], channel=CHANNEL)
        self._symbols.append(symbol)
        return symbol


def make_decoder(*, fps: float = 30.0, width: int = 640, height: int = 480,
                 **config: Any) -> HumanDecoder:
    """The factory the core calls: ``config`` are :class:`HumanDecoderConfig` fields."""
    return HumanDecoder(HumanDecoderConfig.from_mapping(config), fps=fps, width=width,
                        height=height)
