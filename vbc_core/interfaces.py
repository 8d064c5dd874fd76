"""The contracts between the core and its plugins.

A plugin contributes *specs* (small frozen dataclasses naming a factory) through the hooks in
``vbc_core.hookspecs``. The core never imports a backend directly: it asks the plugin manager
(``tests/core/test_import_rules.py`` holds it to that). Factories receive keyword arguments
only, so plugins can grow options without breaking callers.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

from .lvu import LVUEvent


@runtime_checkable
class Decoder(Protocol):
    """Turns frames into LVU events. Stateful; one instance per stream.

    Every method here is called by the CLI or by another modality's decoder, so a decoder
    implements all of them (the CLI refuses a decoder that lacks one):

    * ``process`` is called once per frame in time order and returns the events that frame
      completed (usually none). ``invalid``, when given, is a mask (same height and width as
      the frame, non-zero = painted over by the caller) of pixels that show no true view of
      the scene; a decoder that cannot use it ignores it.
    * ``finish`` flushes at the end of the stream.
    * ``annotate(frame)`` returns the frame (a copy) with what the decoder sees drawn on it
      (``vbc decode --annotate``); a decoder with nothing to draw returns the frame.
    * ``trace()`` returns one JSON-ready row per symbol measured (``vbc decode --plot``);
      rows may carry ``frame_start``/``frame_end``, ``measured``, ``expected``; may be empty.
    """

    channel: str

    def process(self, frame: Any, t: float, index: int,
                invalid: Any | None = None) -> list[LVUEvent]: ...

    def finish(self) -> list[LVUEvent]: ...

    def annotate(self, frame: Any) -> Any: ...

    def trace(self) -> list[dict[str, Any]]: ...


@runtime_checkable
class FrameSource(Protocol):
    """Frames with timestamps: ``for index, t, frame in source``. A context manager."""

    fps: float
    width: int
    height: int
    frame_count: int | None
    #: Seconds since the Unix epoch of ``t == 0`` (a recording's first header stamp), 0.0
    #: when the source has no wall-clock time (a video file). Sinks use it to write stamps.
    time_origin: float

    def __iter__(self) -> Iterator[tuple[int, float, Any]]: ...

    def __enter__(self) -> FrameSource: ...

    def __exit__(self, *exc: object) -> None: ...


@runtime_checkable
class FrameSink(Protocol):
    """Where frames go (a video file, a bag): ``write(frame, t)`` in time order, then
    ``close()``. ``t`` is the frame's time in seconds on the sink's clock (see
    :class:`FrameSinkSpec`). A context manager."""

    def write(self, frame: Any, t: float) -> None: ...

    def close(self) -> None: ...

    def __enter__(self) -> FrameSink: ...

    def __exit__(self, *exc: object) -> None: ...


@runtime_checkable
class EventSink(Protocol):
    """Where decoded parse events go: ``write(event)`` per event in order, then ``close()``.
    A context manager."""

    def write(self, event: Any) -> None: ...

    def close(self) -> None: ...

    def __enter__(self) -> EventSink: ...

    def __exit__(self, *exc: object) -> None: ...


@dataclass(frozen=True)
class CliOption:
    """A command-line option a modality adds to some ``vbc`` commands.

    The core adds ``flag`` to each command in ``commands`` once (several modalities may declare
    the same flag) and hands the value to the modality that declared it; given with another
    modality it is refused. ``kind`` says what the value is and where it goes:

    * ``"session"`` (``simulate``): a session in message notation, encoded with ``--grammar``;
      its LVUs go to the simulator as the keyword ``dest``, and the ground
      truth's ``meta`` records it under ``dest`` as ``{"text": ..., "lvu": [...]}``; with
      ``action="append"`` (a repeatable flag) a list of each.
    * ``"output"`` (``encode``): a file the encoder's output is written to
      (``write_csv(path)``); giving it selects the declaring modality when ``--modality`` is
      not given.
    * ``"value"``: the value (converted by ``type``; ``action="store_true"`` for a switch)
      passed to the simulator as ``dest`` (``simulate``).
    * ``"decoder"`` (``decode``, ``bench``): the value passed to the modality's decoder
      factory as the keyword ``dest`` (``decode``), or to its benchmark's ``run`` (``bench``;
      a benchmark that does not take ``dest`` refuses it); ``choices`` limits the values.
    """

    flag: str
    help: str
    commands: tuple[str, ...]
    dest: str
    kind: str = "value"
    metavar: str | None = None
    #: argparse ``type`` of a value (``float``, ``int``; None: the text as given).
    type: Callable[[str], Any] | None = None
    #: argparse ``action``: ``"store_true"`` for a switch, ``"append"`` for a repeatable
    #: option (a list of values, in order; None: the option takes one value).
    action: str | None = None
    #: The values the option accepts (argparse ``choices``; empty: any).
    choices: tuple[str, ...] = ()


@dataclass(frozen=True)
class ParallelSession:
    """A second, independent session a modality sends at the same time as the main one, on
    one clock (an LED on the arm beside the arm's own session). The link layer can carry its
    header there (``--link-parallel``, docs/link.md)."""

    #: the encoder's and simulator's keyword taking the second session's LVUs
    keyword: str
    #: the channel the decoder reports the second session on
    channel: str
    #: the channel the decoder reports the main session on
    main_channel: str
    #: the modality that shows the second session alone (its timing, its error rate)
    modality: str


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
    #: ``bench(quick=..., out=..., grammar=..., progress=...) -> dict``: the modality's benchmark
    #: when it ships its own (a benchmark living in another package uses ``vbc_benchmarks``).
    bench: Callable[..., dict] | None = None
    #: Whether this is the modality ``vbc`` uses when no ``--modality`` is given (the first
    #: registered one so flagged wins; with none flagged, a lone modality is the default).
    default: bool = False
    #: Extra command-line options of this modality (see :class:`CliOption`).
    cli_options: tuple[CliOption, ...] = ()
    #: The per-symbol error rate (a symbol read one LVU off) its benchmark measured: the link
    #: layer's default channel model (``vbc exchange``, ``vbc bench --link``). None: unknown.
    symbol_error_rate: float | None = None
    #: The modality a receiver answers on when this one sends (the link layer's way back).
    answer_modality: str | None = None
    #: A second session it can send in parallel with the main one (None: it cannot).
    parallel_session: ParallelSession | None = None


@dataclass(frozen=True)
class ActuatorSpec:
    """Something that physically sends a session: ``factory(**options)`` -> actuator object."""

    name: str
    description: str
    modality: str
    factory: Callable[..., Any]


@dataclass(frozen=True)
class FrameSourceSpec:
    """Opens frame sources for URLs with this scheme (``file``, ``camera``, ...).

    ``open(target, **options)`` returns a :class:`FrameSource`. ``claims(path) -> bool``, when
    given, says whether a plain path (no ``scheme://``) is this source's (a bag directory, an
    ``.mcap`` file): such a path goes to the first source claiming it, else to ``file``.
    """

    scheme: str
    description: str
    open: Callable[..., FrameSource]
    claims: Callable[[str], bool] | None = None


@dataclass(frozen=True)
class FrameSinkSpec:
    """Opens frame sinks for targets with this scheme (``file`` = a video file, ``bag``...).

    ``open(target, fps=..., size=(width, height), time_origin=..., **options)`` returns a
    :class:`FrameSink`; ``time_origin`` is the epoch seconds of ``t == 0`` (0.0: none).
    """

    scheme: str
    description: str
    open: Callable[..., FrameSink]


@dataclass(frozen=True)
class EventSinkSpec:
    """Opens event sinks for targets with this scheme (``bag``: decoded events on a topic).

    ``open(target, time_origin=..., **options)`` returns an :class:`EventSink`; events carry
    ``t`` in seconds since ``time_origin`` (the frame source's, 0.0 for a video file).
    """

    scheme: str
    description: str
    open: Callable[..., EventSink]


@dataclass(frozen=True)
class BenchmarkSpec:
    """A modality's benchmark contributed by another package (e.g. next to the simulator, so
    the modality's own package need not import the simulator that imports it).

    ``run(quick=..., out=..., grammar=..., messages=..., progress=..., **options) -> dict``.
    """

    modality: str
    description: str
    run: Callable[..., dict]


@dataclass(frozen=True)
class SimulatorSpec:
    """Renders what a camera sees of a sender: ``render(session, out, **options)``.

    ``options`` may hold ``sink``: a :class:`FrameSink` that receives every frame (with its
    time) as well as, or, with ``out=None``, instead of the video file.
    """

    name: str
    description: str
    modalities: Sequence[str]
    render: Callable[..., Any]
    #: Options of ``vbc simulate`` this simulator adds (:class:`CliOption`, kind ``"value"``),
    #: owned by each modality it renders: the value goes to ``render`` as ``dest``.
    cli_options: tuple[CliOption, ...] = ()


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
    #: The parameters, with their defaults, of the decoder this space tunes when it is not
    #: the modality's default one (None: the modality's ``decoder_defaults``); ``decoder``
    #: names it, as the ``vbc decode`` / ``vbc bench`` options that run it with the tuned
    #: configuration (e.g. ``"--decoder other"``: written into the best configuration).
    decoder_defaults: Mapping[str, Any] | None = None
    decoder: str = ""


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
