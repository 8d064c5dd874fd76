"""The staged decoder's configuration: one frozen dataclass per stage, nested in
:class:`StagedConfig`.

Every field is declared with its type and range (:func:`vbc_core.params.param`); pixel
quantities are *full-resolution* pixels (per frame) unless the field says otherwise. Where a
stage does what the legacy decoder (removed, docs/decoder.md) did, its default is the legacy
default, so the staged decoder started from the same measurements (docs/decoder-staged.md).
``StagedConfig.from_mapping`` takes a nested mapping (``{"search": {...}, "window": {...}}``,
a TOML file's tables): an unknown table or key, a wrong type or a value out of range is a
:class:`~vbc_mbc.config.DecoderConfigError` naming it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from vbc_core.params import check_fields, check_mapping, param

from ..config import DecoderConfigError
from ..toggle import CrossParams
from .reader import ReaderConfig

_PRESETS = ("ultrafast", "fast", "medium")


@dataclass(frozen=True)
class BufferConfig:
    """The frame buffer the look-back reads (``stages.frames``)."""

    #: Seconds of full frames kept while searching: the look-back re-measures the cross
    #: from them, so they must cover the longest cross the search accepts plus the frames
    #: before it (640x480 grey: 9.2 MB per second at 30 fps).
    #: They also bound how long a session the look-back may read back from a later cross
    #: (``lookback.read_back``; the legacy decoder's ``lookback_seconds``).
    seconds: float = param(30.0, 1.0, 60.0, unit="s")
    #: The highest frame rate the buffer is sized for (it holds ``seconds * max_fps``
    #: frames, allocated once; a faster camera keeps proportionally fewer seconds).
    max_fps: float = param(30.0, 1.0, 240.0, unit="fps")
    #: Pixels a caller painted over (``process(invalid=...)``) are kept with the frames;
    #: where a painting begins or ends, the flow this many px around it is no one's motion
    #: too (the legacy decoder's ``invalid_margin``).
    painted_margin: int = param(1, 0, 32, unit="px")

    def __post_init__(self) -> None:
        check_fields(self, DecoderConfigError, "staged buffer parameter")

    @property
    def capacity(self) -> int:
        return max(2, int(round(self.seconds * self.max_fps)))


@dataclass(frozen=True)
class SearchConfig:
    """The full-frame search for a sender's opening cross (``stages.search``)."""

    #: Downscale of the frame the search flow runs on (1/2: 4x fewer pixels).
    scale: float = param(0.5, 0.05, 1.0)
    #: DIS preset and finest pyramid level of the search flow (``vbc_mbc.flow``).
    preset: str = param("ultrafast", choices=_PRESETS)
    finest_scale: int = param(1, 0, 4)
    #: DIS patch stride of the search flow (px of its finest level; 0: the preset's, 4 for
    #: ``ultrafast``). A larger stride computes fewer patches: the flow's cost falls with
    #: its square, its detail with it.
    patch_stride: int = param(0, 2, 16, off=0, unit="px")
    #: The flow is computed only over the box of changed pixels padded by this many search
    #: pixels (DIS needs context; at least 12, OpenCV's DIS refuses smaller images).
    crop_pad: int = param(16, 12, 256, unit="px")
    #: Gaussian blur before the flow (sigma in search pixels; 0: off).
    pre_blur: float = param(1.0, 0.0, 8.0, unit="px")
    #: Change gate: frames between the differenced images and the threshold in noise
    #: sigmas (DIS invents flow on flat noisy background; the gate keeps real movers).
    gate_lag: int = param(3, 1, 10)
    gate_k: float = param(4.0, 0.0, 20.0)
    #: Flow magnitude (px/frame) above which a gated pixel moves; low, the gate drops noise.
    threshold: float = param(0.05, 0.0, 10.0, lo_open=True, unit="px/frame")
    #: Blob shaping: magnitude blur (sigma), opening and closing kernel sides (px of the
    #: search image) and the smallest blob (full-resolution px^2).
    blur_sigma: float = param(1.0, 0.0, 8.0, unit="px")
    open_size: int = param(3, 0, 15)
    close_size: int = param(5, 0, 15)
    min_area: int = param(12, 1, 10000, unit="px^2")
    #: "peak": a blob's motion is that of its fastest part (the tool, not the whole arm).
    measure: str = param("peak", choices=("mean", "peak"))
    peak_fraction: float = param(0.8, 0.0, 1.0)
    #: Track association reach (full-resolution px) and how long a track survives unseen.
    t_t: float = param(22.5, 0.0, 500.0, unit="px")
    track_gap: float = param(1.0, 0.0, 10.0, unit="s")
    #: Stroke cutting of each track: still below ``v_stop`` px/frame for ``stop_frames``
    #: frames, or a direction shift of ``t_theta`` rad over ``angle_window`` frames.
    v_stop: float = param(0.12, 0.0, 10.0, unit="px/frame")
    stop_frames: int = param(2, 1, 30)
    t_theta: float = param(1.5707963267948966, 0.0, 3.141592653589793, unit="rad")
    angle_window: int = param(1, 1, 8)
    #: The cross's acceptance (``vbc_mbc.toggle.CrossParams``): angle to each expected
    #: direction, the strokes' length spread, straightness, RMS template residual (units
    #: of d), d's plausible range (full-resolution px), leading strokes that may be
    #: missing, longest pause between strokes and longest cross (s).
    #: Looser than the legacy decoder's: the search only proposes; the look-back
    #: re-measures the cross at full resolution and the calibration accepts or refuses it.
    #: At 5 m the cross's d is under 2 search px and the arm's blob bends its strokes.
    cross_angle_tolerance_deg: float = param(40.0, 0.0, 90.0, unit="deg")
    cross_length_tolerance: float = param(0.6, 0.0, 1.0)
    cross_min_straightness: float = param(0.7, 0.0, 1.0)
    cross_max_residual: float = param(0.4, 0.0, 5.0)
    cross_min_d: float = param(2.5, 0.0, 1000.0, unit="px")
    cross_max_d: float = param(160.0, 0.0, 4000.0, unit="px")
    cross_max_missing_first: int = param(2, 0, 3)
    cross_max_pause: float = param(1.0, 0.0, 10.0, unit="s")
    cross_max_seconds: float = param(11.0, 0.0, 60.0, unit="s")

    #: A cross of which only this many strokes (in order, the last one the seventh) showed
    #: with at most ``partial_extras`` foreign pieces between them is proposed too (a
    #: passer-by or the arm's own blob spoils strokes at the search's scale; the look-back
    #: re-measures all seven at full resolution). 0: whole crosses only.
    partial_min_strokes: int = param(5, 4, 7, off=0)
    partial_extras: int = param(2, 0, 3)

    #: Probes (``stages.probes``): where a track's last ``probe_strokes`` strokes run like
    #: consecutive strokes of the cross, a window at full resolution looks for the whole
    #: cross (a passer-by behind the sender breaks its track mid-cross, but two consecutive
    #: strokes tell which they are, hence the centre). 0: no probes.
    probe_strokes: int = param(2, 2, 6, off=0)
    #: ...their longest at most this many times their shortest: a cross's strokes are
    #: equally long, and the search reads one up to about half short (a track that starts
    #: mid-stroke, the arm's blob bending it at 5 m).
    probe_length_ratio: float = param(2.0, 1.0, 10.0)
    #: ...and their median length at least this many px: under ``cross_min_d`` the probe
    #: is sized for a cross of ``cross_min_d`` (far off in dim light the search's
    #: downscaled flow reads the tool's few low-contrast pixels at a third to a half of
    #: their motion, while its directions hold; the probe's window, at full resolution,
    #: measures the cross itself).
    probe_min_d: float = param(1.0, 0.0, 1000.0, unit="px")
    #: At most this many probes at once: each is a window measured on every frame (the
    #: sender's tool, its elbow at 1 m, and passers-by's chance pairs: a probe sized for a
    #: person's stride stays live for seconds and does not cover the sender's smaller cross
    #: beside it, so the sender's probe needs a slot of its own while strides hold others).
    probe_max: int = param(6, 1, 16)
    #: The probe's window is padded by this many d more than a session's: its centre comes
    #: from two search strokes, off by up to a stroke length at the search's scale.
    probe_slack: float = param(1.0, 0.0, 10.0)
    #: A probe that saw no cross is measured once more looking for the sender's blob this
    #: many circle radii from its guessed tool point (the box padded as much), if that is
    #: farther than its padding: far off in dim light the search's blob may be the
    #: forearm alone, the tool's few pixels too faint for the gate, two radii from it.
    probe_wide_reach: float = param(3.0, 0.0, 20.0)
    #: ...for this many guesses of d, the search's, then ``in_place_rung_ratio`` times less
    #: each (not under ``cross_min_d``): far off the search's d is off by half either way,
    #: and a window sized for too large a d cuts none of the tool's slower strokes.
    probe_wide_rungs: int = param(3, 1, 10)
    #: ...and failing all of them, a search of the probe's own at full resolution over
    #: the wider look's box (``stages.probes``: far off in dim light the search's blob
    #: may be the arm's forearm alone, two circle radii from the tool). False: not.
    probe_look_around: bool = param(True)
    #: The wider look's reach, smaller guesses and own search are for probes of a d of at
    #: most this many px (a cross far off, a few search px: where the downscaled flow loses
    #: the tool); a larger probe's wider look is one more look at its padding, at its d
    #: (at 1 m the probe's box searched at full resolution is most of the frame).
    probe_far_d: float = param(6.0, 0.0, 1000.0, unit="px")
    #: The rest of the cross may take this many times the strokes' own pace (a cross's
    #: strokes are equally long, so equally timed; the margin covers rests and ramps),
    #: plus ``probe_cut_delay`` s for the window to see its last rest; the same pace back
    #: in time, plus ``probe_before`` s, places the first buffered frame a probe measures.
    probe_patience: float = param(1.5, 1.0, 10.0)
    probe_cut_delay: float = param(1.0, 0.0, 10.0, unit="s")
    probe_before: float = param(0.5, 0.0, 5.0, unit="s")
    #: A probe that saw a cross waits this many frames for a larger one: at 1 m the elbow
    #: traces a smaller cross that ends a frame or two before the tool's.
    probe_wait_frames: int = param(3, 0, 60)
    #: The whole cross a probe sees must contain the strokes that proposed it: the first
    #: of them starting within this many seconds of where the search saw it start (the
    #: search cuts strokes at its coarse scale, a few frames off the window's rests; a
    #: cross stroke takes 0.3-0.6 s), its d within ``probe_length_ratio`` of theirs.
    probe_max_lag: float = param(0.3, 0.0, 5.0, unit="s")
    #: A track's whole cross waits up to ``probe_hold`` s while a probe ``probe_larger``
    #: times its d or more looks at strokes drawn during it (the elbow's cross, a third of
    #: the tool's at 1 m, ends with the tool's; the tool's probe sees its last rest within
    #: a few frames, the search later, at its coarse scale). The larger one is proposed.
    probe_hold: float = param(0.5, 0.0, 5.0, off=0.0, unit="s")
    probe_larger: float = param(1.6, 1.0, 10.0)
    #: A probe's window takes no motion faster than this (d per second; a session's
    #: window takes up to ``window.max_speed``): a probe watches the sender before its
    #: cross, at rest, while people pass behind; their slower parts move at 9-10 d/s at
    #: 1 m. The fastest supported sender (1.25x the protocol's 0.15 m/s cruise, d =
    #: 3.3 cm) moves 5.6 d/s.
    probe_max_speed: float = param(8.0, 0.1, 100.0, unit="d/s")
    #: In-place probes (``vbc_mbc.inplace``, as the legacy decoder's, with its defaults):
    #: when passers-by spoil the sender's strokes for the search and its probes (they walk
    #: right behind it through the cross), the sender's search track still stays where
    #: the sender is. A track whose blobs over the last ``in_place_seconds`` stayed within
    #: ``in_place_max_extent`` of its sizes of their median, their speeds adding up to
    #: ``in_place_min_path``-``in_place_max_path`` sizes, the first third's median centre
    #: within ``in_place_max_travel`` sizes of the last third's (a slow machine far behind
    #: goes one way), moves like a sender, not like a passer-by. A window there is measured
    #: over the last ``in_place_replay`` s of buffered frames with the cross's d guessed as
    #: ``in_place_d_per_size`` of the track's size (the sender's search blob is 2.4-3.3
    #: times its d), then ``in_place_rung_ratio`` times less (``in_place_rungs`` guesses);
    #: failing all, the middle guess's window stays live for ``in_place_live`` s. A cross
    #: one sees is re-measured by a probe of the usual size where the tool drew it before
    #: it is proposed. Checked every ``in_place_every`` search frames; a place looked at is
    #: not looked at again for ``in_place_cooldown`` s. 0 seconds: off.
    in_place_seconds: float = param(3.0, 0.0, 30.0, off=0.0, unit="s")
    in_place_max_extent: float = param(4.0, 0.0, 50.0, lo_open=True)
    in_place_max_travel: float = param(1.5, 0.0, 50.0)
    in_place_min_path: float = param(2.0, 0.0, 100.0)
    in_place_max_path: float = param(8.0, 0.0, 100.0)
    in_place_d_per_size: float = param(0.3, 0.0, 10.0, lo_open=True)
    in_place_rungs: int = param(3, 1, 10)
    in_place_rung_ratio: float = param(0.75, 0.0, 1.0, lo_open=True,
                                       hi_open=True)
    in_place_live: float = param(4.0, 0.0, 60.0, unit="s")
    in_place_replay: float = param(12.0, 0.0, 60.0, unit="s")
    in_place_every: int = param(10, 1, 1000, log=True)
    in_place_cooldown: float = param(10.0, 0.0, 600.0, unit="s")

    def __post_init__(self) -> None:
        check_fields(self, DecoderConfigError, "staged search parameter")
        if self.cross_min_d > self.cross_max_d:
            raise DecoderConfigError(f"search cross_min_d ({self.cross_min_d}) must not exceed "
                                     f"cross_max_d ({self.cross_max_d})", "cross_min_d")
        if self.probe_min_d > self.cross_min_d:
            raise DecoderConfigError(f"search probe_min_d ({self.probe_min_d}) must not exceed "
                                     f"cross_min_d ({self.cross_min_d})", "probe_min_d")
        if self.in_place_min_path > self.in_place_max_path:
            raise DecoderConfigError(f"search in_place_min_path ({self.in_place_min_path}) "
                                     f"must not exceed in_place_max_path "
                                     f"({self.in_place_max_path})", "in_place_min_path")

    def cross_params(self) -> CrossParams:
        """The cross acceptance in search pixels' terms (d limits scaled by ``scale``
        would be wrong: the tracks integrate full-resolution positions)."""
        return CrossParams(
            angle_tolerance_deg=self.cross_angle_tolerance_deg,
            length_tolerance=self.cross_length_tolerance,
            min_straightness=self.cross_min_straightness, max_residual=self.cross_max_residual,
            min_d=self.cross_min_d, max_d=self.cross_max_d,
            allow_missing_first=self.cross_max_missing_first > 0,
            max_missing_first=max(1, self.cross_max_missing_first),
            max_gap=self.cross_max_pause, max_duration=self.cross_max_seconds)


