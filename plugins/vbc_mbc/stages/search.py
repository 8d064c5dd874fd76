"""The full-frame search: which moving thing in view is drawing an opening cross?

Per frame: the grey frame downscaled (``SearchConfig.scale``), a change gate (pixels whose
brightness really changed, so DIS's invented flow on flat noisy background is dropped),
DIS flow over the box of changed pixels only, moving blobs, blobs followed as tracks
(OFCs), each track's integrated motion cut into strokes at rests and direction shifts, and
the last seven (or six, five) strokes of a track matched against the cross. The stage owns
all of that state; its one output is a :class:`~vbc_mbc.stages.types.CrossCandidate`.

Of several tracks drawing the cross at once (at 1 m the arm's elbow is a blob of its own
that follows the tool at about a third of its travel), the largest cross is the sender's.
"""

from __future__ import annotations

import logging
import math
from collections import deque

import cv2
import numpy as np

from ..flow import FlowEngine
from ..gate import ChangeGate
from ..inplace import InPlaceParams, blob_radius, in_place
from ..ofc import BlobExtractor, BlobParams, OFCTracker, Track
from ..params import MotionParams
from ..shifts import ShiftDetector, ShiftParams, Stroke, join_collinear, split_corner
from ..toggle import CrossFit, match_cross, match_partial_cross
from .config import SearchConfig, WindowConfig
from .probes import FrameSource, ProbeSet, hypothesis
from .types import CrossCandidate

log = logging.getLogger(__name__)


def prepared(grey: np.ndarray, scale: float, blur: float) -> np.ndarray:
    """``grey`` as a flow stage sees it: downscaled by ``scale`` (INTER_AREA) and blurred
    by ``blur`` (sigma, px of the result; 0: not)."""
    out = grey if scale >= 1.0 else cv2.resize(grey, None, fx=scale, fy=scale,
                                               interpolation=cv2.INTER_AREA)
    if blur > 0:
        out = cv2.GaussianBlur(out, (0, 0), blur)
    return out


