"""The locked window: the sender's tool point on every frame, cut into moves at its rests.

Only the window (a box around the communication circle, :func:`window_box`) is read, at
full resolution. The tool's motion from one frame to the next is measured twice:

* by corners on the tool (:class:`~vbc_mbc.tooltrack.ToolTracker`, pyramidal Lucas-Kanade
  with a forward-backward check): sub-pixel, and unmoved by whatever walks behind the arm,
  because the tool is in front and its texture does not change;
* by the window's dense flow (DIS on the window downscaled to ``work_radius``) over the
  sender's blob: the blob nearest the predicted tool point among the pixels the change
  gate passed, no faster than a sender can move. It seeds the corners (on the blob's
  fastest pixels, the tool and wrist) and stands in when they are lost; integrated over
  a move it is the stroke's ``flow_length``.

The tool point is the start point plus the integrated motion (frame px). A
:class:`~vbc_mbc.shifts.ShiftDetector` cuts it into moves at rests (and at sharp direction
shifts); each move becomes a :class:`~vbc_mbc.stages.types.ToolStroke`.
"""

from __future__ import annotations

import bisect
import dataclasses
import math
from collections import deque
from collections.abc import Sequence

import cv2
import numpy as np

from ..flow import FlowEngine
from ..gate import ChangeGate, estimate_noise
from ..ofc import Blob, BlobExtractor, BlobParams, column_medians, flow_planes
from ..params import MotionParams
from ..shifts import ShiftDetector, ShiftParams, Stroke
from ..toggle import roi_radius
from ..tooltrack import ToolTracker
from .config import WindowConfig
from .frames import AreaDownscale
from .painted import PaintedPixels
from .types import ToolStroke

#: OpenCV's DIS refuses an image under 12 px a side.
_DIS_MIN_SIDE = 12
#: Opening kernel that drops isolated fast specks (noise in dim light, at 5 m) from a
#: passer-by's region.
_SPECK = cv2.getStructuringElement(cv2.MORPH_RECT, (3, 3))


def window_box(centre: tuple[float, float], d: float, size: float, shape: tuple[int, int],
               config: WindowConfig, protocol: MotionParams) -> tuple[int, int, int, int]:
    """The window (x0, y0, x1, y1, frame px) on the circle around ``centre`` for a cross
    of stroke ``d`` px and a sender of radius ``size`` px, clipped to a frame of
    ``shape`` (h, w)."""
    h, w = shape
    half = (roi_radius(d, protocol.alpha) * (1.0 + config.margin)
            + max(4.0, config.pad * size))
    x0 = int(max(0, math.floor(centre[0] - half)))
    y0 = int(max(0, math.floor(centre[1] - half)))
    x1 = int(min(w, math.ceil(centre[0] + half)))
    y1 = int(min(h, math.ceil(centre[1] + half)))
    return x0, y0, max(x0 + 1, x1), max(y0 + 1, y1)


