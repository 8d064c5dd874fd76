"""The link layer's two-way loop on real actuators and cameras: the I/O edge around the pure
state machines of ``vbc_core.link`` (docs/link.md, "what runs where").

* Receiver side (``vbc decode --key K --answer-actuator NAME``): :class:`AnsweringReceiver`
  wraps a :class:`~vbc_core.link.LinkReceiver`, persists each ``StateChanged`` the moment it
  comes (before the messages are given out) and hands each ``Answer`` to an
  :class:`AnswerPump`, which shows it on the actuator: in order, on a worker thread for a live
  camera (decoding goes on meanwhile), or before the next frame is decoded for a file (the
  recording stands still while the receiver answers). A failing actuator is reported once and
  answers stop; decoding and the messages already decoded are not affected.
* Sender side (``vbc send --key K --await-answer SOURCE``): :func:`send_until_answered`
  sends through an :class:`Actuation`, watches SOURCE with :class:`AnswerWatch` and feeds what
  it reads to a :class:`~vbc_core.link.LinkSender` until it concludes (delivered / not
  delivered).

No protocol logic lives here: which answer is right, when to retransmit and when to give up
are the state machines' decisions.
"""

from __future__ import annotations

import logging
import queue
import threading
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from .link import (
    Answer,
    Delivered,
    Ignored,
    LinkReceiver,
    LinkSender,
    NotDelivered,
    SessionCollector,
    StateChanged,
    Transmit,
)
from .plugins import PluginManager
from .sources import open_frames

log = logging.getLogger(__name__)

#: Report callback: one JSON-able dict per thing that happened (the CLI prints it).
Report = Callable[[dict[str, Any]], None]


class Actuation:
    """An actuator opened by name through the plugin manager (the specs ``vbc send`` uses):
    ``send(lvus)`` encodes the symbols with the actuator's modality and sends them."""

    def __init__(self, pm: PluginManager, name: str, options: dict[str, Any],
                 timing: dict[str, Any] | None = None):
        self.name = name
        spec = pm.actuator(name)
        self.modality = spec.modality
        self._encoder = pm.modality(spec.modality).encoder
        #: the encoder's parameters (LED pulse lengths, motion timings); default its defaults
        self.timing = dict(timing or {})
        if self.timing and self._encoder is not None:
            self._encoder([1], **self.timing)  # bad parameters: refused before anything runs
        self.actuator = spec.factory(**options)

    def send(self, lvus: Sequence[int], meta: dict[str, Any] | None = None,
             **extra: Any) -> Any:
        encoded = (self._encoder(list(lvus), **self.timing) if self._encoder
                   else list(lvus))
        return self.actuator.send(encoded, meta=dict(meta or {}), **extra)

    def close(self) -> None:
        close = getattr(self.actuator, "close", None)
        if callable(close):
            close()


def result_json(result: Any) -> dict[str, Any]:
    """An actuator's result as a dict (``to_json`` may give a dict or a JSON string)."""
    import json

    data = result.to_json() if result is not None and hasattr(result, "to_json") else {}
    if isinstance(data, str):
        data = json.loads(data)
    return data if isinstance(data, dict) else {}


