"""The LVU stream: what every modality's decoder emits and every encoder consumes.

A session on the wire is ``ToggleCommunications, symbol, symbol, ..., ToggleCommunications``.
Each symbol is a whole number (>= 1) of lexical vision units (LVU). Decoders emit these
events in time order; the grammar parser (``vbc_core.grammar.parser``) consumes them. The
events carry soft information (the raw measured value and a confidence) so that the parser
can try the likeliest correction and so that tools can report what was measured.

Every event names the ``channel`` it was read on and, when a decoder reads several senders
at once, the ``sender`` (a per-window id such as "s1"): a receiver runs one parser per
(channel, sender), so that two senders' sessions never mix.

Pure data: no I/O, no numpy, no OpenCV.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Toggle:
    """A ToggleCommunications signal: opens a session when idle, closes it when open."""

    t: float = 0.0
    frame: int | None = None
    channel: str = ""
    #: Modality-specific facts about the signal (ROI centre/radius in px, one LVU's magnitude...).
    info: dict = field(default_factory=dict, compare=False)
    #: Which of several senders in view it came from ("s1", "s2", ...; "" when the decoder
    #: does not tell senders apart). See ``vbc_mbc.senders``.
    sender: str = ""


@dataclass(frozen=True)
class Symbol:
    """One symbol of ``lvu`` lexical vision units, as measured by a decoder.

    ``raw`` is the measured value in LVU before rounding (e.g. rho / rho_unit), ``confidence``
    in [0, 1] says how sure the decoder is of ``lvu``. Encoders produce exact symbols
    (``raw == lvu``, ``confidence == 1``).
    """

    lvu: int
    raw: float | None = None
    confidence: float = 1.0
    t_start: float = 0.0
    t_end: float = 0.0
    frame_start: int | None = None
    frame_end: int | None = None
    channel: str = ""
    #: The sender it came from (see :class:`Toggle`).
    sender: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.lvu, int) or isinstance(self.lvu, bool) or self.lvu < 1:
            raise ValueError(f"a symbol is a whole number >= 1 of LVU, got {self.lvu!r}")
        if not (0.0 <= self.confidence <= 1.0) or math.isnan(self.confidence):
            raise ValueError(f"confidence must be in [0, 1], got {self.confidence!r}")
        if self.raw is None:
            object.__setattr__(self, "raw", float(self.lvu))

    def alternatives(self) -> list[int]:
        """LVU counts other than ``lvu`` ordered from likeliest to least likely (+-1 first).

        The measured ``raw`` value decides which neighbour is likelier.
        """
        raw = float(self.raw if self.raw is not None else self.lvu)
        up, down = self.lvu + 1, self.lvu - 1
        order = [up, down] if raw >= self.lvu else [down, up]
        return [k for k in order if k >= 1]

    def neighbour_likelihood(self, k: int) -> float:
        """A crude, monotone score of how plausible reading ``k`` instead of ``lvu`` is.

        1.0 for the measured count; for others it falls with the distance of ``k`` from ``raw``
        and with the decoder's confidence. Used only to rank corrections.
        """
        if k == self.lvu:
            return 1.0
        raw = float(self.raw if self.raw is not None else self.lvu)
        distance = abs(k - raw)
        return max(0.0, (1.0 - self.confidence)) * math.exp(-2.0 * max(0.0, distance - 0.5))


@dataclass(frozen=True)
class SignalLost:
    """The sender vanished (left the view, a camera dropped out) while a session was open."""

    reason: str
    t: float = 0.0
    frame: int | None = None
    channel: str = ""
    #: The sender it came from (see :class:`Toggle`).
    sender: str = ""


@dataclass(frozen=True)
class Gap:
    """Inside an open session, a stretch in which the sender moved but no symbol could be
    read from it (a passer-by hid or spoiled its motion): symbols may be missing there.

    The session goes on (the decoder still watches for the closing ToggleCommunications),
    but the symbols after a gap can no longer be aligned with the message they belong to,
    so a receiver must not read them as the start or the rest of a message: a run of
    1-LVU symbols after a lost one reads as a valid ``Atomic -> Halt``.
    """

    reason: str
    t_start: float = 0.0
    t_end: float = 0.0
    frame_start: int | None = None
    frame_end: int | None = None
    channel: str = ""
    #: The sender it came from (see :class:`Toggle`).
    sender: str = ""

    @property
    def t(self) -> float:
        return self.t_end

    @property
    def frame(self) -> int | None:
        return self.frame_end


LVUEvent = Toggle | Symbol | SignalLost | Gap


def session(lvus: list[int], channel: str = "") -> list[LVUEvent]:
    """The exact event stream of one session carrying ``lvus`` (what an ideal decoder emits)."""
    events: list[LVUEvent] = [Toggle(channel=channel)]
    events.extend(Symbol(k, channel=channel) for k in lvus)
    events.append(Toggle(channel=channel))
    return events
