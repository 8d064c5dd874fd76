"""Several MBC senders in view, decoded at once: :class:`SenderCoordinator`.

One decoder instance reads one sender. The coordinator keeps:

* a **slot** per locked sender: its own decoder instance, given every frame but measuring
  only its window (that is what a locked decoder does);
* one **searcher**: a decoder instance searching the whole frame except the windows the
  slots (and the keepers below) own, given to it as exclusion boxes, so a locked sender's
  motion is not found a second time. It runs only while fewer than ``max_senders`` senders
  are locked: with all slots taken the search stops, and its cost with it;
* a **keeper** per window whose session just ended: the instance that read it goes on
  searching in that window only (every pixel outside it excluded) for ``handover_s``, so
  that the same sender's next session is found where its last one was, by an instance
  that has none of the old session's frames buffered (a searcher that had them could read
  the old session back a second time). Then the window returns to the common search.

When the searcher locks on a sender it becomes that sender's slot and a fresh searcher
replays the last ``replay_s`` of frames (the other windows excluded), so that a second
sender whose cross began while the first was being found is not missed. A session opened
on a partial cross may be *tentative*: its events (and so its window)
are held until its symbols confirm it; meanwhile the new searcher waits, the frames are
kept, and it replays them once the window is known (a dropped tentative session's instance
becomes the searcher again).

A message is only given for a sender's own window: a new session that follows another's
cross (an arm's part drawing it in step, smaller) or whose window overlaps another's is that
sender's and is dropped, unless the other one's cross follows the new one's (the arm's cross
was found first): then that one is dropped (``_judge``). Every slot is given the other
windows as exclusions (a staged decoder whose candidate is pending still searches).

Sender ids are per window position: "s1", "s2", ... in the order their first session
opened; a session that opens on a window whose centre lies within an earlier sender's
circle (its ROI radius) takes that sender's id. Every event is stamped with its ``sender``.
Events are in time order per sender; a sender found by a replay reports its events a
moment later than the other senders' of the same frames.

**What a decoder must support to be coordinated** (``make`` returns a new instance):

* ``process(frame, t, index, invalid=None, exclude=())``: ``exclude``, boxes
  ``(x0, y0, x1, y1)`` in frame pixels in which the search must not start anything on
  this frame (a locked decoder ignores them); frames may be grey (2-D);
* ``locked``: whether it has a session open (or is reading a tentative one);
* the opening ``Toggle`` (``info["opens"]`` true) carries ``info["window_px"]`` (the
  window it reads, x0, y0, x1, y1), ``info["roi_centre_px"]`` and ``info["roi_radius_px"]``;
* ``finish()``, ``annotate(frame)``, ``trace()`` as ``vbc_core.interfaces.Decoder``.

``vbc_mbc.stages.pipeline.StagedDecoder`` supports all of it (:func:`coordinated_staged`).
Pure coordination: no flow, no pixels measured here beyond one grey conversion per frame
and the replay buffer.
"""

from __future__ import annotations

import logging
import math
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import cv2
import numpy as np

from vbc_core.lvu import LVUEvent, SignalLost, Toggle
from vbc_core.params import Range, check_table, spec

log = logging.getLogger(__name__)

Box = tuple[int, int, int, int]

#: ``max_senders``: how many senders may be locked at once. Each locked sender costs one
#: window measurement per frame (its own instance) and, while one more may still be found,
#: the search runs beside them on the rest of the frame; 1 is the single-sender decoder
#: exactly (no searcher while locked, no replay buffer), and the default: looking for a
#: second sender about doubled the CPU time of one-sender clips (docs/senders.md). 16 is
#: far beyond what one 640x480 view holds (three senders side by side at 2 m fill it) and
#: bounds the instances kept.
SENDER_OPTIONS: dict[str, Range] = {"max_senders": spec(1, 1, 16)}

