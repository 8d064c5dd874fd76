"""``StagedDecoder``: the staged MBC decoder's coordinator (``--decoder staged``).

It owns one instance of each stage and moves between three modes:

* **search**: every full frame goes to the frame buffer and the search stage; a cross
  candidate starts the look-back (fresh window stages over the buffered frames);
* **pending**: the look-back's window has not cut the cross's last stroke yet (the search
  sees a rest sooner at its coarse scale): the window stage follows the sender live until
  it does, or gives up;
* **session**: ``calibrate_cross`` on the seven re-measured cross strokes, a
  :class:`~vbc_mbc.stages.reader.StrokeReader` on the calibration, fed the moves after the
  cross, then live: only the window is read, each move it ends goes to the reader. The
  reader's closing cross, or a sender that stops moving (``window.lost_timeout``, counted
  on frames seen), ends the session and the decoder searches again. Frames the caller
  skipped inside a session (a hole in a damaged file: the frame index jumps) are told to
  the reader (:meth:`~vbc_mbc.stages.reader.StrokeReader.unseen`) before the first move
  after them, unless a move spans them (the window stage marks their rows unmeasured).

The coordinator holds no measurement logic of its own; it implements
:class:`vbc_core.interfaces.Decoder`.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections import deque
from collections.abc import Sequence
from typing import Any

import cv2
import numpy as np

from vbc_core.lvu import LVUEvent, SignalLost, Symbol, Toggle

from ..inputs import CHANNEL, check_frame
from ..params import MotionParams
from ..toggle import match_cross
from .calibration import Calibration, calibrate_cross
from .config import StagedConfig
from .frames import FrameBuffer
from .lookback import (
    LookBack,
    as_stroke,
    look_back,
    read_back,
    replay_params,
    split_tool_stroke,
)
from .painted import Box, PaintedPixels, boxes_mask
from .reader import StrokeReader
from .search import SearchStage
from .types import CrossCandidate, ToolStroke
from .window import WindowStage

log = logging.getLogger(__name__)

#: How long (s) the pending mode waits for the window to cut the cross's last stroke.
_PENDING_SECONDS = 1.5


def to_grey(frame: np.ndarray) -> np.ndarray:
    """Grey version of a (checked) frame or window (a view for a grey one)."""
    if frame.ndim == 2:
        return frame
    if frame.shape[2] == 1:
        return frame[:, :, 0]
    code = cv2.COLOR_BGRA2GRAY if frame.shape[2] == 4 else cv2.COLOR_BGR2GRAY
    return cv2.cvtColor(frame, code)


class StagedDecoder:
    """Implements :class:`vbc_core.interfaces.Decoder` for the motion modality, staged."""

    channel = CHANNEL
    #: It reads grey frames only: ``vbc decode`` asks the frame source for grey ones
    #: (``prefer_grey``), which a video file gives without its colour conversion.
    takes_grey = True

    def __init__(self, config: StagedConfig | None = None,
                 protocol: MotionParams | None = None) -> None:
        self.cfg = config or StagedConfig()
        self.protocol = protocol or MotionParams()
        self._buffer = FrameBuffer(self.cfg.buffer.capacity)
        self._search = SearchStage(self.cfg.search, self._buffer.since, self.cfg.window,
                                   self.protocol)
        self._mode = "search"
        self._window: WindowStage | None = None
        self._reader: StrokeReader | None = None
        self._pending: tuple[CrossCandidate, LookBack] | None = None
        self._shape: tuple[int, int] | None = None
        self._last_t = -math.inf
        self._times: deque[float] = deque(maxlen=16)
        self._trace: list[dict] = []
        self._session_info: dict[str, Any] = {}
        self._painted = PaintedPixels(self.cfg.buffer.painted_margin)
        self._prev_index: int | None = None
        self._prev_t = -math.inf
        #: Frames skipped inside the session: (first, last, time seen before, time seen
        #: after), not yet told to the reader; and every skip's (before, after) times.
        self._holes: list[tuple[int, int, float, float]] = []
        self._unseen: list[tuple[float, float]] = []
        #: A tentative session (see the module docstring): its opening Toggle, the events
        #: held after it and the moves fed since its cross.
        self._held_open: Toggle | None = None
        self._held: list[LVUEvent] = []
        self._since_cross: list[ToolStroke] = []
        self._exclude: tuple[Box, ...] = ()
        #: A candidate the search proposed while another was pending.
        self._queued: CrossCandidate | None = None
        self.frames_search = 0
        self.frames_roi = 0
        #: Buffered frames the look-back measured inside one call of ``process`` (window
        #: work, though the call began in the search), and their wall and CPU seconds.
        self.catch_up_frames = 0
        self.catch_up_seconds = 0.0
        self.catch_up_cpu = 0.0
        self.sessions_opened = 0
        self.crosses_refused = 0

    # -- the Decoder protocol -----------------------------------------------------------

    @property
    def locked(self) -> bool:
        """Whether the window is being read (a session open, or its cross being finished)."""
        return self._mode != "search"

    @property
    def window_box(self) -> Box | None:
        """The window being read, ``(x0, y0, x1, y1)`` frame px, while ``locked`` (also
        while its session is tentative and its opening Toggle held back); else None. A
        coordinator excludes it from the search for other senders at once."""
        if self._mode == "search" or self._window is None:
            return None
        return tuple(int(v) for v in self._window.box)  # type: ignore[return-value]

    @property
    def held_open(self) -> Toggle | None:
        """A tentative session's opening Toggle, held back until its lead-in shows (see
        "tentative" in docs/decoder-staged.md); None when no session is tentative. A
        coordinator may judge where and when it opened before it is reported."""
        return self._held_open

    def process(self, frame: Any, t: float, index: int,
                invalid: np.ndarray | None = None,
                exclude: Sequence[Box] = ()) -> list[LVUEvent]:
        """Consume one frame; the events it completed.

        ``invalid`` (optional, 2-D, the frame's size, non-zero where the caller painted the
        frame over, as the hybrid decoder does a blinking LED): where a painting begins or
        ends between two frames, the flow there (and ``buffer.painted_margin`` px around)
        is no one's motion, for the search, the look-back and the window alike.

        ``exclude`` (optional): boxes ``(x0, y0, x1, y1)`` in frame px where the search
        must not start anything on this frame -- other senders' windows, read by other
        instances (``vbc_mbc.senders``): their pixels count as unchanged for the search, and
        no cross centred in one is looked back at. A window being read ignores them.
        """
        self._check(frame, t)
        assert self._shape is not None
        self._painted.note(index, invalid, (self._shape[0], self._shape[1]))
        self._exclude = tuple(tuple(int(v) for v in b) for b in exclude)  # type: ignore[misc]
        self._times.append(t)
        prev, self._prev_index = self._prev_index, index
        prev_t, self._prev_t = self._prev_t, t
        events: list[LVUEvent] = []
        if self._mode == "session" and prev is not None and index > prev + 1:
            self._holes.append((prev + 1, index - 1, prev_t, t))
            self._unseen.append((prev_t, t))
        if self._mode != "session":
            # The search goes on while a candidate is pending: it is only a trial, and
            # another sender's cross (or the real one beside an arm's elbow) may be under way.
            grey = to_grey(frame)
            self._buffer.push(index, t, grey)
            first = self._buffer.first_index
            self._painted.forget_before(first if first is not None else index)
            self.frames_search += 1
            cand = self._search.update(grey, t, index, self._unchanged(index, prev))
            if cand is not None and self._excluded(cand.centre):
                log.info("cross at (%.0f, %.0f) px is in an excluded window: not tried",
                         cand.centre[0], cand.centre[1])
            elif cand is not None and self._mode == "pending":
                self._queued = cand  # tried if the pending one is refused
            elif cand is not None:
                self._on_candidate(cand, t, index, events)
            if self._mode == "search":
                return events
        window = self._window
        assert window is not None
        self.frames_roi += 1
        if self._mode == "session":
            self._painted.forget_before(index)
        strokes = window.update(to_grey(window.crop(frame)), t, index,
                                self._painted.between(window.box, index, prev))
        if self._mode == "pending":
            self._on_pending(strokes, t, index, events)
        else:
            self._on_strokes(strokes, events)
            if self._mode == "session" and self._still_for(t, window.last_motion_t) \
                    > window.cfg.lost_timeout:
                self._end(events, window.flush("lost"),
                          f"no motion for {window.cfg.lost_timeout:g} s in the window")
        return events

    def _still_for(self, t: float, since: float) -> float:
        """Seconds from ``since`` to ``t`` on frames seen (a hole's time is no one's rest)."""
        hidden = sum(max(0.0, b - max(a, since)) for a, b in self._unseen if b > since)
        return t - since - hidden

    def finish(self) -> list[LVUEvent]:
        """End of stream: an open session is flushed, then reported lost unless it closed."""
        events: list[LVUEvent] = []
        if self._mode == "session":
            assert self._window is not None
            self._end(events, self._window.flush("flush"), "stream ended during a session")
        self._release()
        return events

    def _drop(self, why: str) -> None:
        """A tentative session ends: it was no session (nothing of it is reported)."""
        log.info("cross at frame %s dropped: %s", self._held_open.frame
                 if self._held_open is not None else None, why)
        self.crosses_refused += 1
        self._release()

    def trace(self) -> list[dict]:
        """One row per cross stroke and per symbol read (frames, measured chord, raw LVU)."""
        return list(self._trace)

    def annotate(self, frame: np.ndarray) -> np.ndarray:
        """``frame`` with the window, the tool point and the search's tracks drawn."""
        out = frame.copy() if frame.ndim == 3 else cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
        if self._window is not None:
            x0, y0, x1, y1 = self._window.box
            colour = (0, 200, 0) if self._mode == "session" else (0, 200, 255)
            cv2.rectangle(out, (x0, y0), (x1 - 1, y1 - 1), colour, 1)
            px, py = self._window.point
            cv2.circle(out, (int(round(px)), int(round(py))), 3, (0, 0, 255), -1)
            cv2.putText(out, self._mode, (x0, max(10, y0 - 4)), cv2.FONT_HERSHEY_SIMPLEX, 0.4,
                        colour, 1)
        else:
            inv = 1.0 / self.cfg.search.scale
            for tr in self._search.tracks:
                cx, cy = tr.centre
                cv2.circle(out, (int(cx * inv), int(cy * inv)), 4, (255, 128, 0), 1)
        return out

    # -- modes --------------------------------------------------------------------------

    def _on_candidate(self, cand: CrossCandidate, t: float, index: int,
                      events: list[LVUEvent]) -> None:
        """Look back over the buffer for the candidate's cross, at full resolution."""
        assert self._shape is not None
        w0, c0 = time.perf_counter(), time.process_time()
        lb = look_back(cand, self._buffer.since(cand.frame_start - self._buffer.capacity),
                       self._shape, self.cfg, self.protocol, self._frame_dt(),
                       self._painted)
        self.catch_up_frames += lb.window.frames
        self.catch_up_seconds += time.perf_counter() - w0
        self.catch_up_cpu += time.process_time() - c0
        log.info("cross candidate at (%.0f, %.0f), d %.1f px (track %d): %d moves re-measured,"
                 " cross %s", cand.centre[0], cand.centre[1], cand.d, cand.track_id,
                 len(lb.strokes), "found" if lb.cross_at is not None else "not yet")
        self._window = lb.window
        if lb.cross_at is not None:
            self._open(cand, lb, t, index, events)
        else:
            self._pending = (cand, lb)
            self._mode = "pending"

    def _on_pending(self, strokes: list[ToolStroke], t: float, index: int,
                    events: list[LVUEvent]) -> None:
        assert self._pending is not None
        cand, lb = self._pending
        if strokes:
            lb.extend(strokes, cand, self.cfg, self._frame_dt())
            if lb.cross_at is not None:
                self._open(cand, lb, t, index, events)
                return
        if t - cand.t > _PENDING_SECONDS:
            log.info("the window did not re-measure the candidate's cross: searching again")
            self.crosses_refused += 1
            self._release(keep_search=True)
            queued, self._queued = self._queued, None
            # the boxes to exclude may have grown since it was queued (another sender found)
            if queued is not None and not self._excluded(queued.centre):
                self._on_candidate(queued, t, index, events)

    def _open(self, cand: CrossCandidate, lb: LookBack, t: float, index: int,
              events: list[LVUEvent]) -> None:
        """Calibrate on the re-measured cross; a session opens when it is one."""
        cross = lb.cross
        assert cross is not None
        # A window overlapping another sender's is judged by the coordinator, which knows
        # both (vbc_mbc.senders): the larger cross may be this one, the other its arm's.
        cal = calibrate_cross(cross, self.protocol, self.cfg.reader.calibration)
        if cal is None:
            log.info("the re-measured strokes are not a cross: searching again")
            self.crosses_refused += 1
            self._release(keep_search=True)
            return
        if self._read_back(cand, lb, events):
            return
        self._mode = "session"
        self._pending = None
        self._queued = None
        self._buffer.reset()
        self._search.reset()
        assert self._window is not None
        self._start(cal, cross, t, index, {
            "window_px": lb.window.box, "roi_radius_px": float(lb.window.radius),
            "d_px": float(cand.d), "ofc": cand.track_id, "d_source": "lookback",
            "cross_residual": float(cand.residual)})
        self._on_strokes(lb.after, events)

    def _read_back(self, cand: CrossCandidate, lb: LookBack, events: list[LVUEvent]) -> bool:
        """A session read back from the buffer that the cross just re-measured closes
        (:func:`~.lookback.read_back`: passers-by hid its opening cross from the search and
        the window), read whole as a tentative one; whether it closed on this cross (then
        the decoder searches again; else the cross opens a session of its own)."""
        cross = lb.cross
        assert cross is not None
        frames = list(self._buffer.since(cross[0].frame_start - self._buffer.capacity))
        back = read_back(cross, frames, lb.window.box, lb.window.d, self.cfg, self.protocol,
                         self._frame_dt(), self._painted)
        if back is None:
            return False
        opening = back.cross
        log.info("the cross at frames %d-%d follows a session read back from frames %d-%d "
                 "(closed on it: %s)", cross[0].frame_start, cross[-1].frame_end,
                 opening[0].frame_start, opening[-1].frame_end, back.closed)
        self._mode = "session"
        last = opening[-1]
        self._start(back.calibration, opening, last.t_end, last.frame_end, {
            "window_px": lb.window.box, "roi_radius_px": float(lb.window.radius),
            "d_px": float(cand.d), "ofc": cand.track_id, "d_source": "read back",
            "cross_residual": float(cand.residual)})
        feed = back.after if back.closed else back.after[:-len(cross)]
        self._on_strokes(feed, events)
        if self._mode == "session":
            self._end(events, [], "the session read back did not close")
        if back.closed:
            return True
        self._window = lb.window  # the cross opens a session of its own
        return False

    def _start(self, cal: Calibration, cross: Sequence[ToolStroke], t: float, index: int,
               info: dict[str, Any]) -> None:
        """A tentative session on the calibrated ``cross``: a fresh reader, the opening
        Toggle held until the lead-in shows."""
        self._reader = StrokeReader(cal, self.protocol, self.cfg.reader, channel=CHANNEL)
        for k, s in enumerate(cross, start=1):
            self._trace.append({"kind": "cross", "stroke": k, "frame_start": s.frame_start,
                                "frame_end": s.frame_end, "t_start": s.t_start,
                                "t_end": s.t_end, "chord_px": round(s.chord, 3),
                                "start_px": [round(float(v), 2) for v in s.points[0]],
                                "end_px": [round(float(v), 2) for v in s.points[-1]]})
        centre = tuple(float(v) for v in cal.centre)
        self._session_info = {"roi_centre_px": centre, "d_px": info["d_px"]}
        # The Toggle's own time is when the cross was found (a pending trial on another
        # cross can delay that by seconds); "cross_end_t" is when its last stroke ended: a
        # coordinator tells an arm's cross drawn in step with its tool's by it.
        self._held_open = Toggle(t=t, frame=index, channel=CHANNEL, info={
            "opens": True, "roi_centre_px": centre, **info,
            "cross_end_t": float(cross[-1].t_end), "decoder": "staged"})
        self._held = []
        self._since_cross = []

    def _confirm(self, events: list[LVUEvent]) -> None:
        """The tentative session's lead-in showed: the opening Toggle and what was held."""
        if self._held_open is None:
            return
        self.sessions_opened += 1
        events.append(self._held_open)
        events.extend(self._held)
        self._held_open, self._held = None, []
        self._since_cross = []

    def _later_cross(self, upto: int) -> tuple[list[ToolStroke], int] | None:
        """The latest whole cross among the moves fed to a tentative session before its
        ``upto``-th (that one reached the circle): the moves cut at rounded corners as the
        look-back cuts them, and the index of the cross's first; or None."""
        cut: list[ToolStroke] = []
        for s in self._since_cross[:upto]:
            cut.extend(split_tool_stroke(s))
        conv = [as_stroke(s) for s in cut]
        params = dataclasses.replace(replay_params(self.cfg), allow_missing_first=False)
        for i in range(len(conv) - 7, -1, -1):
            if match_cross(conv[i:i + 7], params) is not None:
                return cut, i
        return None

    def _on_strokes(self, strokes: list[ToolStroke], events: list[LVUEvent]) -> None:
        """Moves of the session to the reader; its closing cross ends the session. While
        the session is tentative, its events are held and its moves kept; the first move
        that takes the reader out of its lead-in confirms it, or re-opens it on a later
        whole cross among the moves before that one."""
        for k, s in enumerate(strokes):
            reader = self._reader
            if reader is None:
                return
            if self._held_open is not None:
                self._since_cross.append(s)
                out = self._held
            else:
                out = events
            holes = [h for h in self._holes if h[0] <= s.frame_end]
            self._holes = self._holes[len(holes):]
            for first, last, before, after in holes:
                if last < s.frame_start:  # a hole between two moves: no row shows it
                    new = reader.unseen(before, after, first, last)
                    self._note(new)
                    out.extend(new)
            new = reader.update(s)
            self._note(new)
            out.extend(new)
            if self._held_open is not None and reader.phase != "lead_in":
                if self._reopen(len(self._since_cross) - 1, strokes[k + 1:], events):
                    return
                self._confirm(events)
            if reader.closed:
                self._release()
                return

    def _reopen(self, upto: int, rest: list[ToolStroke], events: list[LVUEvent]) -> bool:
        """Whether a later whole cross among the tentative session's moves before its
        ``upto``-th re-opened it (on that cross; the moves after it, the ``upto``-th on and
        ``rest`` fed again); else the session stands."""
        found = self._later_cross(upto)
        if found is None:
            return False
        cut, i = found
        cal = calibrate_cross(cut[i:i + 7], self.protocol, self.cfg.reader.calibration)
        if cal is None:
            return False
        assert self._held_open is not None
        info = {k: v for k, v in self._held_open.info.items()
                if k not in ("opens", "roi_centre_px", "cross_end_t", "decoder")}
        info["d_source"] = "later cross"
        log.info("a later cross (frames %d-%d) before the lead-in: the session opens there",
                 cut[i].frame_start, cut[i + 6].frame_end)
        last = cut[i + 6]
        again = cut[i + 7:] + self._since_cross[upto:] + rest  # the lead-in among them
        self._start(cal, cut[i:i + 7], last.t_end, last.frame_end, info)
        self._on_strokes(again, events)
        return True

    def _end(self, events: list[LVUEvent], last: list[ToolStroke], why: str) -> None:
        """The session ends without (yet) its closing cross: the last moves, the reader's
        flush, and a ``SignalLost`` unless the reader read the close meanwhile. A session
        still tentative was none: it is dropped."""
        self._on_strokes(last, events)
        if self._held_open is not None:
            self._drop(why)
            return
        reader = self._reader
        if reader is not None:
            new = reader.finish()
            self._note(new)
            events.extend(new)
            if not reader.closed:
                events.append(SignalLost(why, t=self._last_t, channel=CHANNEL))
        self._release()

    def _note(self, events: list[LVUEvent]) -> None:
        for e in events:
            if isinstance(e, Symbol):
                self._trace.append({"kind": "arc", "frame_start": e.frame_start,
                                    "frame_end": e.frame_end, "t_start": e.t_start,
                                    "t_end": e.t_end, "raw": e.raw, "lvu": e.lvu,
                                    "confidence": e.confidence})

    def _release(self, keep_search: bool = False) -> None:
        """Back to the search (its tracks and buffer kept when ``keep_search``: no session
        consumed the frames, and the search went on while a candidate was pending)."""
        if self._mode != "search" and not keep_search:
            self._search.reset()
            self._buffer.reset()
        self._mode = "search"
        self._window = None
        self._reader = None
        self._pending = None
        self._holes = []
        self._unseen = []
        self._held_open, self._held, self._since_cross = None, [], []
        if not keep_search:
            self._queued = None

    # -- input --------------------------------------------------------------------------

    def _excluded(self, centre: tuple[float, float]) -> bool:
        """Whether a cross centred on ``centre`` (frame px) lies in an ``exclude`` box."""
        x, y = centre
        return any(x0 <= x < x1 and y0 <= y < y1 for x0, y0, x1, y1 in self._exclude)

    def _unchanged(self, index: int, prev: int | None) -> np.ndarray | None:
        """What the search must see as unchanged on this frame: the painted pixels that
        stepped since the last frame and the excluded boxes (a full-frame 0/1 mask), or
        None."""
        assert self._shape is not None
        h, w = self._shape[0], self._shape[1]
        mask = self._painted.between((0, 0, w, h), index, prev)
        if self._exclude:
            mask = boxes_mask(self._exclude, (h, w), mask)
        return mask

    def _frame_dt(self) -> float:
        """Median time between recent frames (s); 1/30 if unknown."""
        ts = np.diff(np.asarray(self._times, np.float64))
        ts = ts[ts > 0]
        return float(np.median(ts)) if len(ts) else 1.0 / 30.0

    def _check(self, frame: Any, t: float) -> None:
        self._shape = check_frame(frame, t, self._last_t, self._shape)
        self._last_t = t
