"""The coordinator with decoders whose sessions stay tentative for a while (the staged
decoder holds its opening Toggle until the lead-in shows, but tells its window and its held
opening at once: ``window_box``, ``held_open``). Scripted decoders, no video: each finds the
first scripted cross it saw whole (from its start) outside the boxes it is told to exclude; a
*trial* cross is pending for a while (the decoder locked, its window told, no session yet),
and meanwhile the instance goes on searching, queueing the next cross it sees, which it tries
when the trial is refused (the staged decoder's pending mode)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from vbc_mbc.senders import SenderCoordinator

from vbc_core.lvu import SignalLost, Symbol, Toggle


@dataclass(frozen=True)
class Cross:
    t_start: float  # the cross's first stroke
    t: float  # its last stroke: the session (tentative) opens
    confirm: float  # its lead-in shows: the opening Toggle is reported
    end: float  # its closing cross
    centre: tuple[float, float]
    d: float
    #: > 0: a trial, pending this long and then refused (no session).
    trial: float = 0.0
    #: Found this long after its last stroke (the staged decoder finds a cross late when a
    #: trial on another was pending meanwhile): the opening Toggle's time is then, and its
    #: ``info["cross_end_t"]`` tells ``t``.
    late: float = 0.0

    @property
    def box(self) -> tuple[int, int, int, int]:
        x, y = self.centre
        r = int(max(7 * self.d, 30))  # about the staged window's, and its least size
        return (int(x) - r, int(y) - r, int(x) + r, int(y) + r)


def inside(c: Cross, boxes) -> bool:
    return any(b[0] <= c.centre[0] <= b[2] and b[1] <= c.centre[1] <= b[3] for b in boxes)


class Scripted:
    """A decoder that finds the scripted crosses (see the module doc)."""

    def __init__(self, crosses: list[Cross], tells: bool = True) -> None:
        self.crosses, self.tells = crosses, tells
        self.first_t: float | None = None
        self.cross: Cross | None = None
        self.since = 0.0
        self.queued: Cross | None = None
        self.reported = False

    @property
    def locked(self) -> bool:
        return self.cross is not None

    @property
    def window_box(self):
        return self.cross.box if self.tells and self.cross else None

    @property
    def held_open(self):
        if not self.tells or self.cross is None or self.cross.trial or self.reported:
            return None
        return self._open()

    def _open(self) -> Toggle:
        c = self.cross
        assert c is not None
        return Toggle(t=c.t + c.late, frame=0, info={
            "opens": True, "window_px": c.box, "roi_centre_px": c.centre,
            "roi_radius_px": 3.0 * c.d, "d_px": c.d, "cross_end_t": c.t})

    def _seen(self, t: float, exclude) -> Cross | None:
        for c in self.crosses:
            # proposed when its last stroke is seen (live or in a replay)
            found = c.t + c.late
            if (found <= t < found + 0.2 and self.first_t <= c.t_start
                    and not inside(c, exclude)
                    and c is not self.cross):
                return c
        return None

    def process(self, frame, t, index, invalid=None, exclude=()):
        if self.first_t is None:
            self.first_t = t
        out = []
        if self.cross is None:
            self.cross, self.since = self._seen(t, exclude), t
        elif self.cross.trial:  # pending: the search goes on
            self.queued = self.queued or self._seen(t, exclude)
            if t - self.since > self.cross.trial:  # refused: the queued cross is tried
                self.cross, self.since, self.queued = self.queued, t, None
        c = self.cross
        if c is not None and not c.trial and not self.reported and t >= c.confirm:
            self.reported = True
            out += [self._open(), Symbol(lvu=1, raw=1.0, confidence=1.0, t_start=t,
                                         t_end=t)]
        if c is not None and not c.trial and t >= c.end:
            out.append(Toggle(t=t, frame=index, info={"closes": True}))
            self.cross, self.reported = None, False
        return out

    def finish(self):
        return []

    def trace(self):
        return []


TOOL = Cross(1.0, 4.2, 5.1, 14.0, (340.0, 220.0), 18.0)
# the tool's arm: its elbow and forearm draw crosses in step, smaller; they stay tentative
ELBOW = Cross(1.0, 4.2, 15.7, 16.0, (530.0, 240.0), 8.0)
FOREARM = Cross(1.0, 4.2, 15.7, 16.0, (500.0, 170.0), 10.0)
OTHER = Cross(2.1, 5.3, 6.2, 15.0, (90.0, 230.0), 3.7)  # a second sender, 4.8 m away


def run(crosses: list[Cross], tells: bool = True, seconds: float = 17.0) -> list:
    coord = SenderCoordinator(lambda: Scripted(crosses, tells), max_senders=4, replay_s=11.0)
    frame = np.zeros((48, 64), np.uint8)
    events = []
    for i, t in enumerate(np.arange(0.0, seconds, 1 / 30)):
        events += coord.process(frame, float(t), i)
    return events + coord.finish()


def opened(events) -> dict[str, tuple[float, float]]:
    return {e.sender: tuple(e.info["roi_centre_px"]) for e in events
            if isinstance(e, Toggle) and e.info.get("opens")}


def test_a_second_sender_is_found_while_the_arm_s_crosses_are_tentative():
    got = opened(run([TOOL, ELBOW, FOREARM, OTHER]))
    assert sorted(got.values()) == sorted([TOOL.centre, OTHER.centre])


def test_the_arm_s_crosses_in_step_are_dropped_before_they_are_reported():
    events = run([TOOL, ELBOW, FOREARM])
    assert list(opened(events).values()) == [TOOL.centre]
    assert {e.sender for e in events if isinstance(e, Symbol)} == {"s1"}


def test_a_decoder_that_tells_no_window_still_holds_the_search_for_its_session():
    # without window_box the tentative session's own cross would be found again: the
    # search waits (the legacy decoder's contract), and the second sender's cross, seen
    # whole only by a searcher started before it, is then missed
    got = opened(run([TOOL, ELBOW, FOREARM, OTHER], tells=False))
    assert TOOL.centre in got.values()
    assert OTHER.centre not in got.values()


# -- whose session is it: a message only for a sender's own window (the mechanisms of the
# unmatched messages found on the dev two-sender scenes, docs/senders.md)


def openings(events) -> list[tuple[str, tuple[float, float]]]:
    return [(e.sender, tuple(e.info["roi_centre_px"])) for e in events
            if isinstance(e, Toggle) and e.info.get("opens")]


def closed(events) -> list[str]:
    return [e.sender for e in events if isinstance(e, Toggle) and e.info.get("closes")]


# A sender at 3 m (d 5.7 px) and a second one at 2.6 m joining 2.5 s later.
AT3M = Cross(1.0, 4.2, 5.0, 14.0, (373.0, 269.0), 5.7)
BESIDE = Cross(3.5, 6.7, 7.5, 19.0, (591.0, 290.0), 7.1)


def test_a_slot_whose_trial_is_pending_does_not_read_another_sender_s_window_again():
    # The first sender's elbow draws a smaller cross in step with its tool's: a second
    # instance tries it (pending 2 s, then refused) and meanwhile sees the first sender's
    # cross once more (an in-place probe's look at the frames). Before, the pending slot
    # searched with nothing excluded and opened that cross again: the first sender read
    # twice, the second time under a new id.
    elbow = Cross(1.0, 4.25, 0.0, 0.0, (435.0, 264.0), 2.7, trial=2.0)
    again = Cross(2.0, 5.6, 6.0, 14.5, (374.0, 270.0), 6.1)
    events = run([AT3M, elbow, again, BESIDE], seconds=20.0)
    assert sorted(c for _, c in openings(events)) == sorted([AT3M.centre, BESIDE.centre])
    assert len({s for s, _ in openings(events)}) == 2
    assert sorted(closed(events)) == ["s1", "s2"]


def test_a_session_whose_window_overlaps_another_sender_s_is_dropped_unreported():
    # The elbow's cross outside the tool's window (its centre 67 px from the tool's, outside
    # the window grown by a quarter) but its window overlapping it, found 1.5 s after the
    # tool's cross (its own ended with the tool's): that sender's arm (before: read as a
    # third sender, s2).
    elbow = Cross(1.0, 4.2, 5.8, 17.3, (440.0, 266.0), 3.2, late=1.5)
    events = run([AT3M, elbow, BESIDE], seconds=20.0)
    assert [c for _, c in openings(events)] == [AT3M.centre, BESIDE.centre]
    assert {e.sender for e in events} == {"s1", "s2"}
    assert not [e for e in events if isinstance(e, SignalLost)]


def test_a_second_sender_behind_the_first_one_s_arm_is_read_though_the_windows_overlap():
    # A 3 m sender and a second one at 4.5 m standing behind its forearm, 75 px from its
    # window's centre (the windows overlap), drawing its cross 2 s later. Before, one window
    # held one session, whenever its cross was drawn: the second sender was dropped as the
    # first's arm (designed dev scene x:k10).
    behind = Cross(3.2, 6.4, 7.3, 18.0, (445.0, 290.0), 4.1)
    events = run([AT3M, behind], seconds=20.0)
    assert sorted(c for _, c in openings(events)) == sorted([AT3M.centre, behind.centre])
    assert sorted(closed(events)) == ["s1", "s2"]
    assert not [e for e in events if isinstance(e, SignalLost)]


# A sender at 1.28 m whose forearm (d 8 px, 147 px beside the tool) draws its cross in step.
NEAR = Cross(0.9, 4.2, 5.5, 16.0, (186.0, 252.0), 14.3)
# a first sender at 5 m: its cross ended 0.1 s after the near one's (dev scene 20000:k2)
FAR = Cross(1.0, 4.3, 5.1, 16.5, (385.0, 287.0), 2.7)


def test_the_tool_s_larger_cross_found_after_its_forearm_s_takes_the_window():
    # The forearm's cross is found first (its instance's list has it before the tool's);
    # the tool's, larger and in step, a moment later by the next searcher. Before, the
    # forearm's session stood and read the message 0.33 m off the sender's window; the
    # tool's was refused.
    forearm = Cross(0.9, 4.2, 6.0, 16.0, (39.0, 255.0), 8.0)
    events = run([forearm, FAR, NEAR], seconds=18.0)
    assert sorted(c for _, c in openings(events)) == sorted([NEAR.centre, FAR.centre])
    assert not [e for e in events if isinstance(e, SignalLost)]
    assert sorted(closed(events)) == ["s1", "s2"]


def test_an_arm_s_session_reported_before_the_tool_s_cross_is_found_ends_lost():
    # The forearm's session is reported (its lead-in seen) before the tool's cross, 0.3 s
    # later, is found: it is ended with a SignalLost (no message from it), the tool's read.
    forearm = Cross(0.9, 4.2, 4.3, 16.0, (39.0, 255.0), 8.0)
    near = Cross(0.9, 4.5, 5.5, 16.0, (186.0, 252.0), 14.3)
    events = run([forearm, FAR, near], seconds=18.0)
    (arm_id,) = [s for s, c in openings(events) if c == forearm.centre]
    lost = [e for e in events if isinstance(e, SignalLost)]
    assert [e.sender for e in lost] == [arm_id] and "another sender" in lost[0].reason
    assert arm_id not in closed(events)
    assert sorted(c for s, c in openings(events) if s != arm_id) == sorted(
        [near.centre, FAR.centre])
    assert len(closed(events)) == 2


def test_an_arm_s_cross_found_late_is_still_the_sender_s_in_step():
    # A 1 m sender's arm (d 3.7 px, 16 d from the tool) draws its cross in step with the
    # tool's, stroke for stroke; it is found 1.1 s after its last stroke (a trial on another
    # part of the arm was pending meanwhile) and reads the sender's own message. Before, the
    # coordinator compared the times the crosses were found: not in step, and the arm's
    # session was reported as a third sender (the one wrong message on the dev scenes).
    tool = Cross(1.0, 4.2, 5.1, 14.0, (340.0, 220.0), 17.8)
    arm = Cross(1.0, 4.2, 5.4, 14.0, (600.0, 345.0), 3.7, late=1.1)
    events = run([tool, arm, OTHER])
    assert sorted(c for _, c in openings(events)) == sorted([tool.centre, OTHER.centre])
    assert {e.sender for e in events if isinstance(e, Symbol)} == {"s1", "s2"}
    assert not [e for e in events if isinstance(e, SignalLost)]


def test_a_cross_beside_a_pending_trial_waits_for_the_trial_to_resolve():
    # A 3 m sender's elbow: its cross is tried first (pending, then refused), and found
    # again whole 1.5 s late, in step with the tool's; the tool's larger cross, found by the
    # next searcher while the elbow's trial was pending, overlaps the trial's window. Before,
    # the tool's session was dropped as the trial's (whose nothing was known yet) and the
    # elbow's read in its place (the dev scene 30000:k1).
    trial = Cross(1.0, 4.2, 0.0, 0.0, (435.0, 264.0), 2.7, trial=2.0)
    elbow = Cross(1.0, 4.2, 6.5, 14.0, (440.0, 265.0), 3.0, late=1.5)
    events = run([trial, AT3M, elbow, BESIDE], seconds=20.0)
    assert sorted(c for _, c in openings(events)) == sorted([AT3M.centre, BESIDE.centre])
    assert not [e for e in events if isinstance(e, SignalLost)]
    assert sorted(closed(events)) == ["s1", "s2"]


def test_an_arm_s_cross_found_first_outside_the_tool_s_window_is_dropped_for_the_tool_s():
    # A 1 m sender's elbow (d 6.9 px, 217 px beside the tool, its window not overlapping the
    # tool's) draws its cross in step and is found one frame before the tool's larger one.
    # Before, the elbow's session stood (only an overlapping one gave way) and read the
    # tool's message as a third sender: a wrong message (dev scene x:k2).
    elbow = Cross(1.0, 4.2, 5.0, 14.0, (560.0, 240.0), 6.9)
    tool = Cross(1.0, 4.23, 5.1, 14.0, (343.0, 201.0), 17.5)
    events = run([elbow, tool, OTHER])
    assert sorted(c for _, c in openings(events)) == sorted([tool.centre, OTHER.centre])
    assert {e.sender for e in events if isinstance(e, Symbol)} == {"s1", "s2"}
    assert not [e for e in events if isinstance(e, SignalLost)]
