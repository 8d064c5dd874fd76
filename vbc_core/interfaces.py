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