class AnswerPump:
    """Shows the receiver's answers on an actuator, in the order they were decided.

    ``threaded``: a worker thread sends them (a live camera keeps being decoded meanwhile);
    otherwise :meth:`flush` sends what is pending (the CLI calls it before the next frame's
    events, so a file's answers come after each session, in order). The first failure is
    reported once (``on_failure``, one line) and every later answer is dropped, counted in
    :attr:`dropped`: a vanished port does not come back by itself, and decoding must go on.
    ``out_pattern`` (the ``sim`` actuator's video) is filled with ``n``, ``counter``, ``kind``.
    """

    def __init__(self, actuation: Actuation, *, threaded: bool, report: Report,
                 on_failure: Callable[[str], None], out_pattern: str | None = None):
        self.actuation = actuation
        self.report = report
        self.on_failure = on_failure
        self.out_pattern = out_pattern
        self.sent = 0
        self.dropped = 0
        self.failure: str | None = None
        self._pending: list[Answer] = []
        self._lock = threading.Lock()
        self._queue: queue.Queue[Answer | None] | None = None
        self._worker: threading.Thread | None = None
        if threaded:
            self._queue = queue.Queue()
            self._worker = threading.Thread(target=self._run, name="vbc-answer", daemon=True)
            self._worker.start()

    def submit(self, answer: Answer) -> None:
        if self._queue is not None:
            self._queue.put(answer)
        else:
            self._pending.append(answer)

    def flush(self) -> None:
        pending, self._pending = self._pending, []
        for answer in pending:
            self._show(answer)

    def close(self, wait: bool = True) -> None:
        """Send what is pending (``wait``) and close the actuator."""
        if self._queue is not None and self._worker is not None:
            self._queue.put(None)
            if wait:
                self._worker.join()
        elif wait:
            self.flush()
        if wait or self._worker is None:
            self.actuation.close()

    def _run(self) -> None:
        assert self._queue is not None
        while (answer := self._queue.get()) is not None:
            self._show(answer)

    def _show(self, answer: Answer) -> None:
        with self._lock:
            if self.failure is not None:
                self.dropped += 1
                return
            n = self.sent + 1
            extra = {}
            if self.out_pattern:
                extra["out"] = self.out_pattern.format(n=n, counter=answer.counter,
                                                       kind=answer.kind)
            meta = {"text": f"link {answer.kind} for counter {answer.counter}",
                    "lvu": list(answer.lvus)}
            try:
                result = self.actuation.send(answer.lvus, meta, **extra)
            except KeyboardInterrupt:
                raise
            except Exception as exc:  # an edge: whatever the actuator raises is one line
                self.failure = f"{type(exc).__name__}: {exc}" if not str(exc) else str(exc)
                self.on_failure(f"the answer actuator {self.actuation.name} failed on the "
                                f"{answer.kind.upper()} for counter {answer.counter}: "
                                f"{self.failure}; later answers are not sent, decoding goes on")
                self.report({"event": "answer_failed", "kind": answer.kind,
                             "counter": answer.counter, "actuator": self.actuation.name,
                             "reason": self.failure})
                return
            self.sent = n
            data = result_json(result)
            self.report({"event": "answer_sent", "kind": answer.kind,
                         "counter": answer.counter, "actuator": self.actuation.name,
                         "t": round(answer.t, 4), "channel": answer.channel,
                         "lvu": list(answer.lvus),
                         **{k: v for k, v in data.items() if k not in ("lvu", "text")}})


class AnswerAfterWrite:
    """An event writer whose ``Answer`` lines are followed at once by the answer being shown
    (``pump.flush``): a file's answer comes right after its session's events, in order."""

    def __init__(self, writer: Any, pump: AnswerPump):
        self.writer = writer
        self.pump = pump

    def write(self, ev: Any) -> None:
        self.writer.write(ev)
        if isinstance(ev, Answer):
            self.pump.flush()


class AnsweringReceiver:
    """A :class:`LinkReceiver` with its edge duties: ``StateChanged`` persisted as it comes
    (``persist``, before the messages behind it are given out: a crash after acting must not
    reopen a replay) and answers handed to ``pump`` (None: answers are only reported)."""

    def __init__(self, receiver: LinkReceiver, persist: Callable[[StateChanged], None],
                 pump: AnswerPump | None = None):
        self.receiver = receiver
        self.persist = persist
        self.pump = pump

    @property
    def state(self) -> Any:
        return self.receiver.state

    @property
    def slot(self) -> str:
        return self.receiver.slot

    @property
    def channel(self) -> str:
        """The receiver's channel: the stream's holes (Gaps) are given to it on this one."""
        return self.receiver.channel

    def feed(self, ev: Any) -> list:
        if self.pump is not None:
            self.pump.flush()  # a file's answers: after their session, before what follows
        return self._edge(self.receiver.feed(ev))

    def close(self, t: float = 0.0, frame: int | None = None) -> list:
        if self.pump is not None:
            self.pump.flush()
        return self._edge(self.receiver.close(t, frame))

    def _edge(self, events: list) -> list:
        for e in events:
            if isinstance(e, StateChanged):
                self.persist(e)
            elif isinstance(e, Answer) and self.pump is not None:
                self.pump.submit(e)
        return events