@dataclass(frozen=True)
class WindowConfig:
    """The locked window: the sender's tool point per frame (``stages.window``)."""

    #: The window's half side: the circle's radius (alpha-scaled from the cross's d) times
    #: 1 + ``margin``, plus ``pad`` times the sender's size (its blob's radius), px.
    margin: float = param(0.45, 0.0, 3.0)
    pad: float = param(1.0, 0.0, 10.0)
    #: DIS preset of the window's dense flow (the second measurement of the tool's motion).
    preset: str = param("ultrafast", choices=_PRESETS)
    #: Gaussian blur of the window before the dense flow (sigma, px; 0: off). The corner
    #: tracking reads the unblurred window (its sub-pixel precision needs the edges).
    pre_blur: float = param(1.0, 0.0, 8.0, unit="px")
    #: Window change gate: lag (frames) and threshold (noise sigmas), as in the search.
    gate_lag: int = param(3, 1, 10)
    gate_k: float = param(4.0, 0.0, 20.0)
    #: The gate's noise is the lowest estimate over the window's first this many seconds
    #: (a passer-by filling a small window at 3-5 m can only raise an estimate; one on
    #: the first frames hid the sender for the whole cross). 0: the first estimate.
    noise_seconds: float = param(1.0, 0.0, 10.0, unit="s")
    #: Flow magnitude (px/frame) above which a gated pixel moves, and the smallest moving
    #: blob that can be the sender (px^2 at full resolution).
    threshold: float = param(0.05, 0.0, 10.0, lo_open=True, unit="px/frame")
    min_area: int = param(12, 1, 10000, unit="px^2")
    #: The dense flow runs on the window downscaled so the circle's radius is at most this
    #: many px (flow precision is relative to the circle, its cost is not). The corners
    #: are tracked at full resolution.
    work_radius: float = param(10.0, 8.0, 200.0, unit="px")
    #: Compute the dense flow on every frame (each stroke then carries ``flow_length``, an
    #: independent second measurement); False: only where the corners fail (the dense flow
    #: is most of a window frame's cost, and the reader reads the corners' points).
    flow_always: bool = param(False)
    #: Follow corners on the tool (pyramidal Lucas-Kanade, ``vbc_mbc.tooltrack``): they
    #: move as the tool does whatever walks behind it. False: dense flow alone.
    corners: bool = param(True)
    #: Corners are seeded on the sender's blob only while it moves at least this many
    #: circle radii per frame (a slow blob's fastest pixels are noise).
    seed_speed: float = param(0.02, 0.0, 1.0)
    #: A blob's centre farther than this many d from the predicted tool point is not the
    #: sender (a passer-by elsewhere in the window).
    max_blob_offset: float = param(4.0, 0.1, 20.0)
    #: Rest detection: still below ``v_stop`` px/frame for ``stop_frames`` frames ends a
    #: move; direction shifts are measured over ``angle_window`` frames.
    v_stop: float = param(0.12, 0.0, 10.0, unit="px/frame")
    stop_frames: int = param(2, 1, 30)
    t_theta: float = param(1.5707963267948966, 0.0, 3.141592653589793, unit="rad")
    angle_window: int = param(3, 1, 8)
    #: Moves shorter than this fraction of d are jitter, not strokes.
    min_stroke: float = param(0.6, 0.0, 2.0)
    #: Fastest plausible tool motion, in d per second (the protocol caps the TCP speed;
    #: 0.32 m/s over d = 3.3 cm is ~10 d/s): a faster reading is a passer-by.
    max_speed: float = param(12.0, 0.1, 100.0, unit="d/s")
    #: Pixels within ``intruder_margin`` working px of flow faster than ``max_speed`` are
    #: left out of the sender's blob (DIS smears a passer-by's flow over its rim, where it
    #: reads slower but is no sender's); while at least ``intruder_min_px`` such fast
    #: pixels are in the window no corners are seeded (the legacy decoder's values).
    #: 0 margin: off.
    intruder_margin: int = param(2, 0, 32, off=0, unit="px")
    intruder_min_px: int = param(40, 1, 100000, unit="px")
    #: No motion for this long (s) in a session: the sender is lost.
    lost_timeout: float = param(2.0, 0.0, 60.0, lo_open=True, unit="s")

    def __post_init__(self) -> None:
        check_fields(self, DecoderConfigError, "staged window parameter")


