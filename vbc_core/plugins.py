"""The plugin manager: built-in plugins and entry-point plugins, through the same hooks.

Built-ins are listed in :data:`DEFAULT_PLUGINS` and registered exactly as a third-party plugin
is (a module holding ``@hookimpl`` functions). Third-party plugins are found through the entry
point group ``vbc``; ``VBC_DISABLE_PLUGIN_AUTOLOAD=1`` turns that discovery off (built-ins still
load). A plugin that fails to import, or whose hook raises, is reported by name and skipped;
the rest keep working.
"""

from __future__ import annotations

import importlib
import logging
import os
from dataclasses import dataclass, field
from importlib import metadata
from types import ModuleType
from typing import Any

import pluggy

from . import hookspecs
from .interfaces import (
    ActuatorSpec,
    FrameSourceSpec,
    GrammarSpec,
    ModalitySpec,
    SimulatorSpec,
    TuningSpec,
)

log = logging.getLogger(__name__)

ENTRY_POINT_GROUP = "vbc"
DISABLE_ENV = "VBC_DISABLE_PLUGIN_AUTOLOAD"

#: Built-in plugin modules, registered like any other plugin (pytest's ``default_plugins``).
DEFAULT_PLUGINS: tuple[str, ...] = (
    "vbc_grammars.plugin",
    "vbc_video.plugin",
    "vbc_mbc.plugin",
    "vbc_sim.plugin",
    "vbc_lbc.plugin",
    "vbc_led.plugin",
    "vbc_ur.plugin",
    "vbc_hybrid.plugin",
)


class PluginError(RuntimeError):
    """A lookup that no installed plugin can satisfy."""


@dataclass
class PluginFailure:
    name: str
    stage: str  # "import" | "register" | hook name
    error: str


@dataclass
class PluginInfo:
    name: str
    origin: str  # "builtin" | "entry point <dist>" | "registered"
    module: str
    hooks: list[str] = field(default_factory=list)


