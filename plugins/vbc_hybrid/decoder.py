"""Motion and light from the same frames: the hybrid decoder.

Each frame goes first, untouched, to the light decoder (``lbc``: it needs the LED), then the
LED is suppressed (:mod:`vbc_hybrid.mask`: ``"blob"``, the default, masks the LED found anew
in each frame; ``"light"`` masks the glow around the lights the light decoder found in the
frame and the next one, so the motion channel runs one frame behind; ``"fft"``) in a copy
handed to the motion decoder (``mbc``), whose
optical flow would otherwise see the LED's on/off steps as bright, close motion on the very end
effector it measures: in the dwells of a cross they made jitter strokes that broke it. Both
decoders are obtained through their modalities' public factories. Events keep their channel
(``"mbc"`` / ``"lbc"``); in the redundant mode a :class:`~vbc_hybrid.fuse.Fuser` adds the
cross-checked session on ``"hybrid"``.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np
from vbc_lbc.params import LedParams

from vbc_core.interfaces import Decoder
from vbc_core.lvu import LVUEvent
from vbc_core.params import Range, check_table, spec

from .follow import FollowFill
from .fuse import FUSE_MODES, Fuser
from .mask import (
    MASK_METHODS,
    BlobMasker,
    FlickerMasker,
    LightMasker,
    MaskError,
    fill_masked,
)

log = logging.getLogger(__name__)

#: How masked pixels are painted: "follow" (the view just before the LED lit, moved with the
#: LED: :class:`~vbc_hybrid.follow.FollowFill`), "hold" (the previous cleaned frame's pixels
#: there, standing still) or "blur" (their surroundings, this frame).
FILL_METHODS = ("follow", "hold", "blur")

#: What ``--config`` may set for ``--modality hybrid``, each with its type and range
#: (``vbc_core.params``). The ``mbc`` / ``lbc`` tables go to the channel decoders as their own
#: options and are checked there (the staged decoder's ``StagedConfig``,
#: ``vbc_lbc.decoder.DECODER_FIELDS`` and ``LedParams``).
DECODER_FIELDS: dict[str, Range] = {
    "mask": spec("blob", choices=MASK_METHODS),
    "mode": spec("auto", choices=FUSE_MODES),
    "fuse_wait_s": spec(10.0, 0.0, 600.0, unit="s"),
    #: a channel's reading at least this confident is sure (the fuser, fuse_symbols)
    "fuse_trust": spec(0.5, 0.0, 1.0, lo_open=True),
    "mask_margin_px": spec(3, 0, 32, unit="px"),
    "fill": spec("follow", choices=FILL_METHODS),
    "follow_max_gap": spec(12, 0, 300, unit="frames"),
    #: tell the motion decoder which pixels were painted (``invalid=``): off, because the
    #: staged decoder leaves the flow out where a painting begins or ends, and the follow
    #: fill's patch moves with the LED, so short moves went unread (docs/hybrid.md)
    "mark_invalid": spec(False),
    "fft_frames": spec(8, 4, 64, unit="frames"),
    "fft_min_hz": spec(5.0, 0.0, 500.0, lo_open=True, unit="Hz"),
    "fft_min_amplitude": spec(60.0, 0.0, 255.0),
    "fft_scale": spec(2, 1, 16),
    "light_radius_per_core": spec(2.5, 0.0, 20.0),
    "light_radius_px": spec(8.0, 0.0, 200.0, unit="px"),
    "light_after_frames": spec(2, 0, 30, unit="frames"),
    "light_min_excess": spec(12, 0, 255),
    "light_margin_px": spec(2, 0, 32, unit="px"),
    "light_core_fraction": spec(1.0, 0.0, 1.0, lo_open=True),
}
#: The channel tables (checked by the channel decoders).
CHANNEL_TABLES = ("mbc", "lbc")
DECODER_DEFAULTS: dict[str, Any] = {**{k: r.default for k, r in DECODER_FIELDS.items()},
                                    "mbc": {}, "lbc": {}}


#: Light-decoder settings for an LED on a moving arm (merged under the ``lbc`` table): at
#: 1 m the LED travels up to 0.15 m/s * 0.5 s * 554 px/m = 42 px between two pulses (an IPI
#: and an edge), beyond the static-LED default of 10 px, and the locked window must hold it.
LBC_ON_ARM: dict[str, Any] = {"track_radius": 48.0, "window": 64}


#: The MBC decoder the motion channel runs (the ``mbc`` factory's ``decoder``): the staged
#: one, the motion modality's default; the ``mbc`` table holds its stage tables
#: (``StagedConfig``: ``{"search": {...}, ...}``). Its figures under the LED's mask are in
#: docs/hybrid.md.
MOTION_DECODER = "staged"


def channel_factory(modality: str) -> Callable[..., Decoder]:
    """A channel's decoder factory (``"mbc"``, ``"lbc"``), from its modality's public
    ``ModalitySpec`` in the plugin manager (no import of the other plugin's internals)."""
    from vbc_core.plugins import PluginError, get_plugin_manager

    try:
        spec = get_plugin_manager().modality(modality)
    except PluginError as exc:
        raise MaskError(f"the hybrid decoder needs the {modality} modality: {exc}") from None
    if spec.decoder is None:
        raise MaskError(f"the {modality} modality provides no decoder")
    return spec.decoder


class HybridDecoder:
    """Implements :class:`vbc_core.interfaces.Decoder` for ``--modality hybrid``."""

    channel = "hybrid"

    def __init__(self, fps: float | None = None, width: int | None = None,
                 height: int | None = None, **options: Any) -> None:
        o = check_table(DECODER_FIELDS, options, MaskError, "hybrid decoder parameter",
                        extra=frozenset(CHANNEL_TABLES))
        for table in CHANNEL_TABLES:
            o.setdefault(table, {})
            if not isinstance(o[table], dict):
                raise MaskError(f"hybrid decoder parameter {table} must be a table of {table} "
                                f"decoder parameters, got {type(o[table]).__name__}", table)
        self.fill = o["fill"]
        self._prev: np.ndarray | None = None
        lbc_opts = {**LBC_ON_ARM, **dict(o["lbc"])}
        #: Whether the previous cleaned frame is kept (the hold and follow fills paint from it).
        self._keeps_prev = self.fill in ("hold", "follow")
        mbc_opts = dict(o["mbc"])
        # the channel decoders first: they check their own tables' values
        self.lbc = channel_factory("lbc")(fps=fps, width=width, height=height, **lbc_opts)
        if "decoder" in mbc_opts:
            raise MaskError(f"hybrid decoder parameter mbc.decoder: the motion channel runs "
                            f"the {MOTION_DECODER} MBC decoder, its tables only "
                            "(docs/hybrid.md)", "decoder")
        self.mbc = channel_factory("mbc")(decoder=MOTION_DECODER, **mbc_opts)
        self._follow = (FollowFill(core_v=int(lbc_opts.get("core_v", 230)),
                                   max_gap=int(o["follow_max_gap"]))
                        if self.fill == "follow" else None)
        led = LedParams.from_options(**{k: v for k, v in lbc_opts.items()
                                        if k in LedParams.__dataclass_fields__})
        self.mask_method = o["mask"]
        self._masker: BlobMasker | FlickerMasker | LightMasker | None = None
        if self.mask_method == "light":
            self._masker = LightMasker(bgr=led.bgr, core_v=int(lbc_opts.get("core_v", 230)),
                                       radius_per_core=float(o["light_radius_per_core"]),
                                       radius_px=float(o["light_radius_px"]),
                                       after_frames=int(o["light_after_frames"]),
                                       min_excess=int(o["light_min_excess"]),
                                       core_fraction=float(o["light_core_fraction"]),
                                       margin_px=int(o["light_margin_px"]))
        elif self.mask_method == "blob":
            self._masker = BlobMasker(
                hue_ranges=led.hue_ranges, core_v=int(lbc_opts.get("core_v", 230)),
                s_min=int(lbc_opts.get("s_min", 60)), v_min=int(lbc_opts.get("v_min", 100)),
                margin_px=int(o["mask_margin_px"]), bloom_px=int(lbc_opts.get("bloom_px", 2)))
        elif self.mask_method == "fft":
            self._masker = FlickerMasker(
                fps=float(fps or 30.0), frames=int(o["fft_frames"]), min_hz=float(o["fft_min_hz"]),
                min_amplitude=float(o["fft_min_amplitude"]), scale=int(o["fft_scale"]),
                margin_px=int(o["mask_margin_px"]))
        self.fuser = Fuser(o["mode"], float(o["fuse_wait_s"]), float(o["fuse_trust"]))
        #: A hand-set lbc core_v fixes the masks' core threshold; else they follow the light
        #: decoder's levels.
        self._follow_levels = "core_v" not in dict(o["lbc"])
        #: With the ``light`` mask the motion channel runs one frame behind: the frame waiting
        #: for the next one's lights (its own frame copy, time, index and lights).
        self._pending: tuple[np.ndarray, float, int, np.ndarray, Any] | None = None
        self._t = 0.0
        #: Seconds spent per stage (light, mask, motion) and frames seen, for benchmarks.
        self.timing = {"lbc": 0.0, "mask": 0.0, "mbc": 0.0, "frames": 0}
        self.masked_frames = 0
        #: The pixels painted over in the last frame (None: none), and whether the motion
        #: decoder is told them (``mark_invalid``; every ``Decoder.process`` takes
        #: ``invalid=``): the painted pixels hold an older view of the arm, so the flow
        #: there and around is no motion of the sender's.
        self.last_mask: np.ndarray | None = None
        self._invalid_ok = bool(o["mark_invalid"])

    @property
    def locked(self) -> bool:
        """Whether the motion channel has a session open (it decides full-frame vs ROI cost)."""
        return bool(getattr(self.mbc, "locked", False))

    def suppress(self, frame: np.ndarray, ahead: np.ndarray | None = None,
                 index: int = 0) -> np.ndarray:
        """``frame`` with the LED painted over: a new array when anything was masked (the
        motion decoder may keep frames, so a reused buffer would change its history).

        ``ahead``: the light decoder's lights in the next frame (``light`` mask only);
        ``index``: the frame's index (the follow fill's time base).
        """
        self.last_mask = None
        if self._masker is None:
            return frame
        if isinstance(self._masker, LightMasker):
            mask, boxes = self._masker.find(frame, ahead)
        else:
            mask, boxes = self._masker.find(frame)
        if not boxes:
            if self._keeps_prev:  # the caller may reuse its frame buffer
                self._prev = frame.copy()
            if self._follow is not None:
                self._follow.unlit()
            return frame
        self.last_mask = mask
        out = frame.copy()
        have_prev = self._prev is not None and self._prev.shape == frame.shape
        if self._follow is not None and have_prev:
            assert self._prev is not None
            self._follow.paint(out, frame, mask, boxes, self._prev, index)
        elif self.fill == "hold" and have_prev:
            # what the previous (already cleaned) frame showed there: no step at all
            for x0, y0, x1, y1 in boxes:
                sel = mask[y0:y1, x0:x1] > 0
                out[y0:y1, x0:x1][sel] = self._prev[y0:y1, x0:x1][sel]
        else:
            fill_masked(out, mask, boxes, radius=max(2, self._masker.margin + 2))
        self.masked_frames += 1
        if self._keeps_prev:
            self._prev = out
        return out

    def process(self, frame: Any, t: float, index: int,
                invalid: Any | None = None) -> list[LVUEvent]:
        """Light first (raw frame), then motion (LED suppressed); fused events last.

        ``invalid`` (the caller's mask of pixels with no true view) goes to both channels;
        the motion channel gets it joined to the pixels painted over here.
        """
        self._t = t
        c0 = time.perf_counter()
        light = [_tag(e, "lbc") for e in self.lbc.process(frame, t, index, invalid=invalid)]
        level = getattr(self.lbc, "core_level", None)
        if level is not None and self._follow_levels:
            # the masks' core threshold follows the light decoder's calibrated levels (a fixed
            # core_v left a dim LED unmasked for the motion channel)
            for part in (self._masker, self._follow):
                if part is not None and hasattr(part, "set_core_level"):
                    part.set_core_level(float(level))
        c1 = time.perf_counter()
        colour = isinstance(frame, np.ndarray) and frame.ndim == 3
        motion: list[LVUEvent] = []
        if isinstance(self._masker, LightMasker) and colour:
            lights = np.array(getattr(self.lbc, "lights", np.empty((0, 3))), float)
            pending, self._pending = self._pending, (frame.copy(), t, index, lights, invalid)
            c2 = c1
            if pending is not None:
                motion, c2 = self._motion_behind(pending, lights)
        else:
            self.last_mask = None
            clean = self.suppress(frame, index=index) if colour else frame
            c2 = time.perf_counter()
            motion = self._motion(clean, t, index, invalid)
        c3 = time.perf_counter()
        tm = self.timing
        tm["lbc"] += c1 - c0
        tm["mask"] += c2 - c1
        tm["mbc"] += c3 - c2
        tm["frames"] += 1
        return self._fuse(motion + light, t)

    def _motion_behind(self, pending: tuple[np.ndarray, float, int, np.ndarray, Any],
                       ahead: np.ndarray | None) -> tuple[list[LVUEvent], float]:
        """The motion channel on the frame held back, masked with its lights and the next
        frame's (``ahead``); also returns when the masking ended (for the stage timing)."""
        frame, t, index, lights, invalid = pending
        assert isinstance(self._masker, LightMasker)
        self._masker.update(lights)
        clean = self.suppress(frame, ahead, index)
        c2 = time.perf_counter()
        return self._motion(clean, t, index, invalid), c2

    def _motion(self, clean: Any, t: float, index: int,
                invalid: Any | None = None) -> list[LVUEvent]:
        """The motion channel on a cleaned frame, told which pixels were painted over (and
        those the caller marked ``invalid``)."""
        mask = self.last_mask if self._invalid_ok else None
        if invalid is not None:
            theirs = np.asarray(invalid) > 0
            mask = (np.where(theirs | (mask > 0), 255, 0).astype(np.uint8) if mask is not None
                    else theirs.astype(np.uint8) * 255)
        if mask is not None:
            events = self.mbc.process(clean, t, index, invalid=mask)
        else:
            events = self.mbc.process(clean, t, index)
        return [_tag(e, "mbc") for e in events]

    def _fuse(self, events: list[LVUEvent], t: float) -> list[LVUEvent]:
        fused: list[LVUEvent] = []
        for e in events:
            fused += self.fuser.feed(e, t)
        if not events:
            fused += self.fuser.poll(t)
        return events + fused

    def finish(self) -> list[LVUEvent]:
        """Flush both decoders (and the frame the motion channel still holds), then the fuser."""
        events: list[LVUEvent] = []
        if self._pending is not None:
            pending, self._pending = self._pending, None
            events += self._motion_behind(pending, None)[0]
        events += [_tag(e, "mbc") for e in self.mbc.finish()]
        events += [_tag(e, "lbc") for e in self.lbc.finish()]
        fused: list[LVUEvent] = []
        for e in events:
            fused += self.fuser.feed(e, self._t)
        return events + fused + self.fuser.finish(self._t)

    def trace(self) -> list[dict[str, Any]]:
        """Both channels' traces, each row tagged with its channel."""
        rows: list[dict[str, Any]] = []
        for ch, dec in (("mbc", self.mbc), ("lbc", self.lbc)):
            rows += [{**r, "channel": ch} for r in dec.trace()]
        return rows

    def annotate(self, frame: np.ndarray) -> np.ndarray:
        """The light decoder's drawing over the motion decoder's."""
        return self.lbc.annotate(self.mbc.annotate(frame))


def _tag(ev: LVUEvent, channel: str) -> LVUEvent:
    return ev if ev.channel == channel else replace(ev, channel=channel)


def make_decoder(fps: float | None = None, width: int | None = None, height: int | None = None,
                 **options: Any) -> HybridDecoder:
    """Factory for ``ModalitySpec.decoder`` (options: :data:`DECODER_DEFAULTS`)."""
    return HybridDecoder(fps=fps, width=width, height=height, **options)