class WindowStage:
    """One sender's tool point in one window; feed it the window of every frame.

    ``box`` is the window in frame px, ``d`` the cross's stroke length (px), ``start`` the
    tool point (frame px) on the first frame fed, ``frame_dt`` the time between frames.
    """

    def __init__(self, box: tuple[int, int, int, int], d: float, start: tuple[float, float],
                 config: WindowConfig | None = None, protocol: MotionParams | None = None,
                 frame_dt: float = 1.0 / 30.0) -> None:
        self.cfg = c = config or WindowConfig()
        protocol = protocol or MotionParams()
        self.box = tuple(int(v) for v in box)
        x0, y0, x1, y1 = self.box
        self.d = float(d)
        self.radius = roi_radius(d, protocol.alpha)
        bw, bh = x1 - x0, y1 - y0
        scale = min(1.0, c.work_radius / self.radius) if self.radius > 0 else 1.0
        ww = max(_DIS_MIN_SIDE, int(round(bw * scale)))
        wh = max(_DIS_MIN_SIDE, int(round(bh * scale)))
        self._work = (ww, wh)
        self._down = AreaDownscale((bw, bh), self._work)
        self.sx, self.sy = ww / bw, wh / bh
        s = math.sqrt(self.sx * self.sy)
        self._blobs = BlobExtractor(BlobParams(
            threshold=c.threshold * s, min_area=max(2, int(round(c.min_area * s * s))),
            floor=0.25 * c.threshold * s, measure="peak", peak_fraction=0.8,
            peak_cone_deg=30.0))
        self._flow = FlowEngine("dis", c.preset, 0)
        self._gate: ChangeGate | None = None
        self._gate_frames: list[np.ndarray] = []
        self._tool = ToolTracker() if c.corners else None
        #: Fastest plausible tool motion, px/frame.
        self.max_v = c.max_speed * self.d * frame_dt
        self._detector = ShiftDetector(ShiftParams(
            v_stop=c.v_stop, stop_frames=c.stop_frames, t_theta=c.t_theta,
            angle_window=c.angle_window, min_rho=max(0.8, c.min_stroke * self.d)))
        self._prev_small: np.ndarray | None = None
        self._prev_full: np.ndarray | None = None
        self.point = np.asarray(start, np.float64).copy()
        # Per frame: index, time, tool point, whether it was measured, dense-flow speed.
        self._idx: list[int] = []
        self._t: list[float] = []
        self._xy: list[tuple[float, float]] = []
        self._ok: list[bool] = []
        self._fv: list[float] = []
        self._keep = int(math.ceil(60.0 / max(frame_dt, 1e-3)))  # a minute of frames
        self._noise_frames = c.gate_lag + int(math.ceil(c.noise_seconds / max(frame_dt, 1e-3)))
        #: Where the tool's corners are (their centroid, frame px) less the tool point, on
        #: frames they were tracked: how far the start point was off (the search places a
        #: cross by its blob, the arm's fast part, not the tool).
        self._offsets: deque[tuple[float, float]] = deque(maxlen=256)
        self.last_motion_t = -math.inf
        self.last_t = -math.inf
        self.frames = 0
        #: The last frame's sender blob centre (frame px), for overlays; None: none.
        self.blob_xy: tuple[float, float] | None = None
        #: Whether a passer-by (flow faster than a sender) was in the window last frame.
        self.intruded = False
        #: How the last frame's motion was measured: "corners", "flow" or "none".
        self.source = "none"

    def crop(self, grey: np.ndarray) -> np.ndarray:
        """The window of a full grey frame (a view)."""
        x0, y0, x1, y1 = self.box
        return grey[y0:y1, x0:x1]

    def update(self, crop: np.ndarray, t: float, index: int,
               invalid: np.ndarray | None = None) -> list[ToolStroke]:
        """The window of one frame (uint8 grey, the box's size); the moves it ended.

        ``invalid`` (optional, the box's size, non-zero: no one's motion): pixels whose flow
        from the last frame to this one is not the scene's (where a caller's painting began
        or ended, :meth:`~vbc_mbc.stages.painted.PaintedPixels.between`). They are left out
        of the dense flow's blob, and corners on them are dropped and not seeded again on
        this frame (the tool's texture there is not its own)."""
        c = self.cfg
        if self._idx and index <= self._idx[-1]:
            # Measured already (a look-back that ran the window up to the newest frame,
            # then the same frame live): a second look would be a frame of no motion.
            return []
        self.frames += 1
        self.last_t = t
        if self.frames == 1:
            self.last_motion_t = t
        full = np.array(crop, np.uint8, copy=True)
        small = full if self._work == (full.shape[1], full.shape[0]) else self._down(full)
        if c.pre_blur > 0:
            small = cv2.GaussianBlur(small, (0, 0), c.pre_blur)
        gate = self._gate_update(small)
        prev_small, self._prev_small = self._prev_small, small
        prev_full, self._prev_full = self._prev_full, full
        v = np.zeros(2)
        measured = True
        fv = math.nan
        if prev_small is not None and prev_full is not None:
            painted = None
            if invalid is not None and invalid.dtype != np.uint8:
                invalid = (np.asarray(invalid) != 0).view(np.uint8)
            if invalid is not None and invalid.any():
                painted = cv2.compare(invalid, 0, cv2.CMP_GT)
                if painted.shape != small.shape:  # a working pixel any painted one overlaps
                    painted = cv2.resize(painted, self._work, interpolation=cv2.INTER_AREA)
                painted = (painted > 0).view(np.uint8)
                if self._tool is not None and self._tool.on_mask(invalid):
                    self._tool.points = None
                if gate is not None:
                    gate = cv2.bitwise_and(gate, cv2.bitwise_xor(painted, 1))
            v, measured, fv = self._motion(prev_small, small, gate, prev_full, full,
                                           may_seed=painted is None)
            if painted is not None and self.source == "none":
                measured = False  # nothing but painted pixels moved: not seen, bridged
        if math.hypot(v[0], v[1]) >= c.v_stop:
            self.last_motion_t = t
        self.point = self.point + v
        self._record(index, t, measured, fv)
        stroke = self._detector.update(float(v[0]), float(v[1]), float(self.point[0]),
                                       float(self.point[1]), t, index)
        return [self._tool_stroke(stroke, "rest")] if stroke is not None else []

    def flush(self, end: str = "flush") -> list[ToolStroke]:
        """The move in progress, ended (``end``: "flush" at the end of the stream,
        "lost" when the sender could not be followed)."""
        stroke = self._detector.flush()
        return [self._tool_stroke(stroke, end)] if stroke is not None else []

    @property
    def corner_offset(self) -> tuple[float, float] | None:
        """The median of the corners' offsets from the tool point (frame px) over the last
        frames they were tracked on, or None (none yet)."""
        if len(self._offsets) < 3:
            return None
        m = np.median(np.asarray(self._offsets), axis=0)
        return float(m[0]), float(m[1])

    def set_max_speed(self, max_speed: float) -> None:
        """From the next frame on, take motion up to ``max_speed`` d/s (a probe's window,
        capped tighter while it watched for a cross, handed over to read the session)."""
        if self.cfg.max_speed > 0:
            self.max_v *= max_speed / self.cfg.max_speed
        self.cfg = dataclasses.replace(self.cfg, max_speed=max_speed)

    @property
    def last_index(self) -> int:
        """The index of the newest frame measured (-1: none yet)."""
        return self._idx[-1] if self._idx else -1

    @property
    def moving(self) -> bool:
        return self._detector.moving

    # -- measurement --------------------------------------------------------------------

    def _gate_update(self, small: np.ndarray) -> np.ndarray | None:
        """The change gate, its noise estimated once from the window's first frames (the
        sender is still then: it has just finished the cross, or not begun it)."""
        c = self.cfg
        if self._gate is None:
            self._gate_frames.append(small)
            if len(self._gate_frames) <= c.gate_lag:
                return None
            noise = estimate_noise(self._gate_frames[-1], self._gate_frames[0])
            self._gate = ChangeGate(lag=c.gate_lag, k=c.gate_k, noise=noise)
            for f in self._gate_frames[:-1]:
                self._gate.update(f)
            self._gate_frames = self._gate_frames[1:]
        elif self._gate_frames:
            # A passer-by filling the window raises the estimate many times over (and the
            # gate then hides the sender); it can only raise it, so the lowest estimate
            # over the first ``noise_seconds`` is kept.
            self._gate_frames.append(small)
            noise = estimate_noise(small, self._gate_frames.pop(0))
            self._gate.noise = self._gate.fixed_noise = min(self._gate.noise, noise)
            if self.frames > self._noise_frames:
                self._gate_frames = []
        return self._gate.update(small)

    def _motion(self, prev_small: np.ndarray, small: np.ndarray, gate: np.ndarray | None,
                prev_full: np.ndarray, full: np.ndarray, may_seed: bool = True
                ) -> tuple[np.ndarray, bool, float]:
        """The tool's displacement (px) from the last frame, whether it was measured (not
        bridged), and the dense flow's reading of its speed (nan: not computed); corners
        are seeded only when ``may_seed``."""
        c = self.cfg
        tool = self._tool
        v_corners = None
        if tool is not None and tool.points is not None:
            v_corners = tool.track(prev_full, full)
            if v_corners is not None and math.hypot(*v_corners) > self.max_v:
                tool.points = None  # they followed a passer-by
                v_corners = None
        need_flow = c.flow_always or v_corners is None
        blob = None
        fv = math.nan
        if need_flow and gate is not None:
            blob, flow_mag = self._sender_blob(prev_small, small, gate)
            if blob is not None:
                fv = math.hypot(blob.vx / self.sx, blob.vy / self.sy)
                if v_corners is None and tool is not None and may_seed:
                    v_corners = self._seed(blob, flow_mag, prev_full, full)
            else:
                fv = 0.0
        if v_corners is not None:
            assert tool is not None and tool.points is not None
            c_xy = column_medians(tool.points.reshape(-1, 2))
            # (the point is moved by v after this: compare with where it will be)
            self._offsets.append((float(c_xy[0] + self.box[0] - self.point[0] - v_corners[0]),
                                  float(c_xy[1] + self.box[1] - self.point[1] - v_corners[1])))
            self.source = "corners"
            return np.asarray(v_corners, np.float64), True, fv
        if blob is not None:
            self.source = "flow"
            return np.array([blob.vx / self.sx, blob.vy / self.sy]), True, fv
        self.source = "none"
        # Nothing moved in the gate: the tool is still (measured); no gate yet: bridged.
        return np.zeros(2), gate is not None, fv

    def _sender_blob(self, prev: np.ndarray, cur: np.ndarray, gate: np.ndarray
                     ) -> tuple[Blob | None, np.ndarray | None]:
        """The sender's blob in the window's dense flow (working px), and the flow's
        magnitude plane; the blob nearest the predicted tool point, within
        ``max_blob_offset`` d of it, or None."""
        self.blob_xy = None
        if not gate.any():
            return None, None
        flow = self._flow.compute(prev, cur)
        planes = flow_planes(flow)
        s = math.sqrt(self.sx * self.sy)
        gate = self._drop_intruders(planes[2], gate, self.max_v * s)
        blobs = self._blobs.extract(flow, gate, self.max_v * s, planes)
        if not blobs:
            return None, planes[2]
        x0, y0 = self.box[0], self.box[1]
        ex, ey = (self.point[0] - x0) * self.sx, (self.point[1] - y0) * self.sy
        best = min(blobs, key=lambda b: (b.cx - ex) ** 2 + (b.cy - ey) ** 2)
        if math.hypot(best.cx - ex, best.cy - ey) > self.cfg.max_blob_offset * self.d * s:
            return None, planes[2]
        self.blob_xy = (x0 + best.cx / self.sx, y0 + best.cy / self.sy)
        return best, planes[2]

    def _drop_intruders(self, mag: np.ndarray, gate: np.ndarray, max_v: float) -> np.ndarray:
        """``gate`` without the pixels within ``intruder_margin`` working px of flow faster
        than a sender (``max_v``, working px/frame): DIS smears a passer-by's flow over its
        rim, where it reads slower than the passer-by but is no sender's. Sets
        ``intruded`` when such a region (specks left out) of ``intruder_min_px`` pixels
        is in the window: corners are then not seeded (the blob's fastest pixels may be
        the passer-by's)."""
        self.intruded = False
        m = self.cfg.intruder_margin
        if m <= 0:
            return gate
        fast = cv2.bitwise_and((mag >= max_v).view(np.uint8), gate)
        if not cv2.countNonZero(fast):
            return gate
        fast = cv2.morphologyEx(fast, cv2.MORPH_OPEN, _SPECK)
        n_fast = cv2.countNonZero(fast)
        if not n_fast:
            return gate
        self.intruded = n_fast >= self.cfg.intruder_min_px
        near = cv2.dilate(fast, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * m + 1,) * 2))
        return cv2.bitwise_and(gate, cv2.bitwise_xor(near, 1))

    def _seed(self, blob: Blob, mag: np.ndarray | None, prev_full: np.ndarray,
              full: np.ndarray) -> np.ndarray | None:
        """Seed corners on the blob's fastest pixels (while it moves fast enough) and track
        them over this frame, keeping only those that move as the blob does."""
        tool = self._tool
        if self.intruded:
            return None
        labels = self._blobs.last_labels
        bv = (blob.vx / self.sx, blob.vy / self.sy)
        if (tool is None or labels is None or mag is None
                or math.hypot(*bv) < self.cfg.seed_speed * self.radius):
            return None
        own = labels == blob.label
        if not own.any():
            return None
        top = float(np.percentile(mag[own], 90))
        seed = (own & (mag >= 0.8 * top)).view(np.uint8)
        if seed.shape != prev_full.shape:
            seed = cv2.resize(seed, prev_full.shape[::-1], interpolation=cv2.INTER_NEAREST)
        if not tool.seed(prev_full, seed):
            return None
        v = tool.track(prev_full, full, expect=bv)
        if v is not None and math.hypot(*v) > self.max_v:
            tool.points = None
            return None
        return v

    # -- strokes ------------------------------------------------------------------------

    def _record(self, index: int, t: float, measured: bool, fv: float) -> None:
        self._idx.append(index)
        self._t.append(t)
        self._xy.append((float(self.point[0]), float(self.point[1])))
        self._ok.append(measured)
        self._fv.append(fv)
        if len(self._idx) > 2 * self._keep:
            for a in (self._idx, self._t, self._xy, self._ok, self._fv):
                del a[:-self._keep]

    def _tool_stroke(self, s: Stroke, end: str) -> ToolStroke:
        """The recorded frames of move ``s``: from the rest before it (the frame before its
        first moving one) to its last."""
        lo = bisect.bisect_left(self._idx, s.frame_start - 1)
        hi = bisect.bisect_right(self._idx, s.frame_end)
        lo = min(lo, hi - 1)
        rows = slice(lo, hi)
        idx = self._idx[rows]
        f0, f1 = idx[0], idx[-1]
        n = f1 - f0 + 1
        times = np.interp(np.arange(f0, f1 + 1), idx, self._t[rows])
        pts = np.asarray(self._xy[rows], np.float64)
        if len(idx) != n:  # frames the caller skipped: their points interpolated
            full = np.arange(f0, f1 + 1)
            pts = np.stack([np.interp(full, idx, pts[:, 0]), np.interp(full, idx, pts[:, 1])],
                           axis=1)
            ok = np.isin(full, idx) & np.interp(full, idx, self._ok[rows]).astype(bool)
        else:
            ok = np.asarray(self._ok[rows], bool)
        fv = np.asarray(self._fv[rows][1:], np.float64)
        flow_length = float(fv.sum()) if len(fv) and np.isfinite(fv).all() else math.nan
        return ToolStroke(frame_start=f0, frame_end=f1, times=times, points=pts, measured=ok,
                          flow_length=flow_length, end=end,
                          info={"cut": s.end, "rho": s.rho, "box": self.box})


def run_window(stage: WindowStage, frames: Sequence[tuple[int, float, np.ndarray]],
               painted: PaintedPixels | None = None) -> list[ToolStroke]:
    """Feed ``stage`` the window of each full grey frame of ``frames`` (``painted``: the
    frames' painted pixels, left out where they step); every move ended."""
    out: list[ToolStroke] = []
    prev: int | None = None
    for index, t, grey in frames:
        invalid = painted.between(stage.box, index, prev) if painted is not None else None
        out.extend(stage.update(stage.crop(grey), t, index, invalid))
        prev = index
    return out
