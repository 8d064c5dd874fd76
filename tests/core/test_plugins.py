"""The plugin system: built-ins through the public hooks, failures reported by name."""

from __future__ import annotations

import subprocess
import sys
import types

from vbc_core import hookspecs
from vbc_core.hookspecs import hookimpl
from vbc_core.interfaces import GrammarSpec, ModalitySpec
from vbc_core.plugins import DEFAULT_PLUGINS, PluginManager


def test_builtins_register_through_the_public_hooks():
    pm = PluginManager(autoload=False)
    for info in pm.infos:
        assert info.origin == "builtin"
        assert all(h.startswith("vbc_") for h in info.hooks)
    names = [i.name for i in pm.infos]
    assert "vbc_grammars.plugin" in names
    assert set(pm.grammars()) >= {"default", "phase1"}
    # every spec hook is declared in hookspecs (check_pending would have raised otherwise)
    declared = {n for n in dir(hookspecs) if n.startswith("vbc_")}
    for info in pm.infos:
        assert set(info.hooks) <= declared


def test_a_plugin_that_fails_to_import_is_reported_and_the_rest_load():
    pm = PluginManager(builtins=("vbc_grammars.plugin", "no_such_vbc_plugin_module"),
                       autoload=False)
    assert [f.name for f in pm.failures] == ["no_such_vbc_plugin_module"]
    assert pm.failures[0].stage == "import"
    assert "default" in pm.grammars()


def test_a_hook_that_raises_is_reported_by_name():
    broken = types.ModuleType("broken_plugin")

    @hookimpl
    def vbc_modalities():
        raise RuntimeError("boom")

    broken.vbc_modalities = vbc_modalities
    good = types.ModuleType("good_plugin")

    @hookimpl
    def vbc_modalities_good():
        return [ModalitySpec(name="toy", description="a toy modality")]

    good.vbc_modalities = vbc_modalities_good
    pm = PluginManager(builtins=(), autoload=False)
    pm.register(broken, name="broken_plugin")
    pm.register(good, name="good_plugin")
    assert list(pm.modalities()) == ["toy"]
    assert any(f.name == "broken_plugin" and "boom" in f.error for f in pm.failures)


def test_name_clash_is_reported():
    a, b = types.ModuleType("a"), types.ModuleType("b")

    @hookimpl
    def vbc_grammars():
        return [GrammarSpec("same", "x", "/x.toml")]

    a.vbc_grammars = vbc_grammars
    b.vbc_grammars = vbc_grammars
    pm = PluginManager(builtins=(), autoload=False)
    pm.register(a, name="a")
    pm.register(b, name="b")
    assert list(pm.grammars()) == ["same"]
    assert any("already provided" in f.error for f in pm.failures)


def test_observers_are_notified_and_may_fail_safely():
    seen = []
    obs = types.ModuleType("obs")

    @hookimpl
    def vbc_on_message(message, channel):
        seen.append((message, channel))
        raise ValueError("observer bug")

    obs.vbc_on_message = vbc_on_message
    pm = PluginManager(builtins=(), autoload=False)
    pm.register(obs, name="obs")
    pm.notify("vbc_on_message", message="m", channel="mbc")
    assert seen == [("m", "mbc")]
    assert pm.failures[-1].name == "obs"


def test_default_plugins_are_modules_in_plugins_or_grammars():
    for name in DEFAULT_PLUGINS:
        assert name.split(".")[0].startswith("vbc_")


def test_grammar_engine_imports_no_io():
    """The language is sans-I/O: importing it pulls in no camera, serial or socket code."""
    code = ("import sys, vbc_core.grammar, vbc_core.lvu; "
            "bad = [m for m in ('cv2', 'serial', 'socket', 'numpy') if m in sys.modules]; "
            "print(','.join(bad))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == ""