class AnswerWatch:
    """What the sender's camera reads back: SOURCE decoded with the answer modality, one
    stream across all attempts (a camera stays open; a file is read on where the last wait
    stopped, and once it has ended every wait times out at once).

    :meth:`next_session` returns the symbols of the next whole session (TC ... TC) seen
    within ``timeout_s`` of the wait's start (:meth:`begin_wait`), measured on the frames'
    own timestamps, or None when the wait ran out."""

    def __init__(self, pm: PluginManager, source: str | int, modality: str,
                 config: dict[str, Any]):
        spec = pm.modality(modality)
        if spec.decoder is None:
            raise ValueError(f"the {modality} modality has no decoder")
        self.source = source
        self._opened = open_frames(source, pm)
        self._src = self._opened.__enter__()
        try:
            self._decoder = spec.decoder(fps=self._src.fps, width=self._src.width,
                                         height=self._src.height, **config)
        except BaseException:
            self.close()
            raise
        self._frames: Iterator[tuple[int, float, Any]] = iter(self._src)
        self._collectors: dict[str, SessionCollector] = {}
        self._ready: list[list[int]] = []
        self._t0: float | None = None
        self.ended = False
        self.t = 0.0

    def begin_wait(self) -> None:
        self._t0 = None

    def next_session(self, timeout_s: float) -> list[int] | None:
        while not self._ready:
            if self.ended:
                return None
            try:
                index, t, frame = next(self._frames)
            except StopIteration:
                self._take(self._decoder.finish())
                self.ended = True
                continue
            self.t = t
            if self._t0 is None:
                self._t0 = t
            self._take(self._decoder.process(frame, t, index))
            if not self._ready and t - self._t0 > timeout_s:
                return None
        return self._ready.pop(0)

    def _take(self, events: list) -> None:
        for ev in events:
            col = self._collectors.setdefault(getattr(ev, "channel", "") or "", SessionCollector())
            self._ready.extend(col.feed(ev))

    def close(self) -> None:
        self._opened.__exit__(None, None, None)


def send_until_answered(sender: LinkSender, lvus: Sequence[int],
                        send: Callable[[Transmit], Any], watch: AnswerWatch,
                        timeout_s: float, report: Report) -> Delivered | NotDelivered:
    """Stop-and-wait through real I/O: ``send`` each :class:`Transmit` the sender machine
    gives, then feed it what ``watch`` reads (or a timeout) until it says delivered or not.
    An answer the machine ignores (another counter, a bad tag) does not end the wait."""
    tx: Transmit = sender.send(lvus)
    while True:
        report({"event": "transmit", "counter": tx.counter, "attempt": tx.attempt,
                "symbols": len(tx.lvus)})
        report({"event": "sent", "counter": tx.counter, "attempt": tx.attempt,
                **result_json(send(tx))})
        watch.begin_wait()
        outcome: list = []
        while not outcome:
            got = watch.next_session(timeout_s)
            if got is None:
                report({"event": "timeout", "counter": tx.counter, "attempt": tx.attempt,
                        "waited_s": timeout_s, "source_ended": watch.ended})
                events = sender.timeout()
            else:
                events = sender.answer(got)
            ignored = [e for e in events if isinstance(e, Ignored)]
            for e in ignored:
                report({"event": "ignored", "counter": tx.counter, "lvu": got,
                        "reason": e.reason})
            if got is not None and not ignored:  # an answer the machine verified
                kind = "ack" if any(isinstance(e, Delivered) for e in events) else "nack"
                report({"event": "answer", "kind": kind, "counter": tx.counter})
            outcome = [e for e in events if not isinstance(e, Ignored)]
        last = outcome[-1]
        if isinstance(last, Transmit):
            tx = last
            continue
        return last