@dataclass(frozen=True)
class LookBackConfig:
    """The look-back: fresh window stages over the buffered frames (``stages.lookback``)."""

    #: Seconds of buffered frames before the search's first cross stroke that the window
    #: re-measures too (the search cuts strokes late, after their slow first frames).
    before: float = param(0.5, 0.0, 5.0, unit="s")
    #: The re-measured cross's acceptance (which seven moves are the cross; the calibration
    #: then fits and checks its geometry): angle to each stroke's direction, length spread,
    #: straightness and residual (units of d).
    #: The legacy decoder's whole-cross tolerances: the window's corners measure the cross
    #: precisely, and looser ones let a passer-by's pieces and the arcs after a cross
    #: complete one (a wrong session on the quick bench, docs/decoder-staged.md).
    angle_tolerance_deg: float = param(30.0, 0.0, 90.0, unit="deg")
    length_tolerance: float = param(0.45, 0.0, 1.0)
    min_straightness: float = param(0.75, 0.0, 1.0)
    max_residual: float = param(0.3, 0.0, 5.0)
    #: The re-measured cross's last stroke ends within this many seconds of the search's.
    max_end_offset: float = param(0.5, 0.0, 5.0, unit="s")
    #: The search places a cross by its blob (the arm's fast part), not by the tool: at
    #: 1-2 m the window and the tool point start up to a circle radius off the tool. When
    #: the tool's corners (``WindowStage.corner_offset``) put the tool more than this
    #: many circle radii from where the window assumed it over the cross's frames, the
    #: look-back measures again in a window re-centred on the tool, and keeps it when the
    #: moved window's corners agree (their own offset within this, or half the first's).
    #: 0: never.
    recentre: float = param(0.15, 0.02, 5.0, off=0.0)
    #: A session is read back from a later cross (:func:`~vbc_mbc.stages.lookback.read_back`)
    #: over at most this many seconds of buffered frames before it (bounded by
    #: ``buffer.seconds``): passers-by may hide the opening cross from the search and even
    #: drag a window following it forward, while a window that follows the tool backwards
    #: from the later cross, locked on it, keeps it through them. 0: never.
    read_back: float = param(30.0, 1.0, 60.0, off=0.0, unit="s")

    def __post_init__(self) -> None:
        check_fields(self, DecoderConfigError, "staged look-back parameter")