#: A follower's cross (``SenderCoordinator._follows``) ends within this many seconds of its
#: sender's (it is drawn by the same motion), is at most this fraction of its size (the
#: elbow follows the tool by about a third, the forearm by less than all), and lies within
#: this many of its strokes d of it (the arm reaches 0.55 m from the window centre, 17 d).
IN_STEP_S = 0.5
FOLLOWER_RATIO = 0.8
REACH_D = 25.0
#: An arm's part rests when its tool rests, so its cross ends when the tool's does, within a
#: frame or so of measurement; a second sender's cross ends that close to a first one's only
#: by chance. Where an older session's window does not overlap the new one's, it is taken
#: for the new one's arm only when its cross ended within this many seconds of the new one's
#: (two frame periods at 30 fps; docs/senders.md has the measured ends).
ARM_IN_STEP_S = 0.07


def sender_options(options: dict[str, Any]) -> dict[str, Any]:
    """Pop and check the coordinator's own keys from a decoder's options (one-line
    :class:`~vbc_core.params.ParamError` naming a bad one)."""
    mine = {k: options.pop(k) for k in list(options) if k in SENDER_OPTIONS}
    return check_table(SENDER_OPTIONS, mine, what="mbc decoder parameter")


@dataclass
class _Member:
    """One decoder instance and what the coordinator knows of it."""

    dec: Any
    #: The sender its current (or last) session came from; "" before its first.
    sender: str = ""
    #: The window it reads or keeps (frame px), when known.
    box: Box | None = None
    #: A keeper's end of watch (clip time).
    until: float = math.inf
    traces: list[dict] = field(default_factory=list)
    #: Its session's opening: (t, centre, d) from the opening Toggle (t: its cross's end,
    #: ``SenderCoordinator._cross_t``).
    opened: tuple[float, tuple[float, float], float] | None = None
    #: When its last session ended (clip time; None: not yet): the closing cross ends then,
    #: and the arm's elbow draws one in step with it.
    closed: float | None = None
    #: Its session is another sender's (``SenderCoordinator._judge``): dropped.
    follower: bool = False
    #: The member whose sender its dropped session belongs to (its window is ignored while
    #: that one's is owned).
    leader: _Member | None = None
    #: The opening last judged, (t, centre, d) of its held or reported Toggle: once each.
    judged: Any = None
    #: A searcher begun while other senders were locked or kept (their windows excluded
    #: from its replay): once none is, it is replaced by a fresh searcher replayed the kept
    #: frames with nothing excluded.
    beside: bool = False


