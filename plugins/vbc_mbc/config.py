"""The MBC decoder's parameters: one frozen dataclass with documented defaults.

Pixel quantities are in pixels (per frame) of the *full-resolution* input, whatever the
search downscale; the decoder converts. ``from_mapping`` builds it from a ``--config`` TOML
table and rejects unknown keys, so a typo never silently falls back to a default.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from .params import MotionParams

_MOTION = MotionParams()


class DecoderConfigError(ValueError):
    """A decoder parameter is unknown or out of range."""


@dataclass(frozen=True)
class MBCDecoderConfig:
    """Tuning of the MBC decoder (defaults fit a 640x480 camera at 1-5 m)."""

    # -- optical flow
    #: "dis" (fast default) or "farneback" (the seeds' method).
    flow: str = "dis"
    #: Downscale of the full-frame search for a sender (1/2: 4x fewer pixels).
    search_scale: float = 0.5
    #: DIS preset and finest pyramid level for the search and inside the ROI.
    search_preset: str = "ultrafast"
    search_finest_scale: int = 1
    #: DIS patch stride in the search (0: the preset's, 4 for ultrafast).
    search_patch_stride: int = 0
    #: The search measures the flow over this many frames, once every that many frames
    #: (reported per frame): a slow sender moves that much farther between the two, and
    #: the search costs that much less. Every frame is still buffered and a session's
    #: window is measured on every frame. 1: every frame.
    search_frame_step: int = 1
    #: The search flow is computed only over the box of changed pixels, padded by this
    #: many search pixels (-1: always the whole frame).
    search_crop_pad: int = 16
    roi_preset: str = "ultrafast"
    roi_finest_scale: int = 0
    #: DIS patch stride inside the window (0: the preset's, 4 for ultrafast). DIS is over
    #: 40 % of a window frame's time; see decoder.md for what a larger stride costs.
    roi_patch_stride: int = 0
    #: Gaussian blur of the grey frames before the flow (sigma, px of the flow image; 0: off).
    pre_blur: float = 1.0
    # -- change gate (drops DIS's invented flow on flat, noisy background)
    #: Frames between the two images differenced, and the threshold in noise sigmas.
    gate_lag: int = 3
    #: Search gate: at 2 sigmas about 5 % of the noise pixels pass and the tracker drowns
    #: in noise tracks; 4 keeps 3-6 tracks on a still scene and every sender out to 5 m.
    gate_k: float = 4.0
    #: Window gate (locked), tunable on its own; at 2 a dim 1 m clip broke one arc into
    #: noise strokes, at 4 the arcs read 2-3 % short (M13, 2 m), as with the search gate.
    roi_gate_k: float = 4.0
    # -- segmentation (flow -> blobs)
    #: Flow magnitude (px/frame) above which a pixel moves. Low, because the change gate
    #: already drops the noise: 0.2 lost the slow frames at both ends of every stroke.
    threshold: float = 0.05
    #: Gaussian blur of the magnitude before thresholding (sigma, px).
    blur_sigma: float = 1.0
    open_size: int = 3
    close_size: int = 5
    #: Smallest blob (px^2).
    min_area: int = 12
    #: Inside the ROI: "peak" measures the fastest part of the blob (the tool, not the
    #: whole arm); "mean" is the seeds' mean over the blob.
    measure: str = "peak"
    peak_fraction: float = 0.8
    #: In the window, "peak" counts only pixels whose flow is within this many degrees of
    #: the blob's mean flow (0: any direction). At 5 m the tool sliding over a dark
    #: background line made DIS smear the wrist's pixels into fast sideways flow, 37 degrees
    #: off the blob's mean and the fastest part of it: the arcs read as chords (M10 lost).
    #: MBC bench clips at 4-5 m without passers-by: 0 -> 578/600 shifts, 46/52 messages;
    #: 30 -> 597, 49; 45 -> 595, 48; 60 -> 595, 47.
    peak_cone_deg: float = 30.0
    # -- tracking and shifts
    #: Tracking threshold T_t (px) between a track's centre and a new blob.
    t_t: float = 22.5
    #: A track survives this long without a blob (s).
    track_gap: float = 1.0
    #: Below this speed (px/frame) the sender is still; this many still frames end a stroke.
    v_stop: float = 0.12
    stop_frames: int = 2
    #: Angle-shift threshold T_theta (rad) on the sum of the last 3 angle differences.
    t_theta: float = math.pi / 2
    #: Frames over which a stroke's direction is measured for the angle shifts, in the
    #: search (``angle_window``) and in a session's window (``session_angle_window``);
    #: 1 is the seeds' per-frame flow angle (see ``ShiftParams.angle_window``).
    angle_window: int = 1
    session_angle_window: int = 3
    #: In a session, strokes shorter than this fraction of the cross stroke d are jitter
    #: around a dwell, not strokes (the shortest real stroke is d).
    min_stroke: float = 0.6
    # -- ToggleCommunications
    cross_angle_tolerance_deg: float = 30.0
    cross_length_tolerance: float = 0.45
    cross_min_straightness: float = 0.75
    cross_max_residual: float = 0.3
    #: Plausible cross stroke length d (px).
    cross_min_d: float = 2.5
    cross_max_d: float = 160.0
    #: The search accepts a cross whose first strokes it missed, up to this many (the
    #: remaining ones must still fit the template): a passer-by behind the sender often
    #: spoils the first strokes. The closing cross (in a session) needs only its last
    #: three strokes.
    cross_max_missing_first: int = 2
    #: The whole cross within this many seconds, no pause between its strokes longer than
    #: ``cross_max_pause``: room for a sender at ``clock_max_scale`` times the protocol's
    #: time (3.27 s a cross) resting up to 0.3 s more at each corner, so that one too slow
    #: to read is still seen, and told so, rather than missed.
    cross_max_seconds: float = 11.0
    cross_max_pause: float = 1.0
    #: Probes: where a search track's last ``probe_strokes`` strokes run like consecutive
    #: strokes of the cross, the window is measured like a session (full resolution, flow
    #: faster than a sender left out) over the buffered frames and then live, and a whole
    #: cross seen there opens the session. A passer-by behind the sender breaks its search
    #: track mid-cross. At most ``max_probes`` at once; 0 strokes disables them.
    probe_strokes: int = 2
    max_probes: int = 3
    #: No probe on strokes whose mean speed exceeds this many times ``max_sender_speed``
    #: scaled by their own length (taken as the cross's d = alpha * r_c): a person walking
    #: jitters in short fast strokes, and 88 % of the probes on the bench's two-lane clips
    #: were such passers-by's, each one a window measured for a second or more. 0: no limit.
    probe_speed_margin: float = 1.5
    #: After a junk stroke among the symbols, match the strokes that follow against the
    #: closing cross too, holding their symbols meanwhile (a misread lead-out; see
    #: ``MBCDecoder._on_stroke``).
    closing_watch: bool = True
    #: A stroke read as an arc that ended inside this fraction of R, having started 0.15 R
    #: or more further out, may be a misread lead-out: the closing watch starts on it too,
    #: its symbol held and dropped if the closing cross follows. 0: never.
    lead_out_watch_radius: float = 0.85
    #: The closing watch also starts on any arc that runs like one of the closing cross's
    #: strokes (straight, about d long, along its direction): a lead-out read as an arc that
    #: ended on the circle leaves no other trace. Such an arc's symbol comes out a stroke or
    #: two late; none is changed unless the closing cross follows.
    closing_watch_always: bool = True
    #: Before a session opens on a probe's cross, look in the buffered frames for a part of
    #: the view that traced it in step, ``leader_ratio`` times larger or more (the tool,
    #: when the probe's cross was the elbow's; see ``vbc_mbc.leader``), and open on that
    #: part's cross if its window sees one.
    leader_check: bool = True
    #: How much larger than the found cross its leader must read, both measured the same
    #: way (the simulated elbow traces 0.35-0.57 of the tool's cross).
    leader_ratio: float = 1.4
    #: When the leader's own window sees no cross (the passer-by spoils it there too), open
    #: a tentative session on the leader map's reading (``d_source: "leader"``). Off: on
    #: the two-lane bench clips it read the same messages (3 more exactly, 1 fewer) and lost
    #: a session at 3 m whose probe was right to a "leader" 1.3x larger (session 19).
    leader_from_map: bool = False
    #: ...only if every stroke but one moved the leader at least this fraction of its d.
    leader_map_steady: float = 0.5
    #: A probe that saw a cross waits this many frames for a larger one (the elbow's cross
    #: at 1 m ends a frame or two before the tool's); less than the dwell before the lead-in.
    probe_wait_frames: int = 3
    #: A partial cross at least this many times larger than a whole one, its strokes in
    #: step with the whole one's (``follower_sync`` s at both ends), is the tool's and the
    #: whole one its elbow's: at 1 m a passer-by spoils the tool's cross more often than
    #: the elbow's, which is smaller and nearer the base (0: a whole cross always wins).
    follower_ratio: float = 1.6
    follower_sync: float = 0.2
    #: A probe's window is this many stroke lengths larger on every side: its centre comes
    #: from two search strokes, measured at half resolution (at 5 m, ~1 d off).
    probe_slack: float = 1.0
    #: The sender size that pads a probe's window and the session it opens: "last" (the
    #: track's last blob, as a session the search opens) or "largest" (its largest blob
    #: while it moved, forearm and all: the windows are up to 2.6x the area). The hybrid
    #: decoder uses "largest" under its masked LED: with "last" the motion channel of
    #: M01 at 1 m opened no session (docs/hybrid.md, session 11).
    probe_size: str = "last"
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
    in_place_seconds: float = 3.0
    in_place_max_extent: float = 4.0
    in_place_max_travel: float = 1.5
    in_place_min_path: float = 2.0
    in_place_max_path: float = 8.0
    in_place_d_per_size: float = 0.3
    in_place_rungs: int = 3
    in_place_rung_ratio: float = 0.75
    in_place_live: float = 4.0
    in_place_replay: float = 12.0
    in_place_every: int = 10
    in_place_cooldown: float = 10.0
    #: A probe that sees at least this many of the cross's seven strokes in order, ending
    #: at its centre, with at most ``partial_cross_extras`` spoiled pieces between them
    #: (a passer-by right behind the sender), opens a *tentative* session: its events are
    #: held until ``partial_confirm_symbols`` symbols were read on the circle without a
    #: junk stroke (or the closing cross came), and dropped unseen otherwise. 0 disables.
    partial_cross_min_strokes: int = 5
    partial_cross_extras: int = 2
    partial_confirm_symbols: int = 2
    # -- protocol geometry (must match the sender's MotionParams)
    alpha: float = _MOTION.alpha
    lvu_per_d: float = _MOTION.lvu_per_d
    r_c: float = _MOTION.r_c
    #: The protocol's cruise TCP speed and acceleration limit (m/s, m/s^2): the shape of
    #: the clock (an arc of k LVU takes k * lvu_length / speed seconds plus its slow
    #: ends), whose rate each session calibrates on its own strokes (``clock_*``).
    speed: float = _MOTION.speed
    accel: float = _MOTION.accel
    #: An arc is read from its length in the flow and from how long it took, mixed with
    #: this weight on the duration (0: the flow alone, 1: the duration alone). The
    #: session's clock (seconds = rate * LVU + slow ends) is calibrated on its own cross
    #: strokes and lead-in, whose lengths are known, then refitted to its confidently read
    #: arcs (ridge regression toward that calibration: ``duration_rate_prior`` and
    #: ``duration_offset_prior`` count as that many readings).
    duration_weight: float = 0.7
    #: The weight on the duration when the readings round apart by more than
    #: ``clock_sigmas`` times their combined uncertainty (the calibrated clock's, and
    #: ``flow_sigma`` of the flow's reading: the unit from the cross) and no passer-by was
    #: in the window during the arc, or when the session's clock was never calibrated:
    #: the geometry then reads the arc (the clock is soft evidence: a sender's controller
    #: may re-time a move).
    duration_weight_disagreed: float = 0.1
    clock_sigmas: float = 3.0
    flow_sigma: float = 0.1
    #: A session's clock runs at a time scale (its strokes' durations over the protocol's)
    #: within this range; a sender outside it is too slow or too fast to read: its cross
    #: opens no session and a Gap says why.
    clock_min_scale: float = 0.55
    clock_max_scale: float = 3.0
    #: The weight on the duration when both readings round to the same count: the count
    #: is then settled and only how sure it is remains, which the flow, finer on an arc
    #: nothing spoiled, tells better (see "Session 23" in docs/decoder.md).
    duration_weight_agreed: float = 0.3
    #: The clock ran on past a stop: when the flow reads within ``late_stop_fit`` of a
    #: whole count and the duration reads longer than the flow by at most
    #: ``late_stop_excess`` LVU, the readings count as agreed (the dwell's noise, read as
    #: a slow creep, kept the stroke going; a creep adds time, hardly any travel).
    late_stop_excess: float = 0.8
    late_stop_fit: float = 0.2
    duration_rate_prior: float = 20.0
    duration_offset_prior: float = 1.0
    #: Inside the window, flow faster than this (m/s at the sender's plane, scaled by the
    #: measured cross) is not the sender: the protocol caps the TCP at 0.25 m/s, people
    #: walking behind it move faster. 0 disables the cap.
    max_sender_speed: float = 0.32
    #: Inside the window, pixels within this many working pixels of flow faster than the
    #: cap are left out too: DIS smears a passer-by's flow over its edges, where it reads
    #: slower than the passer-by but is no sender's. 0 disables it.
    intruder_margin: int = 2
    #: While such a passer-by is in the window (at least ``intruder_min_px`` working pixels
    #: faster than the cap, specks left out), the sender's blob is measured by the median
    #: of its pixels' flow ("median") instead of ``measure`` ("peak": as without one).
    intruder_measure: str = "median"
    intruder_min_px: int = 40
    #: Inside the window, corners on the sender's tool tracked by their texture
    #: (``vbc_mbc.tooltrack``) read its motion while enough of them agree: "always" (on
    #: every frame; the blob's flow while there are none), "passers_by" (only while a
    #: passer-by is in the window), or "off". A passer-by behind the arm changes the blob's
    #: flow, not the tool's texture, and at the window's working resolution the tool is no
    #: bigger than one flow patch.
    tool_track: str = "always"
    #: The corners are seeded only while the sender's blob moves at least this many circle
    #: radii a frame (at cruise speed it moves 0.05 R a frame): slower, a corner on the
    #: still background beside the tool cannot be told from one on it.
    tool_seed_speed: float = 0.02
    #: With "passers_by", on clear frames the corners are moved by the blob's reading
    #: instead of tracked, and seeded afresh every this many frames the blob moves.
    tool_reseed_frames: int = 8
    #: Pixels a caller marks invalid (``process(..., invalid=mask)``: the hybrid decoder's
    #: masked LED) are left out of the sender's blob where the painting begins or ends
    #: between two frames, and so are this many working pixels around them (the flow
    #: smears over its patch).
    invalid_margin: int = 1
    #: A stroke is curved like an arc (3 LVU or more) below ``arc_max_straightness``
    #: (chord / path): then it is no lead-out, and if it fits neither the circle nor the
    #: lead-out it is still an arc when it lies on a circle of R within ``arc_fit_rms`` R
    #: (RMS), centred within 0.75 R. 0 disables the latter.
    arc_fit_rms: float = 0.25
    arc_max_straightness: float = 0.93
    # -- the communication window
    #: ROI half-size = R * (1 + roi_margin) + roi_pad * the sender's size (the equivalent
    #: radius of its fastest-moving part): the whole moving tool must stay inside, wherever
    #: it is on the circle, or the clipped blob under-measures the arcs.
    roi_margin: float = 0.45
    roi_pad: float = 1.0
    #: In a window, flow that would carry the sender's integrated position further than
    #: this many R from the centre, outwards, is not the sender's (0: off). Measured on
    #: the two-lane bench clips, 1.45 against off: the same messages, 12 fewer shifts
    #: (the strokes a passer-by spoiled stay spoiled), so it is off.
    roi_position_limit: float = 0.0
    #: When the look-back finds no cross before the one just seen, a straight stroke
    #: like the lead-in (from the centre to the circle's right, R long) is tried as a
    #: session's start, sized by the cross just seen; it must close there, every stroke
    #: an arc, a lead-in or the lead-out.
    lookback_lead_in: bool = True
    #: The window is measured downscaled so that the circle's radius is at most this many
    #: working pixels (0: always full resolution). Flow precision relative to the circle
    #: stays that of a sender at ~4 m while the cost no longer grows as the sender nears.
    roi_work_radius: float = 10.0
    #: An arc's points stay within this fraction of R from the circle.
    arc_tolerance: float = 0.4
    #: A stroke ending closer than this fraction of R to the centre is the lead-out.
    lead_out_radius: float = 0.62
    #: Refine one LVU with the lead-in (a straight stroke of R = d / alpha) besides the cross.
    calibrate_with_lead_in: bool = True
    #: A lead-in stroke that runs on along the circle for at least this many LVU past the
    #: point where its radial ray meets the circle is split there: the rest is the first arc.
    lead_in_min_arc: float = 0.5
    #: A lead-in that stopped short of the circle, when what follows does not finish it, is
    #: still the whole lead-in if it lasted as long (its R in LVU on the session's clock,
    #: within this fraction): a passer-by right behind the tool made the flow under-read
    #: it. The sender is then put on the circle where it points (0: off).
    lead_in_clock: float = 0.25
    #: A session opened on a probe's cross whose window saw the sender (its tool's corners,
    #: else its blob) further than this many R, on either axis, from where its integrated
    #: motion put it while it drew the cross gets a window that covers both places: the
    #: probe's centre came from two half-resolution search strokes. 0: off.
    probe_widen: float = 0.6
    #: A lead-out that ran further than the way to the cross's top tip by
    #: ``lead_in_min_arc`` LVU starts with the last arc (no stop showed between them): that
    #: part is split off and read as a symbol.
    lead_out_split: bool = True
    #: Each piece of a stroke cut at a corner as two of the cross's strokes is at least this
    #: straight (chord / path). The arm dwells at the corner, and at 5 m in dim light the
    #: noise of those still frames alone took the second piece to 0.85 (M02's closing up
    #: and right strokes read as one and the session never closed).
    corner_piece_straightness: float = 0.8
    #: Weight per unit length of the cross's path against the lead-in's in that refinement.
    cross_weight: float = 0.25
    #: In the ROI, blobs with fewer measured pixels than this fraction of the sender's at
    #: the lock are noise (a dwelling sender must read as still).
    min_blob_fraction: float = 0.1
    #: An arc shorter than this (LVU) is held back: if the next arc runs the same way round
    #: the circle within ``piece_gap`` s, the two are one symbol a false stop cut. 0: off.
    piece_lvu: float = 0.65
    piece_gap: float = 0.35
    #: Decision-directed calibration: measured LVU = gain * LVU + offset, fitted to the
    #: session's confidently read arcs; the gain within 1 +- this, the offset within
    #: 3x this in LVU (0: off).
    arc_gain_limit: float = 0.1
    #: That fit is a weighted ridge regression from the first arc on: each arc weighs
    #: 1 / its LVU (a long arc's error grows with it, and one long arc must not set the
    #: gain alone), and the prior gain 1 and offset 0 count as observations of these
    #: weights, so that a few short arcs do not extrapolate their noise to a long one.
    arc_gain_prior: float = 0.5
    arc_offset_prior: float = 0.1
    #: Strokes that fit nothing before the lock is released.
    max_junk: int = 2
    #: A junk stroke among the symbols that lasted as long as an arc of this many LVU (by
    #: the session's clock; the lead-in's own travel added to one that should have been
    #: the lead-in) may have carried a symbol: a ``Gap`` is emitted, and the parser reads
    #: nothing more of the session (a 1-LVU run after a lost symbol reads as a valid
    #: ``Atomic -> Halt``). 0: never.
    gap_lvu: float = 1.0
    #: A stroke in a session that fits neither the circle nor the lead-out but runs the
    #: other way round from the arc before it (the sender reverses at every symbol) is an
    #: arc whose path a passer-by spoiled: it is read from its duration alone, with a
    #: confidence of at most ``rescue_confidence`` (below the parser's trust, so that the
    #: parser may still correct it), and is not junk; at most ``max_rescued_arcs`` per
    #: session (a session whose strokes keep needing it is not being read; 0: off).
    max_rescued_arcs: int = 2
    rescue_confidence: float = 0.4
    #: No motion for this long (s) in a session: the sender is lost.
    lost_timeout: float = 2.0
    #: Seconds of frames kept to re-measure the cross at full resolution.
    buffer_seconds: float = 6.0
    #: A session read back from the frames before a cross (``lookback_seconds``) that
    #: ends drawing its closing cross, at least this many of its strokes done in order,
    #: goes on live (the search sees a cross before the window has its last stroke).
    #: 0: such a session is dropped.
    lookback_live_strokes: int = 4
    #: Seconds of frames before a cross read back in its window when a session opens, to
    #: find the session it may close (its opening cross spoiled; see ``_look_back``). The
    #: frames are kept while searching: 640x480 grey is 9.2 MB a second (0: off).
    lookback_seconds: float = 30.0

    def __post_init__(self) -> None:
        if self.flow not in ("dis", "farneback"):
            raise DecoderConfigError(f"flow must be 'dis' or 'farneback', got {self.flow!r}")
        if self.measure not in ("mean", "peak"):
            raise DecoderConfigError(f"measure must be 'mean' or 'peak', got {self.measure!r}")
        if not 0.05 <= self.search_scale <= 1.0:
            raise DecoderConfigError(f"search_scale must be in [0.05, 1], got {self.search_scale}")
        for name in ("threshold", "t_t", "v_stop", "lost_timeout", "lvu_per_d", "buffer_seconds",
                     "lead_in_min_arc"):
            if not getattr(self, name) > 0:
                raise DecoderConfigError(f"{name} must be > 0, got {getattr(self, name)}")
        if not 0.0 < self.alpha < 1.0:
            raise DecoderConfigError(f"alpha must be in (0, 1), got {self.alpha}")
        if (self.gate_lag < 1 or self.gate_k < 0 or self.roi_gate_k < 0
                or self.pre_blur < 0):
            raise DecoderConfigError("gate_lag must be >= 1, gate_k, roi_gate_k and pre_blur "
                                     ">= 0")
        if self.probe_strokes != 0 and not 2 <= self.probe_strokes <= 6:
            raise DecoderConfigError("probe_strokes must be 0 (off) or 2-6")
        if not 1 <= self.search_frame_step <= 4:
            raise DecoderConfigError("search_frame_step must be in [1, 4]")
        if not (0 <= self.search_patch_stride <= 8 and 0 <= self.roi_patch_stride <= 8):
            raise DecoderConfigError("search_patch_stride and roi_patch_stride must be in "
                                     "[0, 8] (0: the preset's; at most the patch size)")
        if self.follower_ratio != 0 and not self.follower_ratio >= 1:
            raise DecoderConfigError(
                f"follower_ratio must be 0 (off) or >= 1, got {self.follower_ratio}")
        if not self.follower_sync > 0:
            raise DecoderConfigError(f"follower_sync must be > 0, got {self.follower_sync}")
        if self.probe_wait_frames < 0:
            raise DecoderConfigError("probe_wait_frames must be >= 0")
        if not 0.0 <= self.arc_gain_limit < 0.5:
            raise DecoderConfigError(f"arc_gain_limit must be in [0, 0.5), got "
                                     f"{self.arc_gain_limit}")
        if not (self.arc_gain_prior > 0.0 and self.arc_offset_prior > 0.0):
            raise DecoderConfigError("arc_gain_prior and arc_offset_prior must be > 0, got "
                                     f"{self.arc_gain_prior} and {self.arc_offset_prior}")
        if self.late_stop_excess < 0 or not 0.0 <= self.late_stop_fit <= 0.5:
            raise DecoderConfigError("late_stop_excess must be >= 0 and late_stop_fit in "
                                     f"[0, 0.5], got {self.late_stop_excess}, "
                                     f"{self.late_stop_fit}")
        for name in ("duration_weight", "duration_weight_agreed", "duration_weight_disagreed"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise DecoderConfigError(f"{name} must be in [0, 1], got "
                                         f"{getattr(self, name)}")
        if self.speed <= 0 or self.accel <= 0 or self.duration_rate_prior <= 0 \
                or self.duration_offset_prior <= 0:
            raise DecoderConfigError("speed, accel and the duration priors must be > 0")
        if not (self.cross_max_seconds > 0 and self.cross_max_pause > 0):
            raise DecoderConfigError("cross_max_seconds and cross_max_pause must be > 0")
        if not (self.clock_sigmas > 0 and self.flow_sigma > 0
                and 0 < self.clock_min_scale < 1 < self.clock_max_scale):
            raise DecoderConfigError("clock_sigmas and flow_sigma must be > 0 and "
                                     "0 < clock_min_scale < 1 < clock_max_scale")
        if self.intruder_measure not in ("median", "peak"):
            raise DecoderConfigError("intruder_measure must be 'median' or 'peak', got "
                                     f"{self.intruder_measure!r}")
        if (self.intruder_margin < 0 or self.probe_slack < 0 or self.intruder_min_px < 1
                or self.invalid_margin < 0 or self.probe_speed_margin < 0):
            raise DecoderConfigError("intruder_margin, invalid_margin, probe_slack and "
                                     "probe_speed_margin must be >= 0, intruder_min_px >= 1")
        if self.arc_fit_rms < 0 or not 0 < self.arc_max_straightness <= 1:
            raise DecoderConfigError("arc_fit_rms must be >= 0 and arc_max_straightness "
                                     "within (0, 1]")
        if self.partial_cross_min_strokes != 0 and not 4 <= self.partial_cross_min_strokes <= 7:
            raise DecoderConfigError("partial_cross_min_strokes must be 0 (off) or 4-7, got "
                                     f"{self.partial_cross_min_strokes}")
        if not 0 <= self.partial_cross_extras <= 3 or self.partial_confirm_symbols < 1:
            raise DecoderConfigError("partial_cross_extras must be in [0, 3] and "
                                     "partial_confirm_symbols >= 1")
        if (min(self.in_place_seconds, self.in_place_live, self.in_place_replay,
                self.in_place_cooldown) < 0 or self.in_place_every < 1
                or self.in_place_rungs < 1):
            raise DecoderConfigError(
                "in_place_seconds, _live, _replay and _cooldown must be >= 0, "
                "in_place_every and in_place_rungs >= 1")
        if not (0 < self.in_place_rung_ratio < 1 and self.in_place_d_per_size > 0
                and 0 <= self.in_place_min_path <= self.in_place_max_path
                and self.in_place_max_extent > 0):
            raise DecoderConfigError(
                "in_place_rung_ratio must be in (0, 1), in_place_d_per_size and "
                "in_place_max_extent > 0, and 0 <= in_place_min_path <= in_place_max_path")
        if self.probe_size not in ("last", "largest"):
            raise DecoderConfigError(
                f"probe_size must be 'last' or 'largest', got {self.probe_size!r}")
        if self.tool_track not in ("off", "passers_by", "always"):
            raise DecoderConfigError("tool_track must be 'off', 'passers_by' or 'always', "
                                     f"got {self.tool_track!r}")
        if self.tool_reseed_frames < 1:
            raise DecoderConfigError(f"tool_reseed_frames must be >= 1, got "
                                     f"{self.tool_reseed_frames}")
        if not 0.0 <= self.tool_seed_speed < 1.0:
            raise DecoderConfigError("tool_seed_speed must be in [0, 1) circle radii a frame,"
                                     f" got {self.tool_seed_speed}")
        if not self.roi_position_limit >= 0:
            raise DecoderConfigError(
                f"roi_position_limit must be >= 0, got {self.roi_position_limit}")
        if not self.lookback_seconds >= 0:
            raise DecoderConfigError(
                f"lookback_seconds must be >= 0, got {self.lookback_seconds}")
        if self.leader_ratio <= 1.0:
            raise DecoderConfigError(f"leader_ratio must be > 1, got {self.leader_ratio}")
        if self.max_probes < 1:
            raise DecoderConfigError("max_probes must be >= 1")
        if not 0 <= self.cross_max_missing_first <= 3:
            raise DecoderConfigError("cross_max_missing_first must be in [0, 3], got "
                                     f"{self.cross_max_missing_first}")
        if not (1 <= self.angle_window <= 8 and 1 <= self.session_angle_window <= 8):
            raise DecoderConfigError("angle_window and session_angle_window must be in [1, 8]")
        if not 0.0 <= self.peak_cone_deg < 180.0:
            raise DecoderConfigError(f"peak_cone_deg must be in [0, 180), got "
                                     f"{self.peak_cone_deg}")
        if self.max_rescued_arcs < 0:
            raise DecoderConfigError(
                f"max_rescued_arcs must be >= 0, got {self.max_rescued_arcs}")
        if not 0.0 <= self.rescue_confidence <= 1.0:
            raise DecoderConfigError(
                f"rescue_confidence must be in [0, 1], got {self.rescue_confidence}")
        if self.probe_widen < 0:
            raise DecoderConfigError(f"probe_widen must be >= 0, got {self.probe_widen}")
        if not 0 <= self.lead_in_clock < 1:
            raise DecoderConfigError(f"lead_in_clock must be in [0, 1), got {self.lead_in_clock}")
        if not 0 < self.corner_piece_straightness <= 1:
            raise DecoderConfigError("corner_piece_straightness must be in (0, 1], got "
                                     f"{self.corner_piece_straightness}")
        if self.gap_lvu < 0:
            raise DecoderConfigError(f"gap_lvu must be >= 0, got {self.gap_lvu}")
        if self.stop_frames < 1 or self.max_junk < 0:
            raise DecoderConfigError("stop_frames must be >= 1 and max_junk >= 0")
        if self.roi_work_radius != 0 and self.roi_work_radius < 4:
            raise DecoderConfigError("roi_work_radius must be 0 (off) or >= 4 px")

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any] | None) -> MBCDecoderConfig:
        """Build from a mapping (TOML table); unknown keys or wrong types are an error."""
        if mapping is None:
            return cls()
        if not isinstance(mapping, Mapping):
            raise DecoderConfigError(
                f"decoder config must be a table, got {type(mapping).__name__}")
        fields = {f.name: f for f in dataclasses.fields(cls)}
        unknown = sorted(set(mapping) - set(fields))
        if unknown:
            raise DecoderConfigError(f"unknown mbc decoder parameter(s): {', '.join(unknown)}")
        values: dict[str, Any] = {}
        for key, value in mapping.items():
            default = getattr(cls, key)
            if isinstance(default, bool) or isinstance(value, bool):
                ok = isinstance(value, type(default))
            elif isinstance(default, int):
                ok = isinstance(value, int)
            elif isinstance(default, float):
                ok = isinstance(value, (int, float))
                value = float(value) if ok else value
            else:
                ok = isinstance(value, type(default))
            if not ok:
                raise DecoderConfigError(f"mbc decoder parameter {key} must be a "
                                         f"{type(default).__name__}, got {value!r}")
            values[key] = value
        return cls(**values)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict of every parameter (the modality's ``decoder_defaults``)."""
        return dataclasses.asdict(self)