_STAGES: dict[str, Any] = {"buffer": BufferConfig, "search": SearchConfig,
                           "window": WindowConfig, "lookback": LookBackConfig,
                           "reader": ReaderConfig}


@dataclass(frozen=True)
class StagedConfig:
    """The staged decoder's configuration, one table per stage."""

    buffer: BufferConfig = field(default_factory=BufferConfig)
    search: SearchConfig = field(default_factory=SearchConfig)
    window: WindowConfig = field(default_factory=WindowConfig)
    lookback: LookBackConfig = field(default_factory=LookBackConfig)
    #: The stroke reader's table, with the calibration's nested in it
    #: (``[reader.calibration]``).
    reader: ReaderConfig = field(default_factory=ReaderConfig)

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any] | None) -> StagedConfig:
        """Build from ``{stage: {key: value}}``; an unknown stage or key, a wrong type or a
        value out of range is a :class:`DecoderConfigError` naming it."""
        mapping = dict(mapping or {})
        unknown = sorted(set(mapping) - set(_STAGES))
        if unknown:
            raise DecoderConfigError(f"unknown staged decoder table(s) {', '.join(unknown)} "
                                     f"(known: {', '.join(_STAGES)})", unknown[0])
        parts: dict[str, Any] = {}
        for name, kind in _STAGES.items():
            table = mapping.get(name) or {}
            if not isinstance(table, Mapping):
                raise DecoderConfigError(f"staged decoder table {name} must be a table of "
                                         f"parameters, got {type(table).__name__}", name)
            if kind is ReaderConfig:  # its calibration is a table of its own
                nested = table.get("calibration")
                if nested is not None and not isinstance(nested, Mapping):
                    raise DecoderConfigError("staged decoder table reader.calibration must "
                                             "be a table of parameters, got "
                                             f"{type(nested).__name__}", "calibration")
                parts[name] = ReaderConfig.from_mapping(table)
            else:
                parts[name] = kind(**check_mapping(kind, table, DecoderConfigError,
                                                   f"staged {name} parameter"))
        return cls(**parts)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)
