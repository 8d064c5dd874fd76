"""Registers the grammar files shipped with vbc (``--grammar default``, ``--grammar phase1``)."""

from __future__ import annotations

from importlib import resources

from vbc_core.hookspecs import hookimpl
from vbc_core.interfaces import GrammarSpec

_SHIPPED = {
    "default": "Phase-2 ATN (EA/VA, intrinsic entities and values, check symbol)",
    "phase1": "The paper's phase-1 language (None entity/value semantics, no EA/VA)",
}


@hookimpl
def vbc_grammars() -> list[GrammarSpec]:
    root = resources.files("vbc_grammars")
    return [GrammarSpec(name, text, str(root / f"{name}.toml")) for name, text in _SHIPPED.items()]
