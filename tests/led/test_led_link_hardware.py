"""Opt-in: the link answer on a real LED board, read back by a real camera watching it.

Skipped unless ``VBC_LED_PORT`` names a flashed board's serial port and ``VBC_ANSWER_SOURCE``
a frame source that sees its LED (``camera:0``). What only hardware shows: the receiver's ACK,
shown by the board at the default LED timings, is read by the LBC decoder from a real camera
and the sender's state machine takes it as delivered (its tag verifies).
"""

from __future__ import annotations

import os
import threading

import pytest

from vbc_core.grammar import encode_session, lvus_of, parse_session
from vbc_core.link import ACK, Answer, Delivered, LinkKey, LinkSender, answer_frame
from vbc_core.link_loop import Actuation, AnswerPump, AnswerWatch
from vbc_core.plugins import get_plugin_manager

PORT = os.environ.get("VBC_LED_PORT")
SOURCE = os.environ.get("VBC_ANSWER_SOURCE")
pytestmark = [pytest.mark.hardware,
              pytest.mark.skipif(not (PORT and SOURCE),
                                 reason="set VBC_LED_PORT and VBC_ANSWER_SOURCE (camera:N)")]


def test_a_camera_reads_the_boards_ack(default_grammar):
    g = default_grammar
    key = LinkKey(bytes(range(32)), "arm1")
    sender = LinkSender(g, key)
    sender.send(lvus_of(encode_session(g, parse_session(g, "Atomic -> Halt"))))
    pm = get_plugin_manager()
    watch = AnswerWatch(pm, SOURCE, "lbc", {})
    rows: list = []
    pump = AnswerPump(Actuation(pm, "led", {"port": PORT}), threaded=True,
                      report=rows.append, on_failure=rows.append)
    try:
        # the camera is read on this thread while the board shows the ACK on the pump's
        start = threading.Timer(1.0, pump.submit,
                                [Answer(ACK, 1, tuple(answer_frame(g, key, 1, ACK)), 0.0)])
        start.start()
        watch.begin_wait()
        seen = watch.next_session(timeout_s=30.0)
    finally:
        pump.close()
        watch.close()
    assert rows and rows[0]["event"] == "answer_sent", rows
    assert seen is not None, "the camera read no whole session"
    assert sender.answer(seen) == [Delivered(1, 1)]
