"""The MBC decoder's parameters: one frozen dataclass with documented defaults and ranges.

Pixel quantities are in pixels (per frame) of the *full-resolution* input, whatever the
search downscale; the decoder converts. Every field is declared with its type and range
(:func:`vbc_core.params.param`; read them with ``vbc_core.params.ranges_of(MBCDecoderConfig)``),
and ``from_mapping`` builds the config from a ``--config`` TOML table: an unknown key, a wrong
type, a non-finite number or a value out of range is a :class:`DecoderConfigError` naming the
key, so a typo never silently falls back to a default and no value makes the decoder allocate
or loop without bound. The ranges are generous (well outside anything the benchmarks tuned);
the few that are tight say why next to the field or in ``docs/decoder.md`` (Configuration).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from vbc_core.params import ParamError, check_fields, check_mapping, param

from .params import MAX_SPEED, MotionParams

_MOTION = MotionParams()

#: The MBC decoders ``--decoder`` chooses between, the default first: the staged pipeline
#: (``vbc_mbc.stages``, :class:`~vbc_mbc.stages.config.StagedConfig`'s nested tables) and the
#: legacy :class:`~vbc_mbc.decoder.MBCDecoder` (this module's flat
#: :class:`MBCDecoderConfig`), kept runnable until the staged one has replaced it (issue #28).
DECODERS: tuple[str, ...] = ("staged", "legacy")
DEFAULT_DECODER = DECODERS[0]

#: The DIS presets (``vbc_mbc.flow``).
_PRESETS = ("ultrafast", "fast", "medium")


class DecoderConfigError(ParamError):
    """A decoder parameter is unknown, of the wrong type or out of range (names the key)."""


@dataclass(frozen=True)
class MBCDecoderConfig:
    """Tuning of the MBC decoder (defaults fit a 640x480 camera at 1-5 m)."""

    # -- optical flow
    #: "dis" (fast default) or "farneback" (the seeds' method).
    flow: str = param("dis", choices=("dis", "farneback"))
    #: Downscale of the full-frame search for a sender (1/2: 4x fewer pixels).
    search_scale: float = param(0.5, 0.05, 1.0)
    #: DIS preset and finest pyramid level for the search and inside the ROI.
    search_preset: str = param("ultrafast", choices=_PRESETS)
    search_finest_scale: int = param(1, 0, 4)
    #: DIS patch stride in the search (0: the preset's, 4 for ultrafast).
    search_patch_stride: int = param(0, 0, 8)
    #: The search measures the flow over this many frames, once every that many frames
    #: (reported per frame): a slow sender moves that much farther between the two, and
    #: the search costs that much less. Every frame is still buffered and a session's
    #: window is measured on every frame. 1: every frame.
    search_frame_step: int = param(1, 1, 4)
    #: The search flow is computed only over the box of changed pixels, padded by this
    #: many search pixels (-1: always the whole frame). At least 12: OpenCV's DIS refuses an
    #: image under 12 px a side, and a box of one changed pixel in a corner is pad + 1 wide.
    search_crop_pad: int = param(16, 12, 256, off=-1, unit="px")
    roi_preset: str = param("ultrafast", choices=_PRESETS)
    roi_finest_scale: int = param(0, 0, 4)
    #: DIS patch stride inside the window (0: the preset's, 4 for ultrafast). DIS is over
    #: 40 % of a window frame's time; see decoder.md for what a larger stride costs.
    roi_patch_stride: int = param(0, 0, 8)
    #: Gaussian blur of the grey frames before the flow (sigma, px of the flow image; 0: off).
    pre_blur: float = param(1.0, 0.0, 8.0, unit="px")
    # -- change gate (drops DIS's invented flow on flat, noisy background)
    #: Frames between the two images differenced, and the threshold in noise sigmas.
    gate_lag: int = param(3, 1, 10)
    #: Search gate: at 2 sigmas about 5 % of the noise pixels pass and the tracker drowns
    #: in noise tracks; 4 keeps 3-6 tracks on a still scene and every sender out to 5 m.
    gate_k: float = param(4.0, 0.0, 20.0)
    #: Window gate (locked), tunable on its own; at 2 a dim 1 m clip broke one arc into
    #: noise strokes, at 4 the arcs read 2-3 % short (M13, 2 m), as with the search gate.
    roi_gate_k: float = param(4.0, 0.0, 20.0)
    # -- segmentation (flow -> blobs)
    #: Flow magnitude (px/frame) above which a pixel moves. Low, because the change gate
    #: already drops the noise: 0.2 lost the slow frames at both ends of every stroke.
    threshold: float = param(0.05, 0.0, 10.0, lo_open=True, unit="px/frame")
    #: Gaussian blur of the magnitude before thresholding (sigma, px).
    blur_sigma: float = param(1.0, 0.0, 8.0, unit="px")
    open_size: int = param(3, 0, 15)
    close_size: int = param(5, 0, 15)
    #: Smallest blob (px^2).
    min_area: int = param(12, 1, 10000, unit="px^2", log=True)
    #: Inside the ROI: "peak" measures the fastest part of the blob (the tool, not the
    #: whole arm); "mean" is the seeds' mean over the blob.
    measure: str = param("peak", choices=("mean", "peak"))
    peak_fraction: float = param(0.8, 0.0, 1.0, lo_open=True)
    #: In the window, "peak" counts only pixels whose flow is within this many degrees of
    #: the blob's mean flow (0: any direction). At 5 m the tool sliding over a dark
    #: background line made DIS smear the wrist's pixels into fast sideways flow, 37 degrees
    #: off the blob's mean and the fastest part of it: the arcs read as chords (M10 lost).
    #: MBC bench clips at 4-5 m without passers-by: 0 -> 578/600 shifts, 46/52 messages;
    #: 30 -> 597, 49; 45 -> 595, 48; 60 -> 595, 47.
    peak_cone_deg: float = param(30.0, 0.0, 180.0, hi_open=True)
    # -- tracking and shifts
    #: Tracking threshold T_t (px) between a track's centre and a new blob.
    t_t: float = param(22.5, 0.0, 500.0, lo_open=True, unit="px")
    #: A track survives this long without a blob (s).
    track_gap: float = param(1.0, 0.0, 10.0, unit="s")
    #: Below this speed (px/frame) the sender is still; this many still frames end a stroke.
    v_stop: float = param(0.12, 0.0, 10.0, lo_open=True, unit="px/frame")
    stop_frames: int = param(2, 1, 30)
    #: Angle-shift threshold T_theta (rad) on the sum of the last 3 angle differences.
    t_theta: float = param(math.pi / 2, 0.0, math.pi, lo_open=True, unit="rad")
    #: Frames over which a stroke's direction is measured for the angle shifts, in the
    #: search (``angle_window``) and in a session's window (``session_angle_window``);
    #: 1 is the seeds' per-frame flow angle (see ``ShiftParams.angle_window``).
    angle_window: int = param(1, 1, 8)
    session_angle_window: int = param(3, 1, 8)
    #: In a session, strokes shorter than this fraction of the cross stroke d are jitter
    #: around a dwell, not strokes (the shortest real stroke is d).
    min_stroke: float = param(0.6, 0.0, 2.0)
    # -- ToggleCommunications
    cross_angle_tolerance_deg: float = param(30.0, 0.0, 90.0)
    cross_length_tolerance: float = param(0.45, 0.0, 1.0)
    cross_min_straightness: float = param(0.75, 0.0, 1.0)
    cross_max_residual: float = param(0.3, 0.0, 5.0)
    #: Plausible cross stroke length d (px).
    cross_min_d: float = param(2.5, 0.0, 1000.0, lo_open=True, unit="px")
    cross_max_d: float = param(160.0, 0.0, 4000.0, lo_open=True, unit="px")
    #: The search accepts a cross whose first strokes it missed, up to this many (the
    #: remaining ones must still fit the template): a passer-by behind the sender often
    #: spoils the first strokes. The closing cross (in a session) needs only its last
    #: three strokes.
    cross_max_missing_first: int = param(2, 0, 3)
    #: The whole cross within this many seconds, no pause between its strokes longer than
    #: ``cross_max_pause``: room for a sender at ``clock_max_scale`` times the protocol's
    #: time (3.27 s a cross) resting up to 0.3 s more at each corner, so that one too slow
    #: to read is still seen, and told so, rather than missed.
    cross_max_seconds: float = param(11.0, 0.0, 60.0, lo_open=True, unit="s")
    cross_max_pause: float = param(1.0, 0.0, 10.0, lo_open=True, unit="s")
    #: Probes: where a search track's last ``probe_strokes`` strokes run like consecutive
    #: strokes of the cross, the window is measured like a session (full resolution, flow
    #: faster than a sender left out) over the buffered frames and then live, and a whole
    #: cross seen there opens the session. A passer-by behind the sender breaks its search
    #: track mid-cross. At most ``max_probes`` at once; 0 strokes disables them.
    probe_strokes: int = param(2, 2, 6, off=0)
    max_probes: int = param(3, 1, 16)
    #: No probe on strokes whose mean speed exceeds this many times ``max_sender_speed``
    #: scaled by their own length (taken as the cross's d = alpha * r_c): a person walking
    #: jitters in short fast strokes, and 88 % of the probes on the bench's two-lane clips
    #: were such passers-by's, each one a window measured for a second or more. 0: no limit.
    probe_speed_margin: float = param(1.5, 0.0, 20.0)
    #: After a junk stroke among the symbols, match the strokes that follow against the
    #: closing cross too, holding their symbols meanwhile (a misread lead-out; see
    #: ``MBCDecoder._on_stroke``).
    closing_watch: bool = param(True)
    #: A stroke read as an arc that ended inside this fraction of R, having started 0.15 R
    #: or more further out, may be a misread lead-out: the closing watch starts on it too,
    #: its symbol held and dropped if the closing cross follows. 0: never.
    lead_out_watch_radius: float = param(0.85, 0.0, 1.0)
    #: The closing watch also starts on any arc that runs like one of the closing cross's
    #: strokes (straight, about d long, along its direction): a lead-out read as an arc that
    #: ended on the circle leaves no other trace. Such an arc's symbol comes out a stroke or
    #: two late; none is changed unless the closing cross follows.
    closing_watch_always: bool = param(True)
    #: Before a session opens on a probe's cross, look in the buffered frames for a part of
    #: the view that traced it in step, ``leader_ratio`` times larger or more (the tool,
    #: when the probe's cross was the elbow's; see ``vbc_mbc.leader``), and open on that
    #: part's cross if its window sees one.
    leader_check: bool = param(True)
    #: How much larger than the found cross its leader must read, both measured the same
    #: way (the simulated elbow traces 0.35-0.57 of the tool's cross).
    leader_ratio: float = param(1.4, 1.0, 10.0, lo_open=True)
    #: When the leader's own window sees no cross (the passer-by spoils it there too), open
    #: a tentative session on the leader map's reading (``d_source: "leader"``). Off: on
    #: the two-lane bench clips it read the same messages (3 more exactly, 1 fewer) and lost
    #: a session at 3 m whose probe was right to a "leader" 1.3x larger (session 19).
    leader_from_map: bool = param(False)
    #: ...only if every stroke but one moved the leader at least this fraction of its d.
    leader_map_steady: float = param(0.5, 0.0, 1.0)
    #: A probe that saw a cross waits this many frames for a larger one (the elbow's cross
    #: at 1 m ends a frame or two before the tool's); less than the dwell before the lead-in.
    probe_wait_frames: int = param(3, 0, 60)
    #: A partial cross at least this many times larger than a whole one, its strokes in
    #: step with the whole one's (``follower_sync`` s at both ends), is the tool's and the
    #: whole one its elbow's: at 1 m a passer-by spoils the tool's cross more often than
    #: the elbow's, which is smaller and nearer the base (0: a whole cross always wins).
    follower_ratio: float = param(1.6, 1.0, 10.0, off=0.0)
    follower_sync: float = param(0.2, 0.0, 5.0, lo_open=True, unit="s")
    #: A probe's window is this many stroke lengths larger on every side: its centre comes
    #: from two search strokes, measured at half resolution (at 5 m, ~1 d off).
    probe_slack: float = param(1.0, 0.0, 10.0)
    #: The sender size that pads a probe's window and the session it opens: "last" (the
    #: track's last blob, as a session the search opens) or "largest" (its largest blob
    #: while it moved, forearm and all: the windows are up to 2.6x the area). The hybrid
    #: decoder uses "largest" under its masked LED: with "last" the motion channel of
    #: M01 at 1 m opened no session (docs/hybrid.md, session 11).
    probe_size: str = param("last", choices=("last", "largest"))
    #: In-place probes (``vbc_mbc.inplace``): a search track whose blobs over the last
    #: ``in_place_seconds`` stayed within ``in_place_max_extent`` of its sizes of their
    #: median, their speeds adding up to ``in_place_min_path``-``in_place_max_path`` sizes,
    #: the first third's median centre within ``in_place_max_travel`` sizes of the last
    #: third's, moves like a sender, not like a passer-by. When passers-by spoil both crosses for
    #: the search and its probes, such a track is still where the sender is: its window is
    #: measured over the buffered frames (and then live for ``in_place_live`` s), with the
    #: cross's d guessed as ``in_place_d_per_size`` of the track's size and, failing that,
    #: ``in_place_rung_ratio`` times less (``in_place_rungs`` guesses in all: a window
    #: sized for a d too large takes in the passers-by). Its centre is a guess, so where
    #: the tool was seen while it drew the cross places the cross, and a probe of the usual
    #: size there must see the same cross before the session opens (``d_source``
    #: "in_place"). The window is measured over the last ``in_place_replay`` s of
    #: buffered frames. Checked every ``in_place_every`` search frames; a place probed is
    #: not probed again for ``in_place_cooldown`` s. 0 seconds: off.
    in_place_seconds: float = param(3.0, 0.0, 30.0, unit="s")
    in_place_max_extent: float = param(4.0, 0.0, 50.0, lo_open=True)
    in_place_max_travel: float = param(1.5, 0.0, 50.0)
    in_place_min_path: float = param(2.0, 0.0, 100.0)
    in_place_max_path: float = param(8.0, 0.0, 100.0)
    in_place_d_per_size: float = param(0.3, 0.0, 10.0, lo_open=True)
    in_place_rungs: int = param(3, 1, 10)
    in_place_rung_ratio: float = param(0.75, 0.0, 1.0, lo_open=True, hi_open=True)
    in_place_live: float = param(4.0, 0.0, 60.0, unit="s")
    in_place_replay: float = param(12.0, 0.0, 60.0, unit="s")
    in_place_every: int = param(10, 1, 1000, log=True)
    in_place_cooldown: float = param(10.0, 0.0, 600.0, unit="s")
    #: A probe that sees at least this many of the cross's seven strokes in order, ending
    #: at its centre, with at most ``partial_cross_extras`` spoiled pieces between them
    #: (a passer-by right behind the sender), opens a *tentative* session: its events are
    #: held until ``partial_confirm_symbols`` symbols were read on the circle without a
    #: junk stroke (or the closing cross came), and dropped unseen otherwise. 0 disables.
    partial_cross_min_strokes: int = param(5, 4, 7, off=0)
    partial_cross_extras: int = param(2, 0, 3)
    partial_confirm_symbols: int = param(2, 1, 20)
    # -- protocol geometry (must match the sender's MotionParams)
    alpha: float = param(_MOTION.alpha, 0.0, 1.0, lo_open=True, hi_open=True)
    lvu_per_d: float = param(_MOTION.lvu_per_d, 0.0, 100.0, lo_open=True)
    r_c: float = param(_MOTION.r_c, 0.0, 1.0, lo_open=True, unit="m")
    #: The protocol's cruise TCP speed and acceleration limit (m/s, m/s^2): the shape of
    #: the clock (an arc of k LVU takes k * lvu_length / speed seconds plus its slow
    #: ends), whose rate each session calibrates on its own strokes (``clock_*``).
    speed: float = param(_MOTION.speed, 0.0, MAX_SPEED, lo_open=True, unit="m/s")
    accel: float = param(_MOTION.accel, 0.0, 20.0, lo_open=True, unit="m/s^2")
    #: An arc is read from its length in the flow and from how long it took, mixed with
    #: this weight on the duration (0: the flow alone, 1: the duration alone). The
    #: session's clock (seconds = rate * LVU + slow ends) is calibrated on its own cross
    #: strokes and lead-in, whose lengths are known, then refitted to its confidently read
    #: arcs (ridge regression toward that calibration: ``duration_rate_prior`` and
    #: ``duration_offset_prior`` count as that many readings).
    duration_weight: float = param(0.7, 0.0, 1.0)
    #: The weight on the duration when the readings round apart by more than
    #: ``clock_sigmas`` times their combined uncertainty (the calibrated clock's, and
    #: ``flow_sigma`` of the flow's reading: the unit from the cross) and no passer-by was
    #: in the window during the arc: the geometry then reads the arc (the clock is soft
    #: evidence: a sender's controller may re-time a move). Short of that, in such a
    #: window the clock weighs no more than its uncertainty against the flow's earns it.
    duration_weight_disagreed: float = param(0.1, 0.0, 1.0)
    clock_sigmas: float = param(3.0, 0.0, 10.0, lo_open=True)
    flow_sigma: float = param(0.1, 0.0, 1.0, lo_open=True)
    #: A session's clock runs at a time scale (its strokes' durations over the protocol's)
    #: within this range; a sender outside it is too slow or too fast to read: its session
    #: is not decoded, and a Gap says why.
    clock_min_scale: float = param(0.55, 0.0, 1.0, lo_open=True, hi_open=True)
    clock_max_scale: float = param(3.0, 1.0, 20.0, lo_open=True)
    #: The weight on the duration when both readings round to the same count: the count
    #: is then settled and only how sure it is remains, which the flow, finer on an arc
    #: nothing spoiled, tells better (see "Session 23" in docs/decoder.md).
    duration_weight_agreed: float = param(0.3, 0.0, 1.0)
    #: The clock ran on past a stop: when the flow reads within ``late_stop_fit`` of a
    #: whole count and the duration reads longer than the flow by at most
    #: ``late_stop_excess`` LVU, the readings count as agreed (the dwell's noise, read as
    #: a slow creep, kept the stroke going; a creep adds time, hardly any travel).
    late_stop_excess: float = param(0.8, 0.0, 5.0, unit="LVU")
    late_stop_fit: float = param(0.2, 0.0, 0.5)
    duration_rate_prior: float = param(20.0, 0.0, 1000.0, lo_open=True, log=True)
    duration_offset_prior: float = param(1.0, 0.0, 1000.0, lo_open=True, log=True)
    #: Inside the window, flow faster than this (m/s at the sender's plane, scaled by the
    #: measured cross) is not the sender: the protocol caps the TCP at 0.25 m/s, people
    #: walking behind it move faster. 0 disables the cap.
    max_sender_speed: float = param(0.32, 0.0, 5.0, unit="m/s")
    #: Inside the window, pixels within this many working pixels of flow faster than the
    #: cap are left out too: DIS smears a passer-by's flow over its edges, where it reads
    #: slower than the passer-by but is no sender's. 0 disables it.
    intruder_margin: int = param(2, 0, 32, unit="px")
    #: While such a passer-by is in the window (at least ``intruder_min_px`` working pixels
    #: faster than the cap, specks left out), the sender's blob is measured by the median
    #: of its pixels' flow ("median") instead of ``measure`` ("peak": as without one).
    intruder_measure: str = param("median", choices=("median", "peak"))
    intruder_min_px: int = param(40, 1, 100000, unit="px", log=True)
    #: Inside the window, corners on the sender's tool tracked by their texture
    #: (``vbc_mbc.tooltrack``) read its motion while enough of them agree: "always" (on
    #: every frame; the blob's flow while there are none), "passers_by" (only while a
    #: passer-by is in the window), or "off". A passer-by behind the arm changes the blob's
    #: flow, not the tool's texture, and at the window's working resolution the tool is no
    #: bigger than one flow patch.
    tool_track: str = param("always", choices=("off", "passers_by", "always"))
    #: The corners are seeded only while the sender's blob moves at least this many circle
    #: radii a frame (at cruise speed it moves 0.05 R a frame): slower, a corner on the
    #: still background beside the tool cannot be told from one on it.
    tool_seed_speed: float = param(0.02, 0.0, 1.0, hi_open=True)
    #: With "passers_by", on clear frames the corners are moved by the blob's reading
    #: instead of tracked, and seeded afresh every this many frames the blob moves.
    tool_reseed_frames: int = param(8, 1, 1000)
    #: Pixels a caller marks invalid (``process(..., invalid=mask)``: the hybrid decoder's
    #: masked LED) are left out of the sender's blob where the painting begins or ends
    #: between two frames, and so are this many working pixels around them (the flow
    #: smears over its patch).
    invalid_margin: int = param(1, 0, 32, unit="px")
    #: A stroke is curved like an arc (3 LVU or more) below ``arc_max_straightness``
    #: (chord / path): then it is no lead-out, and if it fits neither the circle nor the
    #: lead-out it is still an arc when it lies on a circle of R within ``arc_fit_rms`` R
    #: (RMS), centred within 0.75 R. 0 disables the latter.
    arc_fit_rms: float = param(0.25, 0.0, 2.0)
    arc_max_straightness: float = param(0.93, 0.0, 1.0, lo_open=True)
    # -- the communication window
    #: ROI half-size = R * (1 + roi_margin) + roi_pad * the sender's size (the equivalent
    #: radius of its fastest-moving part): the whole moving tool must stay inside, wherever
    #: it is on the circle, or the clipped blob under-measures the arcs.
    roi_margin: float = param(0.45, 0.0, 3.0)
    roi_pad: float = param(1.0, 0.0, 10.0)
    #: In a window, flow that would carry the sender's integrated position further than
    #: this many R from the centre, outwards, is not the sender's (0: off). Measured on
    #: the two-lane bench clips, 1.45 against off: the same messages, 12 fewer shifts
    #: (the strokes a passer-by spoiled stay spoiled), so it is off.
    roi_position_limit: float = param(0.0, 0.0, 10.0)
    #: When the look-back finds no cross before the one just seen, a straight stroke
    #: like the lead-in (from the centre to the circle's right, R long) is tried as a
    #: session's start, sized by the cross just seen; it must close there, every stroke
    #: an arc, a lead-in or the lead-out.
    lookback_lead_in: bool = param(True)
    #: The window is measured downscaled so that the circle's radius is at most this many
    #: working pixels (0: always full resolution). Flow precision relative to the circle
    #: stays that of a sender at ~4 m while the cost no longer grows as the sender nears.
    roi_work_radius: float = param(10.0, 8.0, 200.0, off=0.0, unit="px")
    #: An arc's points stay within this fraction of R from the circle.
    arc_tolerance: float = param(0.4, 0.0, 2.0)
    #: A stroke ending closer than this fraction of R to the centre is the lead-out.
    lead_out_radius: float = param(0.62, 0.0, 1.0)
    #: Refine one LVU with the lead-in (a straight stroke of R = d / alpha) besides the cross.
    calibrate_with_lead_in: bool = param(True)
    #: A lead-in stroke that runs on along the circle for at least this many LVU past the
    #: point where its radial ray meets the circle is split there: the rest is the first arc.
    lead_in_min_arc: float = param(0.5, 0.0, 10.0, lo_open=True, unit="LVU")
    #: A lead-in pieced together (its first piece stopped short of the circle) that ran
    #: into the first arc is split where its path leaves the first piece's ray by this
    #: fraction of R, and that corner is put on the circle: the flow that cut it short
    #: (a passer-by right behind the tool) under-read it, so where its positions reach
    #: the circle's radius is part of the way round the first arc, and the arc reads
    #: short (docs/decoder.md, Session 32, has the case). 0: the circle's radius places
    #: the corner, as for a lead-in in one piece.
    lead_in_ray_tolerance: float = param(0.15, 0.0, 1.0)
    #: A lead-in that stopped short of the circle, when what follows does not finish it, is
    #: still the whole lead-in if it lasted as long (its R in LVU on the session's clock,
    #: within this fraction): a passer-by right behind the tool made the flow under-read
    #: it. The sender is then put on the circle where it points (0: off).
    lead_in_clock: float = param(0.25, 0.0, 1.0, hi_open=True)
    #: A session opened on a probe's cross whose window saw the sender (its tool's corners,
    #: else its blob) further than this many R, on either axis, from where its integrated
    #: motion put it while it drew the cross gets a window that covers both places: the
    #: probe's centre came from two half-resolution search strokes. 0: off.
    probe_widen: float = param(0.6, 0.0, 10.0)
    #: A lead-out that ran further than the way to the cross's top tip by
    #: ``lead_in_min_arc`` LVU starts with the last arc (no stop showed between them): that
    #: part is split off and read as a symbol.
    lead_out_split: bool = param(True)
    #: Each piece of a stroke cut at a corner as two of the cross's strokes is at least this
    #: straight (chord / path). The arm dwells at the corner, and at 5 m in dim light the
    #: noise of those still frames alone took the second piece to 0.85 (M02's closing up
    #: and right strokes read as one and the session never closed).
    corner_piece_straightness: float = param(0.8, 0.0, 1.0, lo_open=True)
    #: Weight per unit length of the cross's path against the lead-in's in that refinement.
    cross_weight: float = param(0.25, 0.0, 10.0)
    #: In the ROI, blobs with fewer measured pixels than this fraction of the sender's at
    #: the lock are noise (a dwelling sender must read as still).
    min_blob_fraction: float = param(0.1, 0.0, 1.0)
    #: An arc shorter than this (LVU) is held back: if the next arc runs the same way round
    #: the circle within ``piece_gap`` s, the two are one symbol a false stop cut. 0: off.
    piece_lvu: float = param(0.65, 0.0, 10.0, unit="LVU")
    piece_gap: float = param(0.35, 0.0, 5.0, unit="s")
    #: A 1 read below this (LVU) is held back like a piece too: the parser never doubts a
    #: 1 read below 1 (no count lies below it), so a piece of a longer arc an occluder cut
    #: would otherwise be taken as a sure 1 at once. If nothing joins it, it is a symbol of
    #: its own, or a ``Gap`` when a passer-by's flow was in the window since its start and
    #: the pause before the next stroke could have hidden the rest of a 2. 0: off.
    piece_doubt_lvu: float = param(0.8, 0.0, 1.0, unit="LVU")
    #: Two arcs are joined as one only if the second starts within this (LVU of the
    #: circle, on the session's clock: the time between them at the sender's pace added)
    #: of where the first stopped, on its way round: a stroke that starts elsewhere
    #: follows motion nobody saw (a reversal may hide there), and the two are a ``Gap``.
    piece_jump_lvu: float = param(0.5, 0.0, 10.0, unit="LVU")
    #: Decision-directed calibration: measured LVU = gain * LVU + offset, fitted to the
    #: session's confidently read arcs; the gain within 1 +- this, the offset within
    #: 3x this in LVU (0: off).
    arc_gain_limit: float = param(0.1, 0.0, 0.5, hi_open=True)
    #: That fit is a weighted ridge regression from the first arc on: each arc weighs
    #: 1 / its LVU (a long arc's error grows with it, and one long arc must not set the
    #: gain alone), and the prior gain 1 and offset 0 count as observations of these
    #: weights, so that a few short arcs do not extrapolate their noise to a long one.
    arc_gain_prior: float = param(0.5, 0.0, 1000.0, lo_open=True, log=True)
    arc_offset_prior: float = param(0.1, 0.0, 1000.0, lo_open=True, log=True)
    #: How an arc's length is measured in the window's flow: "plane", the angle it swept
    #: about the circle's centre in the sender's drawing plane (the image undistorted by
    #: the cross's own foreshortening, ``toggle.cross_plane``); "image", that angle in the
    #: image; "path", its path length over one LVU from the cross. The angle needs no
    #: length unit and noise across the arc turns none of it; see docs/decoder.md
    #: (Session 32) for how they were compared.
    arc_reading: str = param("plane", choices=("plane", "image", "path"))
    #: The angle is undefined where the path comes near the centre: a stroke with a point
    #: within this fraction of its median distance from the centre is read by its path.
    sweep_min_radius: float = param(0.5, 0.0, 1.0, hi_open=True)
    #: The relative uncertainty of an arc read by its angle, in place of ``flow_sigma``
    #: (which is the path length's: the unit from the cross) when the clock's weight is
    #: set by the two readings' uncertainties. The angle needs no unit from the cross, so it
    #: is the surer reading of the two: at ``flow_sigma`` the clock would outweigh it on a
    #: sender faster than the protocol. Chosen on dev; the measurements are in
    #: docs/decoder.md ("Session 32", the angle reading).
    sweep_sigma: float = param(0.05, 0.0, 1.0, lo_open=True)
    #: Strokes that fit nothing before the lock is released.
    max_junk: int = param(2, 0, 100)
    #: A junk stroke among the symbols that lasted as long as an arc of this many LVU (by
    #: the session's clock; the lead-in's own travel added to one that should have been
    #: the lead-in) may have carried a symbol: a ``Gap`` is emitted, and the parser reads
    #: nothing more of the session (a 1-LVU run after a lost symbol reads as a valid
    #: ``Atomic -> Halt``). 0: never.
    gap_lvu: float = param(1.0, 0.0, 100.0, unit="LVU")
    #: A stroke in a session that fits neither the circle nor the lead-out but runs the
    #: other way round from the arc before it (the sender reverses at every symbol) is an
    #: arc whose path a passer-by spoiled: it is read from its duration alone, with a
    #: confidence of at most ``rescue_confidence`` (below the parser's trust, so that the
    #: parser may still correct it), and is not junk; at most ``max_rescued_arcs`` per
    #: session (a session whose strokes keep needing it is not being read; 0: off).
    max_rescued_arcs: int = param(2, 0, 100)
    rescue_confidence: float = param(0.4, 0.0, 1.0)
    #: No motion for this long (s) in a session: the sender is lost.
    lost_timeout: float = param(2.0, 0.0, 60.0, lo_open=True, unit="s")
    #: Seconds of frames kept to re-measure the cross at full resolution.
    buffer_seconds: float = param(6.0, 0.0, 60.0, lo_open=True, unit="s")
    #: A session read back from the frames before a cross (``lookback_seconds``) that
    #: ends drawing its closing cross, at least this many of its strokes done in order,
    #: goes on live (the search sees a cross before the window has its last stroke).
    #: 0: such a session is dropped.
    lookback_live_strokes: int = param(4, 0, 7)
    #: Seconds of frames before a cross read back in its window when a session opens, to
    #: find the session it may close (its opening cross spoiled; see ``_look_back``). The
    #: frames are kept while searching: 640x480 grey is 9.2 MB a second (0: off).
    lookback_seconds: float = param(30.0, 0.0, 60.0, unit="s")
    #: A session released before its lead-out (the sender lost, junk, a hole in the video)
    #: leaves a sender still drawing the rest of its message and then its closing cross,
    #: which looks like an opening one: for this long (s) after the release, the first
    #: cross in that session's window, of its size, is taken as its closing cross and
    #: opens nothing (0: off; see ``MBCDecoder._closes_released``).
    release_memory_seconds: float = param(30.0, 0.0, 120.0, unit="s")

    def __post_init__(self) -> None:
        check_fields(self, DecoderConfigError, "mbc decoder parameter")
        # what one field's range cannot say
        if self.cross_min_d > self.cross_max_d:
            raise DecoderConfigError(f"cross_min_d ({self.cross_min_d}) must not exceed "
                                     f"cross_max_d ({self.cross_max_d})", "cross_min_d")
        if self.in_place_min_path > self.in_place_max_path:
            raise DecoderConfigError(f"in_place_min_path ({self.in_place_min_path}) must not "
                                     f"exceed in_place_max_path ({self.in_place_max_path})",
                                     "in_place_min_path")

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any] | None) -> MBCDecoderConfig:
        """Build from a mapping (TOML table); unknown keys, wrong types and values out of
        range are a :class:`DecoderConfigError` naming the key."""
        return cls(**check_mapping(cls, mapping, DecoderConfigError, "mbc decoder parameter"))

    def to_dict(self) -> dict[str, Any]:
        """Plain dict of every parameter (the modality's ``decoder_defaults``)."""
        return dataclasses.asdict(self)
