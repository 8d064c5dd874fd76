"""Every hook a vbc plugin can implement. Built-in plugins use exactly these.

Hooks are called with keyword arguments; an implementation may accept any subset of them.
Collecting hooks return a list of specs (see ``vbc_core.interfaces``); the manager merges the
results of all plugins and reports name clashes. Observer hooks are notified of decoded events.
"""

from __future__ import annotations

from typing import Any

import pluggy

hookspec = pluggy.HookspecMarker("vbc")
hookimpl = pluggy.HookimplMarker("vbc")


# -- contributions -------------------------------------------------------------------------


@hookspec
def vbc_modalities() -> list[Any]:
    """Return :class:`~vbc_core.interfaces.ModalitySpec` objects (encoders and decoders)."""


@hookspec
def vbc_actuators() -> list[Any]:
    """Return :class:`~vbc_core.interfaces.ActuatorSpec` objects (robots, LEDs, simulators)."""


@hookspec
def vbc_frame_sources() -> list[Any]:
    """Return :class:`~vbc_core.interfaces.FrameSourceSpec` objects, one per URL scheme."""


@hookspec
def vbc_simulators() -> list[Any]:
    """Return :class:`~vbc_core.interfaces.SimulatorSpec` objects (camera renderers)."""


@hookspec
def vbc_grammars() -> list[Any]:
    """Return :class:`~vbc_core.interfaces.GrammarSpec` objects (named grammar files)."""


@hookspec
def vbc_tunables() -> list[Any]:
    """Return :class:`~vbc_core.interfaces.TuningSpec` objects: per modality, the decoder
    parameters ``vbc tune`` may search, their ranges, and how a configuration is scored."""


# -- observers -----------------------------------------------------------------------------


@hookspec
def vbc_on_symbol(symbol: Any, channel: str) -> None:
    """Called for every symbol the parser accepts (a ``vbc_core.grammar.parser.SymbolRead``)."""


@hookspec
def vbc_on_message(message: Any, channel: str) -> None:
    """Called for every complete message (a :class:`~vbc_core.grammar.parser.MessageDecoded`)."""


@hookspec
def vbc_on_error(error: Any, channel: str) -> None:
    """Called for every parse or decode error (a :class:`~vbc_core.grammar.parser.ParseError`)."""