class SenderCoordinator:
    """Decodes every sender in view, each with its own decoder (see the module doc).

    ``make()`` returns a new decoder instance; ``max_senders`` (:data:`SENDER_OPTIONS`);
    ``replay_s``: seconds of frames kept to replay to a new searcher (a cross's length,
    slow senders included: the staged search's ``cross_max_seconds``, 11 s);
    ``handover_s``: how long a finished session's window stays with its keeper (at least
    the searcher's own look-back, so that it never reads that session back);
    ``exclude_margin``: each side of an excluded window grows by this fraction of its size
    (the arm moves around its window too). A searcher begun while other senders were
    locked or kept is replaced, once none is, by a fresh one replayed the kept frames.
    """

    channel = "mbc"

    def __init__(self, make: Callable[[], Any], max_senders: int = 1, replay_s: float = 11.0,
                 handover_s: float = 30.0, exclude_margin: float = 0.25) -> None:
        opts = check_table(SENDER_OPTIONS, {"max_senders": max_senders},
                           what="mbc decoder parameter")
        self.max_senders = int(opts["max_senders"])
        self._make = make
        self.replay_s = float(replay_s)
        self.handover_s = float(handover_s)
        self.exclude_margin = float(exclude_margin)
        first = make()
        self.channel = getattr(first, "channel", "mbc")
        #: Its instances read grey frames only (``make()``'s ``takes_grey``): then so does
        #: the coordinator (it handles 2-D frames), and ``vbc decode`` asks the source for
        #: grey ones (``prefer_grey``), as it does for one decoder.
        self.takes_grey = bool(getattr(first, "takes_grey", False))
        self._searcher: _Member | None = _Member(first)
        self._slots: list[_Member] = []
        self._keepers: list[_Member] = []
        self._retired: list[_Member] = []
        #: Windows of followers (part of a locked sender's arm seen drawing its cross),
        #: excluded while that sender is read or kept.
        self._ignored: list[tuple[Box, _Member]] = []
        self._frames: deque[tuple[int, float, np.ndarray, Any]] = deque()
        #: (id, centre, radius) of every sender seen, for ids stable per window.
        self._ids: list[tuple[str, tuple[float, float], float]] = []
        self._size: tuple[int, int] | None = None
        #: Frames replayed to new searchers so far (a diagnostic of the replays' cost).
        self.frames_replayed = 0

    # -- public -------------------------------------------------------------------------

    @property
    def locked(self) -> bool:
        """Whether any sender's session is open."""
        return bool(self._slots) or bool(self._searcher and self._searcher.dec.locked)

    @property
    def senders(self) -> list[str]:
        """The ids of the senders whose sessions are open."""
        return [m.sender for m in self._slots]

    def process(self, frame: Any, t: float, index: int, invalid: Any | None = None
                ) -> list[LVUEvent]:
        """Consume one frame; the events it completed, each naming its ``sender``."""
        if self.max_senders == 1:  # the single decoder, untouched
            assert self._searcher is not None
            return self._tag(self._searcher, self._searcher.dec.process(frame, t, index,
                                                                        invalid))
        grey = frame  # kept for replays: a new array (a caller may reuse its own)
        if isinstance(frame, np.ndarray) and frame.ndim == 3 and frame.shape[2] in (3, 4):
            code = cv2.COLOR_BGR2GRAY if frame.shape[2] == 3 else cv2.COLOR_BGRA2GRAY
            grey = cv2.cvtColor(frame, code)
        elif isinstance(frame, np.ndarray):
            grey = frame.copy()
        if isinstance(grey, np.ndarray):
            self._size = (grey.shape[1], grey.shape[0])
        self._frames.append((index, t, grey, invalid))
        while self._frames and t - self._frames[0][1] > self.replay_s:
            self._frames.popleft()
        events: list[LVUEvent] = []
        for m in list(self._slots):
            if not m.follower:  # (one another's session just showed to be its sender's)
                # A slot whose candidate is pending still searches: not in others' windows.
                events += self._tag(m, m.dec.process(grey, t, index, invalid,
                                                     exclude=self._owned(m)))
                self._judge_held(m)
            if m.follower:
                events += self._drop(m)
            elif not m.dec.locked:
                self._release(m, t)
        for m in list(self._keepers):
            if t > m.until:
                self._retire(m, self._keepers)
                continue
            events += self._tag(m, m.dec.process(grey, t, index, invalid,
                                                 exclude=self._outside(m.box)))
            if m.dec.locked and m.closed is not None:  # a new session: the last is over
                m.opened, m.closed = None, None
            self._judge_held(m)
            if m.follower:
                events += self._drop(m)
            elif m.dec.locked:
                self._keepers.remove(m)
                self._slots.append(m)
        if self._searcher is not None:
            m = self._searcher
            events += self._tag(m, m.dec.process(grey, t, index, invalid,
                                                 exclude=self._owned()))
            self._judge_held(m)
            if m.follower:
                events += self._drop(m)
            elif m.dec.locked:
                self._slots.append(m)
                self._searcher = None
        if (self._searcher is not None and self._searcher.beside and not self._slots
                and not self._keepers):
            self._retire(self._searcher, None)
            self._searcher = None
        events += self._spawn()
        return events

    def finish(self) -> list[LVUEvent]:
        """End of stream: every open session is reported lost (see the decoder's)."""
        events: list[LVUEvent] = []
        for m in self._members():
            events += self._drop(m) if m.follower else self._tag(m, m.dec.finish())
        return events

    def annotate(self, frame: np.ndarray) -> np.ndarray:
        """Every instance's overlay on one copy of ``frame``, each window named by its
        sender id."""
        out = frame
        for m in self._members():
            out = m.dec.annotate(out)
            if m.box is not None and m.sender and m in self._slots:
                x0, y0 = m.box[:2]
                cv2.putText(out, m.sender, (x0 + 2, y0 + 14), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                            (255, 0, 255), 1)
        return out if out is not frame else frame.copy()

    def trace(self) -> list[dict]:
        """Every instance's trace rows, each with its ``sender``, in frame order."""
        rows = []
        for m in self._retired + self._members():
            rows += m.traces + [{**r, "sender": m.sender} for r in m.dec.trace()]
        return sorted(rows, key=lambda r: (r.get("frame_start") or 0))

    # -- internals ----------------------------------------------------------------------

    def _members(self) -> list[_Member]:
        return self._slots + self._keepers + ([self._searcher] if self._searcher else [])

    def _grow(self, box: Box) -> Box:
        x0, y0, x1, y1 = box
        mx, my = self.exclude_margin * (x1 - x0), self.exclude_margin * (y1 - y0)
        return (int(x0 - mx), int(y0 - my), int(math.ceil(x1 + mx)), int(math.ceil(y1 + my)))

    def _owned(self, but: _Member | None = None) -> list[Box]:
        """The windows the slots and keepers (all but ``but``) own, and their followers':
        what a search must not look at."""
        live = [m for m in self._slots + self._keepers if not m.follower]
        self._ignored = [(b, m) for b, m in self._ignored if m in live]
        boxes = [self._box(m) for m in live if m is not but]
        return ([self._grow(b) for b in boxes if b is not None]
                + [self._grow(b) for b, _ in self._ignored])

    def _box(self, m: _Member) -> Box | None:
        """The window ``m`` reads: the one its decoder tells (a keeper's new session), else
        its last opening's."""
        told = self._told(m)
        return told if told is not None else m.box

    @staticmethod
    def _told(m: _Member) -> Box | None:
        """The window ``m``'s decoder says it reads before its session's opening Toggle
        (``window_box``, the staged decoder's: its tentative sessions are held until their
        lead-in shows), or None."""
        box = getattr(m.dec, "window_box", None)
        return tuple(int(v) for v in box) if box is not None else None  # type: ignore[return-value]

    @staticmethod
    def _in_step(mine: tuple[float, tuple[float, float], float],
                 theirs: tuple[float, tuple[float, float], float],
                 closed: float | None = None, within: float = IN_STEP_S) -> bool:
        """Whether the cross ``mine`` (t, centre, d) is one another part of the arm that
        drew ``theirs`` drew beside it: it ended within ``within`` s of it (or within
        ``IN_STEP_S`` of that session's end, ``closed``: its closing cross), it is under
        ``FOLLOWER_RATIO`` of its size and centred within ``REACH_D`` of its strokes from
        it."""
        t, centre, d = mine
        t2, c2, d2 = theirs
        return (SenderCoordinator._ended_near(t, t2, closed, within)
                and d < FOLLOWER_RATIO * d2 and math.dist(centre, c2) <= REACH_D * d2)

    @staticmethod
    def _ended_near(t: float, t2: float, closed: float | None, within: float) -> bool:
        """Whether a cross ended at ``t`` ended within ``within`` s of another's end ``t2``,
        or within ``IN_STEP_S`` of that sender's closing cross (``closed``, None: not yet)."""
        return abs(t - t2) <= within or (closed is not None and abs(t - closed) <= IN_STEP_S)

    def _opening(self, m: _Member) -> tuple[float, tuple[float, float], float] | None:
        return m.opened or self._held_opening(m)

    def _follows(self, m: _Member) -> _Member | None:
        """The session ``m``'s new one follows, if any (``_in_step``): the cross another
        part of that sender's arm (its forearm, the elbow: they move in step with the tool,
        less far) drew outside its window; a second sender drawing its cross in step with
        a first one's opening or closing cross, nearby and farther away, would be taken
        for one (docs/senders.md)."""
        mine = self._opening(m)
        if mine is None:
            return None
        for o in self._slots + self._keepers:
            theirs = self._opening(o)
            if o is not m and theirs is not None and not o.follower and self._in_step(
                    mine, theirs, o.closed, self._within(m, o)):
                return o
        return None

    def _within(self, m: _Member, o: _Member) -> float:
        """How close (s) the ends of ``m``'s and ``o``'s crosses must be for one to be the
        other's arm: ``IN_STEP_S``, or ``ARM_IN_STEP_S`` when their windows do not overlap
        and ``m``'s decoder tells its window while tentative (``window_box``, the staged
        one's, which also tells its cross's end); a decoder without it is given
        ``IN_STEP_S``."""
        if not hasattr(m.dec, "window_box") or self._overlaps(self._box(m), self._box(o)):
            return IN_STEP_S
        return ARM_IN_STEP_S

    def _overlaps(self, box: Box | None, other: Box | None) -> bool:
        """Whether the window ``box`` overlaps ``other`` grown (``exclude_margin``)."""
        if box is None or other is None:
            return False
        x0, y0, x1, y1 = box
        g = self._grow(other)
        return x0 < g[2] and g[0] < x1 and y0 < g[3] and g[1] < y1

    def _overlapped(self, m: _Member) -> _Member | None:
        """The member whose window (or one of its followers' ignored) ``m``'s window
        overlaps, if any: one window holds one sender's session. Only for a decoder that
        tells its window while tentative (``window_box``, the staged one, which refused such
        windows itself before): another decoder's window is not known while tentative, and
        a second sender farther away may stand close beside a near one's large window
        (docs/senders.md has the case)."""
        if not hasattr(m.dec, "window_box"):
            return None
        box, mine = self._box(m), self._opening(m)
        owners = [(self._box(o), o) for o in self._slots + self._keepers
                  if o is not m and not o.follower]
        trial = None
        for b, o in owners + self._ignored:
            if o is not m and self._overlaps(box, b):
                theirs = self._opening(o)
                if theirs is None:
                    trial = trial or o
                elif mine is None or self._theirs(mine, theirs, o.closed, b):
                    return o
        return trial

    @staticmethod
    def _theirs(mine: tuple[float, tuple[float, float], float],
                theirs: tuple[float, tuple[float, float], float], closed: float | None,
                box: Box) -> bool:
        """Whether the cross ``mine``, whose window overlaps ``box`` (the window of the
        sender whose opening is ``theirs``, or of one of its arm's dropped crosses), is that
        sender's: centred inside that window (its own cross found again), or ended within
        ``IN_STEP_S`` of that sender's opening or closing cross (its arm draws crosses
        only as its tool does). A cross beside it at another time is another sender's,
        standing behind or beside that one's arm."""
        (x, y), t = mine[1], mine[0]
        inside = box[0] <= x < box[2] and box[1] <= y < box[3]
        return inside or SenderCoordinator._ended_near(t, theirs[0], closed, IN_STEP_S)

    def _judge(self, m: _Member) -> None:
        """Whether ``m``'s new session (its opening, held or reported; judged once)
        is a sender's own. It is not when it follows another's cross (``_follows``) or when
        its window overlaps another's (``_overlapped``: that sender's, read there already,
        e.g. its arm drawing the lead-in or a symbol beside its window, or the same cross
        found a second time): ``m`` is marked a follower of that one. An open session whose
        cross follows ``m``'s (its arm's cross found first, the tool's larger one a moment
        later) is marked ``m``'s follower instead, and ``m`` stands: the same rule as
        ``_follows``, whichever of the two crosses was found first; but when the two
        windows do not overlap (an elbow stands beside its tool's window at 1 m) only a
        cross ended within ``ARM_IN_STEP_S`` of ``m``'s: a farther sender beside a near
        one may draw its cross a moment apart from it. Marked members are dropped by the
        caller (``_drop``)."""
        opening = self._opening(m)
        if opening is None or m.judged == opening:
            return
        m.judged = opening
        leader = self._follows(m)
        if leader is None:
            mine = self._opening(m)
            for o in self._slots:
                theirs = self._opening(o)
                if o is m or o.follower or mine is None or theirs is None:
                    continue
                if self._in_step(theirs, mine, within=self._within(m, o)):
                    o.follower, o.leader = True, m
                    log.info("sender %s's session follows a larger cross at %s: dropped",
                             o.sender or "(tentative)", mine[1])
            leader = self._overlapped(m)
            if leader is not None and self._opening(leader) is None:
                # That window holds a trial only (a candidate pending, no cross yet): which
                # of the two is the sender's is not known until it opens or is refused, so
                # ``m`` is judged again then (an elbow's pending trial dropped the tool's
                # larger cross found beside it, and then opened on the elbow).
                m.judged = None
                return
        if leader is not None:
            m.follower, m.leader = True, leader

    def _judge_held(self, m: _Member) -> None:
        """Judge ``m``'s tentative session at once when its decoder tells its held opening
        (``held_open``: the staged decoder's, until the lead-in shows). An arm's elbow or
        forearm draws a cross in step with its tool's, its tentative session can stay so
        for many seconds, and meanwhile it takes a slot the search for another sender
        needs."""
        if m.follower or m.opened is not None or self._held_opening(m) is None:
            return
        self._judge(m)

    @staticmethod
    def _held_opening(m: _Member) -> tuple[float, tuple[float, float], float] | None:
        """(t, centre, d) of ``m``'s tentative session from its held opening Toggle."""
        held = getattr(m.dec, "held_open", None)
        info = getattr(held, "info", None) or {}
        centre = info.get("roi_centre_px")
        if held is None or centre is None or not info.get("d_px"):
            return None
        return (SenderCoordinator._cross_t(held), (float(centre[0]), float(centre[1])),
                float(info["d_px"]))

    @staticmethod
    def _cross_t(opening: Toggle) -> float:
        """When the opening's cross ended: its ``info["cross_end_t"]`` when the decoder tells
        it (the staged one does), else the Toggle's time (a decoder that opens as it sees
        the cross end). The time the cross was *found* is no measure of being in step:
        a pending trial on another cross delays finding an arm's cross by seconds."""
        end = opening.info.get("cross_end_t")
        return float(end) if end is not None else float(opening.t)

    def _drop(self, m: _Member) -> list[LVUEvent]:
        """Retire a follower, its window ignored while its leader's is owned; a session
        whose opening was reported already ends with a ``SignalLost``."""
        box = self._box(m)
        if box is not None and m.leader is not None:
            self._ignored.append((box, m.leader))
        leader = m.leader.sender or "(tentative)" if m.leader is not None else "?"
        log.info("session at %s is sender %s's: dropped", box, leader)
        out: list[LVUEvent] = []
        if m.opened is not None and m.sender:
            out.append(SignalLost(f"the session was another sender's ({leader})",
                                  t=self._frames[-1][1] if self._frames else 0.0,
                                  channel=self.channel, sender=m.sender))
        for where in (self._slots, self._keepers):
            if m in where:
                self._retire(m, where)
                return out
        if self._searcher is m:
            self._searcher = None
        self._retire(m, None)
        return out

    def _outside(self, box: Box | None) -> list[Box]:
        """Everything but ``box`` (grown): what its keeper must not look at."""
        if box is None or self._size is None:
            return []
        w, h = self._size
        x0, y0, x1, y1 = self._grow(box)
        return [(0, 0, w, y0), (0, y1, w, h), (0, y0, x0, y1), (x1, y0, w, y1)]

    def _pending(self) -> bool:
        """Whether a slot reads a session whose window it has not told yet (tentative):
        the search for one more sender waits, since it would find that session's cross
        again. A decoder that tells its window meanwhile (``window_box``) does not hold
        it up: that window is excluded instead (a tentative session may stay so for many
        seconds, e.g. an arm's elbow drawing its sender's cross, and another sender's
        cross meanwhile would be missed)."""
        return any((m.box is None or not m.sender) and self._told(m) is None
                   for m in self._slots)

    def _id_for(self, centre: tuple[float, float], radius: float) -> str:
        """The id of the sender at ``centre``: an earlier one's whose circle holds it, not
        taken by an open session, else a new one."""
        taken = {m.sender for m in self._slots}
        for k, (sid, c, r) in enumerate(self._ids):
            if sid not in taken and math.dist(c, centre) <= max(r, radius):
                self._ids[k] = (sid, centre, max(r, radius))
                return sid
        sid = f"s{len(self._ids) + 1}"
        self._ids.append((sid, centre, radius))
        return sid

    def _tag(self, m: _Member, events: Sequence[LVUEvent]) -> list[LVUEvent]:
        out: list[LVUEvent] = []
        for ev in events:
            if m.follower:
                continue
            if isinstance(ev, Toggle) and ev.info.get("opens"):
                info = ev.info
                window = info.get("window_px")
                centre = info.get("roi_centre_px")
                if window is not None:
                    m.box = tuple(int(v) for v in window)  # type: ignore[assignment]
                m.opened, m.closed = None, None
                if centre is not None and info.get("d_px"):
                    m.opened = (self._cross_t(ev), (float(centre[0]), float(centre[1])),
                                float(info["d_px"]))
                self._judge(m)
                if m.follower:
                    m.opened = None  # nothing of it was reported
                    continue
                if centre is not None:
                    m.sender = self._id_for((float(centre[0]), float(centre[1])),
                                            float(info.get("roi_radius_px") or 0.0))
                elif not m.sender:
                    m.sender = f"s{len(self._ids) + 1}"
                    self._ids.append((m.sender, (math.nan, math.nan), 0.0))
                log.info("sender %s: session opened at frame %s", m.sender, ev.frame)
            out.append(replace(ev, sender=m.sender) if m.sender else ev)
        return out

    def _release(self, m: _Member, t: float) -> None:
        """``m``'s session ended: it keeps its window for ``handover_s``, or, when its
        window was never known (a tentative session dropped), searches again if no one
        does."""
        self._slots.remove(m)
        m.closed = t
        if m.box is not None:
            m.until = t + self.handover_s
            self._keepers.append(m)
        elif self._searcher is None:
            self._searcher = m
        else:
            self._retire(m, None)

    def _retire(self, m: _Member, where: list[_Member] | None) -> None:
        if where is not None:
            where.remove(m)
        m.traces += [{**r, "sender": m.sender} for r in m.dec.trace()]
        m.dec = _Done(m.dec)
        self._retired.append(m)

    def _spawn(self) -> list[LVUEvent]:
        """A new searcher when there is none and one more sender may lock, replayed the
        kept frames (the owned windows excluded); repeated while a replay locks."""
        events: list[LVUEvent] = []
        for _ in range(self.max_senders + 1):
            if (self._searcher is not None or len(self._slots) >= self.max_senders
                    or self._pending()):
                break
            beside = bool(self._slots or self._keepers)
            m = _Member(self._make(), beside=beside)
            exclude = self._owned()
            locked = False
            for index, t, grey, invalid in list(self._frames):
                self.frames_replayed += 1
                if locked:
                    events += self._tag(m, m.dec.process(grey, t, index, invalid,
                                                         exclude=self._owned(m)))
                    self._judge_held(m)
                    if m.follower:
                        events += self._drop(m)
                        break
                    if not m.dec.locked:
                        self._release(m, t)
                        break
                    continue
                events += self._tag(m, m.dec.process(grey, t, index, invalid,
                                                     exclude=exclude))
                self._judge_held(m)
                if m.follower:
                    events += self._drop(m)
                    locked = True  # this replay is spent; the next one ignores it
                    break
                if m.dec.locked:
                    self._slots.append(m)
                    locked = True
            if not locked:
                self._searcher = m
        return events

def coordinated_staged(config: Any = None, max_senders: int = 1) -> SenderCoordinator:
    """The staged :class:`~vbc_mbc.stages.pipeline.StagedDecoder` (``config``: a
    ``StagedConfig``) coordinated: ``vbc decode --modality mbc --decoder staged``'s decoder.

    A replay covers the longest cross the search accepts (``search.cross_max_seconds``); a
    finished window stays with its keeper for as long as a searcher's buffer holds frames
    (``buffer.seconds``). The staged decoder empties its buffer when a session opens and
    when it ends, so it cannot read an old session back; the keeper is what keeps the
    sender's id and window for its next session. Beside locked senders the searcher is
    the same (the staged search has no in-place probes to spare).
    """
    from .stages.config import StagedConfig
    from .stages.pipeline import StagedDecoder

    cfg = config if config is not None else StagedConfig()
    return SenderCoordinator(lambda: StagedDecoder(cfg), max_senders,
                             replay_s=cfg.search.cross_max_seconds,
                             handover_s=cfg.buffer.seconds)


class _Done:
    """A retired instance: its trace kept, nothing else (its frames are let go)."""

    def __init__(self, dec: Any) -> None:
        self.locked = False

    def trace(self) -> list[dict]:
        return []