class SearchStage:
    """Feed every full grey frame (:meth:`update`); get a cross candidate when one shows.

    ``frames`` gives the buffered full frames from an index on (``FrameBuffer.since``):
    with it, the stage probes where part of a cross showed (:mod:`.probes`), with windows
    configured by ``window``; without it, only crosses a track saw are proposed.
    """

    def __init__(self, config: SearchConfig | None = None, frames: FrameSource | None = None,
                 window: WindowConfig | None = None,
                 protocol: MotionParams | None = None) -> None:
        self.cfg = c = config or SearchConfig()
        self._frames = frames
        self._window_cfg = window or WindowConfig()
        self._probes = ProbeSet(c, self._window_cfg, c.cross_params(), protocol)
        self._times: deque[float] = deque(maxlen=16)
        self._held: CrossCandidate | None = None
        s = c.scale
        self._flow = FlowEngine("dis", c.preset, c.finest_scale, c.patch_stride)
        self._crop_flow = FlowEngine("dis", c.preset, c.finest_scale, c.patch_stride)
        self._blobs = BlobExtractor(BlobParams(
            threshold=c.threshold * s, min_area=max(2, int(round(c.min_area * s * s))),
            floor=0.25 * c.threshold * s, measure=c.measure, peak_fraction=c.peak_fraction,
            blur_sigma=c.blur_sigma, open_size=c.open_size, close_size=c.close_size))
        self._shift = ShiftParams(v_stop=c.v_stop, stop_frames=c.stop_frames,
                                  t_theta=c.t_theta, angle_window=c.angle_window)
        self._cross = c.cross_params()
        self._tracker = OFCTracker(t_t=c.t_t * s, max_gap=c.track_gap)
        self._in_place = InPlaceParams(
            seconds=c.in_place_seconds, max_extent=c.in_place_max_extent,
            max_travel=c.in_place_max_travel, min_path=c.in_place_min_path,
            max_path=c.in_place_max_path)
        #: Search frames of blobs kept per track for :func:`in_place` (up to 60 fps).
        self._in_place_len = int(math.ceil(60 * c.in_place_seconds))
        self._gate = ChangeGate(lag=c.gate_lag, k=c.gate_k)
        self._prev: np.ndarray | None = None
        self._no_flow = np.zeros((0, 0, 2), np.float32)
        #: The last flow computed and where its top-left pixel lies in the search image
        #: (for overlays).
        self.last_flow: tuple[np.ndarray, tuple[int, int]] = (self._no_flow, (0, 0))
        self.frames = 0

    def reset(self) -> None:
        """Forget every track and frame (after a session, or a new stream)."""
        self._tracker.reset()
        self._gate.reset()
        self._probes.reset()
        self._times.clear()
        self._held = None
        self._prev = None
        self.last_flow = (self._no_flow, (0, 0))

    @property
    def tracks(self) -> list[Track]:
        return list(self._tracker.tracks.values())

    @property
    def probes(self) -> ProbeSet:
        """The live probes (read-only use: overlays, diagnostics)."""
        return self._probes

    def update(self, grey: np.ndarray, t: float, index: int,
               unchanged: np.ndarray | None = None) -> CrossCandidate | None:
        """One full-resolution grey frame; the cross it completed, if any. ``unchanged``
        (optional, 0/1, the frame's size): pixels that count as unchanged on this frame
        (other senders' windows, painted pixels), so no track moves from them."""
        c = self.cfg
        self._times.append(t)
        small = prepared(grey, c.scale, c.pre_blur)
        prev, self._prev = self._prev, small
        gate = self._gate.update(small)
        if prev is None or gate is None:
            return None
        if unchanged is not None:  # a search pixel any unchanged pixel overlaps
            quiet = cv2.resize(cv2.compare(unchanged, 0, cv2.CMP_GT),
                               (gate.shape[1], gate.shape[0]), interpolation=cv2.INTER_AREA)
            gate = cv2.bitwise_and(gate, (quiet == 0).view(np.uint8))
        self.frames += 1
        flow, origin = self._changed_flow(prev, small, gate)
        self.last_flow = (flow, origin)
        if flow.shape[:2] != gate.shape[:2]:
            ox, oy = origin
            gate = gate[oy:oy + flow.shape[0], ox:ox + flow.shape[1]]
        blobs = self._blobs.extract(flow, gate, origin=origin) if flow.size else []
        updated = {tr.id: b for tr, b in self._tracker.update(blobs, t, index,
                                                              self._blobs.split)}
        inv = 1.0 / c.scale
        found: CrossCandidate | None = None
        for tr in list(self._tracker.tracks.values()):
            st = tr.state
            b = updated.get(tr.id)
            if not st:
                st["det"] = ShiftDetector(self._shift)
                st["pos"] = np.array([b.cx * inv, b.cy * inv]) if b else np.zeros(2)
                st["off"] = np.zeros(2)
                st["strokes"] = deque(maxlen=7 + c.partial_extras)
                st["blobs"] = deque(maxlen=self._in_place_len)
            if b is not None:
                st["n_max"] = max(b.n, 0.97 * st.get("n_max", 0.0))
                vx, vy = b.vx * inv, b.vy * inv
                if self._in_place_len:
                    st["blobs"].append((t, b.cx * inv, b.cy * inv, blob_radius(b.n, c.scale),
                                        math.hypot(vx, vy)))
                st["pos"] += (vx, vy)
                # Where the blob is, less where its integrated motion puts it: the cross's
                # centre is measured on the integrated path, its place in the frame by this.
                st["off"] = 0.9 * st["off"] + 0.1 * (np.array([b.cx, b.cy]) * inv - st["pos"])
            else:
                vx = vy = 0.0
            stroke = st["det"].update(vx, vy, st["pos"][0], st["pos"][1], t, index)
            if stroke is None:
                continue
            # A cross corner the arm rounded without a rest is cut there; a stroke a false
            # stop cut in two is joined again (no two cross strokes point the same way).
            for piece in split_corner(stroke, self._shift.rho_step):
                last = st["strokes"][-1] if st["strokes"] else None
                joined = join_collinear(last, piece) if last is not None else None
                if joined is not None:
                    st["strokes"][-1] = joined
                else:
                    st["strokes"].append(piece)
            fit = match_cross(st["strokes"], self._cross)
            if fit is None and c.partial_min_strokes:
                fit = match_partial_cross(st["strokes"], self._cross, c.partial_min_strokes,
                                          c.partial_extras)
            if fit is not None and found is None:
                tr, fit = self._largest(tr, fit)
                found = self._candidate(tr, fit, t, index)
            elif fit is None:
                self._maybe_probe(tr, grey.shape[:2], t)
        if (found is None and self._in_place_len and self._frames is not None
                and self.frames % c.in_place_every == 0):
            self._in_place_probes(grey.shape[:2], t)
        probed = self._probes.update(grey, t, index) if self._probes.probes else None
        return self._choose(found, probed, t)

    def _in_place_probes(self, shape: tuple[int, int], t: float) -> None:
        """Probe where a track moves in place (see :meth:`ProbeSet.propose_in_place`),
        until one such probe has seen a cross."""
        assert self._frames is not None
        dt = self._frame_dt()
        for tr in list(self._tracker.tracks.values()):
            hist = tr.state.get("blobs")
            if not hist or hist[-1][0] < t - 1e-6:
                continue
            ip = in_place(hist, t, dt, self._in_place)
            if ip is not None and self._probes.propose_in_place(ip, tr.id, t, dt, shape,
                                                                self._frames):
                if any(p.cross_at is not None for p in self._probes.probes):
                    return

    def _choose(self, found: CrossCandidate | None, probed: CrossCandidate | None,
                t: float) -> CrossCandidate | None:
        """The candidate to propose now: of a track's cross and a probe's, the larger (the
        tool moves the most of the arm's parts). A track's cross is held back (up to
        ``probe_hold`` s) while a probe at least ``probe_larger`` times its size looks at
        strokes drawn during it: at 1 m the elbow's track may see its whole cross when a
        passer-by broke the tool's, whose probe then completes a moment later."""
        c = self.cfg
        if found is not None and self._held is None and c.probe_hold > 0:
            t0 = found.t - c.cross_max_seconds
            if any(p.hyp.d >= c.probe_larger * found.d and p.hyp.t_end >= t0
                   and p.cross_at is None for p in self._probes.probes):
                log.info("cross of d %.1f px held: a probe %.1fx larger is under way",
                         found.d, c.probe_larger)
                self._held = found
                found = None
        held = self._held
        if held is not None:
            if probed is not None and probed.d > held.d:
                self._held = None
                return probed
            if t - held.t > c.probe_hold or not any(p.hyp.d >= c.probe_larger * held.d
                                                     for p in self._probes.probes):
                self._held = None
                return held
        if found is not None and probed is not None:
            return found if found.d >= probed.d else probed
        return found or probed

    def _frame_dt(self) -> float:
        """Median time between recent frames (s); 1/30 if unknown."""
        ts = np.diff(np.asarray(self._times, np.float64))
        ts = ts[ts > 0]
        return float(np.median(ts)) if len(ts) else 1.0 / 30.0

    def _maybe_probe(self, tr: Track, shape: tuple[int, int], t: float) -> None:
        """Probe where ``tr``'s last strokes put a cross (see :mod:`.probes`), unless they
        ran faster than a sender's tool can (``window.max_speed``: a passer-by's limbs)."""
        c = self.cfg
        if not c.probe_strokes or self._frames is None:
            return
        st = tr.state
        size = blob_radius(st.get("n_max", tr.blob.n), c.scale)
        hyp = hypothesis(st["strokes"], st["off"], self._cross, c.probe_strokes, tr.id, size,
                         c.probe_length_ratio, c.probe_min_d)
        if hyp is None:
            return
        dt = self._frame_dt()
        cap = self._window_cfg.max_speed * hyp.d * dt
        if any(s.rho > cap * max(1, s.frame_end - s.frame_start)
               for s in list(st["strokes"])[-c.probe_strokes:]):
            return
        self._probes.propose(hyp, t, dt, shape, self._frames)

    def _candidate(self, tr: Track, fit: CrossFit, t: float, index: int) -> CrossCandidate:
        centre = np.array(fit.centre) + tr.state["off"]
        first = fit.numbers[0] if fit.numbers else 8 - len(fit.strokes)
        return CrossCandidate(
            centre=(float(centre[0]), float(centre[1])), d=float(fit.d),
            strokes=tuple((s.frame_start, s.frame_end) for s in fit.strokes),
            size=blob_radius(tr.blob.n, self.cfg.scale), track_id=tr.id,
            residual=float(fit.residual), first=first, index=index, t=t)

    def _largest(self, tr: Track, fit: CrossFit) -> tuple[Track, CrossFit]:
        """Of the crosses other tracks are drawing at the same time (their stroke in
        progress counted), the largest: the tool moves the most of the arm's parts."""
        best_tr, best = tr, fit
        for other in self._tracker.tracks.values():
            st = other.state
            if other is tr or not st or len(st["strokes"]) < 5:
                continue
            strokes: list[Stroke] = list(st["strokes"])
            cur = st["det"].peek()
            if cur is not None:
                joined = join_collinear(strokes[-1], cur)
                if joined is not None:
                    strokes[-1] = joined
                else:
                    strokes.append(cur)
            cand = match_cross(strokes, self._cross)
            if (cand is not None and cand.t_start < fit.t_end and fit.t_start < cand.t_end
                    and cand.d > best.d):
                best_tr, best = other, cand
        return best_tr, best

    def _changed_flow(self, prev: np.ndarray, small: np.ndarray, gate: np.ndarray
                      ) -> tuple[np.ndarray, tuple[int, int]]:
        """The flow over the box of changed pixels (padded so DIS sees context) and the
        box's top-left corner; the whole frame's when the box covers most of it, none when
        nothing changed. Blobs keep only gated pixels, so nothing outside is lost."""
        h, w = small.shape[:2]
        pad = self.cfg.crop_pad
        x, y, bw, bh = cv2.boundingRect(gate)
        if bw == 0 or bh == 0:
            return self._no_flow, (0, 0)
        x0, y0 = max(0, x - pad), max(0, y - pad)
        x1, y1 = min(w, x + bw + pad), min(h, y + bh + pad)
        if (x1 - x0) * (y1 - y0) > 0.6 * w * h or min(x1 - x0, y1 - y0) < 12:
            return self._flow.compute(prev, small), (0, 0)
        crop = self._crop_flow.compute(np.ascontiguousarray(prev[y0:y1, x0:x1]),
                                       np.ascontiguousarray(small[y0:y1, x0:x1]))
        return crop, (x0, y0)
