"""The contracts between the core and its plugins.

A plugin contributes *specs* (small frozen dataclasses naming a factory) through the hooks in
``vbc_core.hookspecs``. The core never imports a backend directly: it asks the plugin manager.
Factories receive keyword arguments only, so plugins can grow options without breaking callers.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

from .lvu import LVUEvent


@runtime_checkable
class Decoder(Protocol):
    """Turns frames into LVU events. Stateful; one instance per stream.

    ``process`` is called once per frame in time order and returns the events that frame
    completed (usually none). ``finish`` flushes at the end of the stream.
    """

    channel: str

    def process(self, frame: Any, t: float, index: int) -> list[LVUEvent]: ...

    def finish(self) -> list[LVUEvent]: ...


@runtime_checkable
class FrameSource(Protocol):
    """Frames with timestamps: ``for index, t, frame in source``. A context manager."""

    fps: float
    width: int
    height: int
    frame_count: int | None

    def __iter__(self) -> Iterator[tuple[int, float, Any]]: ...

    def __enter__(self) -> FrameSource: ...

    def __exit__(self, *exc: object) -> None: ...


@dataclass(frozen=True)
class ModalitySpec:
    """A way of speaking LVUs (motion, light, ...).

    ``encoder(lvus, **options)`` returns the modality's output for one session (a trajectory,
    an LED schedule, ...); ``decoder(**options)`` returns a :class:`Decoder`.
    """

    name: str
    description: str
    encoder: Callable[..., Any] | None = None
    decoder: Callable[..., Decoder] | None = None
    #: Decoder parameters a ``--config`` TOML may set, with their defaults.
    decoder_defaults: dict[str, Any] = field(default_factory=dict)
    #: ``bench(quick=..., out=..., grammar=..., progress=...) -> dict``: the modality's benchmark.
    bench: Callable[..., dict] | None = None


@dataclass(frozen=True)
class ActuatorSpec:
    """Something that physically sends a session: ``factory(**options)`` -> actuator object."""

    name: str
    description: str
    modality: str
    factory: Callable[..., Any]


@dataclass(frozen=True)
class FrameSourceSpec:
    """Opens frame sources for URLs with this scheme (``file``, ``camera``, ...)."""

    scheme: str
    description: str
    open: Callable[..., FrameSource]


@dataclass(frozen=True)
class SimulatorSpec:
    """Renders what a camera sees of a sender: ``render(session, out, **options)``."""

    name: str
    description: str
    modalities: Sequence[str]
    render: Callable[..., Any]


@dataclass(frozen=True)
class GrammarSpec:
    """A grammar file shipped by a plugin, addressable by ``name`` (``--grammar NAME``)."""

    name: str
    description: str
    path: str


@dataclass(frozen=True)
class TunableParameter:
    """One decoder parameter a tuner may vary, and over what.

    A range ``low``..``high`` (ints when both are ints and ``step`` is None or an int; sampled
    on a log scale with ``log``), or ``choices`` (bools, strings, numbers). ``name`` is a key
    of the modality's ``decoder_defaults``: the tuned value goes into a ``--config`` TOML.
    """

    name: str
    low: float | None = None
    high: float | None = None
    log: bool = False
    step: float | None = None
    choices: tuple[Any, ...] = ()

    def __post_init__(self) -> None:
        if self.choices:
            if self.low is not None or self.high is not None:
                raise ValueError(f"tunable {self.name}: give a range or choices, not both")
        elif self.low is None or self.high is None or not self.low < self.high:
            raise ValueError(f"tunable {self.name}: needs low < high (or choices)")
        elif self.log and self.low <= 0:
            raise ValueError(f"tunable {self.name}: a log range needs low > 0")

    @property
    def is_int(self) -> bool:
        return (not self.choices and isinstance(self.low, int) and isinstance(self.high, int)
                and not isinstance(self.low, bool) and (self.step is None
                                                        or float(self.step).is_integer()))

    def contains(self, value: Any) -> bool:
        """Whether ``value`` (e.g. the default) lies in this parameter's space."""
        if self.choices:
            return value in self.choices
        return isinstance(value, (int, float)) and self.low <= value <= self.high


@dataclass(frozen=True)
class TuningSpec:
    """What ``vbc tune`` may vary for a modality, and how one configuration is scored.

    ``name`` is the modality's name. ``evaluate(config=..., split=..., clips=..., grammar=...,
    cache=...)`` decodes ``clips`` clips of ``split`` (None: the modality's default number,
    0: all; the same ones in the same order on every call) with the decoder parameters
    ``config`` (a partial ``decoder_defaults`` mapping) and yields one :class:`ClipScore` per
    clip as it goes, so the tuner can stop a hopeless trial after any clip (it closes the
    generator).
    ``prepare(split=..., clips=..., grammar=..., cache=..., jobs=...)``, if given, is called
    once before the trials (e.g. to render the clips into ``cache`` with ``jobs`` processes).
    """

    name: str
    parameters: Sequence[TunableParameter]
    evaluate: Callable[..., Iterator[ClipScore]]
    prepare: Callable[..., None] | None = None
    description: str = ""


@dataclass(frozen=True)
class ClipScore:
    """One evaluated clip: were its messages read exactly (``ok``), how many messages were
    read that were never sent (``wrong``: what a receiving robot would act on wrongly), and
    how precisely (``precision``)."""

    label: str
    ok: bool
    wrong: int = 0
    #: How many clips this evaluation yields in all (the tuner's exact pruning bound).
    total: int = 0
    #: How precisely the clip was read, in [0, 1] (e.g. the readings' mean margin from the
    #: next count): the tuner's tie-break between configurations that read as many messages.
    precision: float = 0.0
