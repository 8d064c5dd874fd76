"""A session released before its lead-out, long before its closing cross,
and the sender goes on (a hole in the video in the middle of the symbols).

encode -> simulate -> drop frames -> StagedDecoder.process/finish -> the grammar parser.
"""

from __future__ import annotations

import numpy as np
import pytest
from vbc_mbc.encoder import Trajectory, encode
from vbc_mbc.stages.pipeline import StagedDecoder
from vbc_sim.render import Scene

from vbc_core.grammar import encode_session, lvus_of, parse_session
from vbc_core.grammar.parser import read_messages
from vbc_core.lvu import SignalLost, Toggle

TEXT = "Manipulation -> Handling -> Tool -> Nearest"
#: How much of the second copy is drawn: its opening cross (s of its path).
SECOND = 3.6


@pytest.mark.xfail(strict=True, reason=(
        "session 34, open: the staged decoder opens 1 session here, not the 2 "
        "the legacy decoder did (the next session after the hole is not read)"))
def test_the_closing_cross_of_a_released_session_opens_no_session(default_grammar) -> None:
    """Two seconds of video lost after the message's first symbol: the decoder reports the
    sender lost. The sender goes on with the rest of the message and its closing cross;
    then it begins the next copy. That closing cross once opened a new session, which read
    the next opening cross's seven strokes as 1-LVU symbols: ``Atomic -> Halt``, a message
    never sent. Now it closes the released session: nothing opens until the next opening
    cross, and no message is read (the first copy lost symbols, the second is cut short)."""
    g = default_grammar
    one = encode(lvus_of(encode_session(g, parse_session(g, TEXT))))
    again = one.t < SECOND
    path = Trajectory(np.concatenate([one.t, one.t[-1] + 1 / 30 + one.t[again]]),
                      np.concatenate([one.xy, one.xy[again]]))
    truth = Scene(one, distance=2.0, seed=1, background="plain").ground_truth()
    hole = range(truth.shifts[0]["frame_end"] + 3, truth.shifts[0]["frame_end"] + 63)
    closing = truth.toggles[1]  # the first copy's closing cross
    dec = StagedDecoder()
    events: list = []
    for index, t, frame in Scene(path, distance=2.0, seed=1, background="plain").frames():
        if index not in hole:
            events.extend(dec.process(frame, t, index))
    events.extend(dec.finish())

    opens = [e.frame for e in events if isinstance(e, Toggle) and e.info.get("opens")]
    lost = [e.frame for e in events if isinstance(e, SignalLost)]
    assert len(opens) == 2 and opens[0] < truth.shifts[0]["frame_start"]
    assert opens[0] < lost[0] <= hole[-1] + 2  # released at the hole
    # the second session opens on the next copy's opening cross, ~3 s after the closing one
    assert opens[1] > closing["frame_end"] + 60
    assert [m.text for m in read_messages(g, events, channel="mbc")] == []