class PluginManager:
    """Owns the pluggy manager and the merged registry of everything plugins contribute."""

    def __init__(self, builtins: tuple[str, ...] = DEFAULT_PLUGINS, autoload: bool | None = None):
        self.pm = pluggy.PluginManager("vbc")
        self.pm.add_hookspecs(hookspecs)
        self.failures: list[PluginFailure] = []
        self.infos: list[PluginInfo] = []
        for name in builtins:
            self._load_module(name, "builtin")
        if autoload is None:
            autoload = not os.environ.get(DISABLE_ENV)
        if autoload:
            self._load_entry_points()
        self.pm.check_pending()

    # -- loading --------------------------------------------------------------------------
    def _load_module(self, name: str, origin: str) -> None:
        try:
            module = importlib.import_module(name)
        except Exception as exc:  # a broken plugin must not take the others down
            self._fail(name, "import", exc)
            return
        self.register(module, name=name, origin=origin)

    def _load_entry_points(self) -> None:
        for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
            if self.pm.get_plugin(ep.name) is not None:
                continue
            try:
                plugin = ep.load()
            except Exception as exc:
                self._fail(ep.name, "import", exc)
                continue
            dist = getattr(ep, "dist", None)
            self.register(plugin, name=ep.name,
                          origin=f"entry point ({dist.name if dist else ep.value})")

    def register(self, plugin: ModuleType | object, name: str | None = None,
                 origin: str = "registered") -> None:
        name = name or getattr(plugin, "__name__", None) or repr(plugin)
        try:
            self.pm.register(plugin, name=name)
        except Exception as exc:
            self._fail(name, "register", exc)
            return
        hooks = [h.name for h in (self.pm.get_hookcallers(plugin) or [])]
        self.infos.append(PluginInfo(name, origin, getattr(plugin, "__name__", name),
                                     sorted(hooks)))

    def _fail(self, name: str, stage: str, exc: BaseException) -> None:
        msg = f"{type(exc).__name__}: {exc}"
        log.warning("plugin %s failed (%s): %s", name, stage, msg)
        self.failures.append(PluginFailure(name, stage, msg))

    # -- calling --------------------------------------------------------------------------
    def collect(self, hook_name: str) -> list[tuple[str, Any]]:
        """Call a collecting hook on every plugin separately; a plugin that raises is reported
        and skipped. Returns (plugin name, item) pairs."""
        out: list[tuple[str, Any]] = []
        caller = getattr(self.pm.hook, hook_name)
        for impl in caller.get_hookimpls():
            try:
                result = impl.function()
            except Exception as exc:
                self._fail(impl.plugin_name, hook_name, exc)
                continue
            for item in result or []:
                out.append((impl.plugin_name, item))
        return out

    def notify(self, hook_name: str, **kwargs: Any) -> None:
        """Call an observer hook; an observer that raises is reported, never fatal."""
        caller = getattr(self.pm.hook, hook_name)
        for impl in caller.get_hookimpls():
            try:
                impl.function(**{k: v for k, v in kwargs.items() if k in impl.argnames})
            except Exception as exc:
                self._fail(impl.plugin_name, hook_name, exc)

    def has_observers(self) -> bool:
        return any(getattr(self.pm.hook, h).get_hookimpls()
                   for h in ("vbc_on_symbol", "vbc_on_message", "vbc_on_error"))

    def _named(self, hook: str, kind: type) -> dict[str, tuple[str, Any]]:
        found: dict[str, tuple[str, Any]] = {}
        for plugin, spec in self.collect(hook):
            if not isinstance(spec, kind):
                self._fail(plugin, hook, TypeError(f"returned {type(spec).__name__}, "
                                                   f"expected {kind.__name__}"))
                continue
            key = getattr(spec, "scheme", None) or spec.name
            if key in found:
                self._fail(plugin, hook, ValueError(f"{key!r} is already provided by "
                                                    f"{found[key][0]}"))
                continue
            found[key] = (plugin, spec)
        return found

    def modalities(self) -> dict[str, ModalitySpec]:
        return {k: v for k, (_, v) in self._named("vbc_modalities", ModalitySpec).items()}

    def actuators(self) -> dict[str, ActuatorSpec]:
        return {k: v for k, (_, v) in self._named("vbc_actuators", ActuatorSpec).items()}

    def frame_sources(self) -> dict[str, FrameSourceSpec]:
        return {k: v for k, (_, v) in self._named("vbc_frame_sources", FrameSourceSpec).items()}

    def simulators(self) -> dict[str, SimulatorSpec]:
        return {k: v for k, (_, v) in self._named("vbc_simulators", SimulatorSpec).items()}

    def grammars(self) -> dict[str, GrammarSpec]:
        return {k: v for k, (_, v) in self._named("vbc_grammars", GrammarSpec).items()}

    def tunables(self) -> dict[str, TuningSpec]:
        return {k: v for k, (_, v) in self._named("vbc_tunables", TuningSpec).items()}

    def _lookup(self, table: dict[str, Any], name: str, what: str) -> Any:
        if name not in table:
            known = ", ".join(sorted(table)) or "none installed"
            raise PluginError(f"no {what} named {name!r} (available: {known})")
        return table[name]

    def modality(self, name: str) -> ModalitySpec:
        return self._lookup(self.modalities(), name, "modality")

    def actuator(self, name: str) -> ActuatorSpec:
        return self._lookup(self.actuators(), name, "actuator")

    def simulator_for(self, modality: str) -> SimulatorSpec:
        for spec in self.simulators().values():
            if modality in spec.modalities:
                return spec
        raise PluginError(f"no simulator renders the {modality!r} modality")

    def tunable(self, modality: str) -> TuningSpec:
        return self._lookup(self.tunables(), modality, "tunable modality")

    def frame_source(self, scheme: str) -> FrameSourceSpec:
        return self._lookup(self.frame_sources(), scheme, "frame source")


_default: PluginManager | None = None


def get_plugin_manager(reload: bool = False) -> PluginManager:
    """The process-wide manager, built on first use (never at import time)."""
    global _default
    if _default is None or reload:
        _default = PluginManager()
    return _default
