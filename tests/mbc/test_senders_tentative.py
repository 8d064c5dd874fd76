"""The coordinator with decoders whose sessions stay tentative for a while (the staged
decoder holds its opening Toggle until the lead-in shows, but tells its window and its held
opening at once: ``window_box``, ``held_open``). Scripted decoders, no video: each finds the
first scripted cross it saw whole (from its start) outside the boxes it is told to exclude."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from vbc_mbc.senders import SenderCoordinator

from vbc_core.lvu import Symbol, Toggle


@dataclass(frozen=True)
class Cross:
    t_start: float  # the cross's first stroke
    t: float  # its last stroke: the session (tentative) opens
    confirm: float  # its lead-in shows: the opening Toggle is reported
    end: float  # its closing cross
    centre: tuple[float, float]
    d: float

    @property
    def box(self) -> tuple[int, int, int, int]:
        x, y = self.centre
        r = int(4 * self.d)
        return (int(x) - r, int(y) - r, int(x) + r, int(y) + r)


class Scripted:
    """A decoder that finds the scripted crosses."""

    def __init__(self, crosses: list[Cross], tells: bool = True) -> None:
        self.crosses, self.tells = crosses, tells
        self.first_t: float | None = None
        self.cross: Cross | None = None
        self.reported = False

    @property
    def locked(self) -> bool:
        return self.cross is not None

    @property
    def window_box(self):
        return self.cross.box if self.tells and self.cross else None

    @property
    def held_open(self):
        if not self.tells or self.cross is None or self.reported:
            return None
        return self._open()

    def _open(self) -> Toggle:
        c = self.cross
        assert c is not None
        return Toggle(t=c.t, frame=0, info={"opens": True, "window_px": c.box,
                                            "roi_centre_px": c.centre,
                                            "roi_radius_px": 3.0 * c.d, "d_px": c.d})

    def process(self, frame, t, index, invalid=None, exclude=()):
        if self.first_t is None:
            self.first_t = t
        out = []
        if self.cross is None:
            for c in self.crosses:
                inside = any(b[0] <= c.centre[0] <= b[2] and b[1] <= c.centre[1] <= b[3]
                             for b in exclude)
                # proposed when its last stroke is seen (live or in a replay)
                if c.t <= t < c.t + 0.2 and self.first_t <= c.t_start and not inside:
                    self.cross = c
                    break
        c = self.cross
        if c is not None and not self.reported and t >= c.confirm:
            self.reported = True
            out += [self._open(), Symbol(lvu=1, raw=1.0, confidence=1.0, t_start=t,
                                         t_end=t)]
        if c is not None and t >= c.end:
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
