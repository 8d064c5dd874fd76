"""Every hook is documented (docs/plugins.md) and exercised here through a toy plugin."""

from __future__ import annotations

import re
import types
from pathlib import Path

import pytest

from vbc_core import hookspecs
from vbc_core.hookspecs import hookimpl
from vbc_core.interfaces import (
    ActuatorSpec,
    ClipScore,
    FrameSourceSpec,
    GrammarSpec,
    ModalitySpec,
    SimulatorSpec,
    TunableParameter,
    TuningSpec,
)
from vbc_core.plugins import PluginError, PluginManager

HOOKS = sorted(n for n in dir(hookspecs) if n.startswith("vbc_"))
DOCS = (Path(__file__).resolve().parents[2] / "docs" / "plugins.md").read_text(encoding="utf-8")
THIS = Path(__file__).read_text(encoding="utf-8")


@pytest.mark.parametrize("hook", HOOKS)
def test_hook_is_documented(hook):
    assert re.search(rf"^### {hook}$", DOCS, re.M), f"docs/plugins.md lacks a section on {hook}"


@pytest.mark.parametrize("hook", HOOKS)
def test_hook_has_a_test(hook):
    assert f"def test_{hook}(" in THIS, f"no test_{hook} in {__file__}"


def _pm(**hooks):
    mod = types.ModuleType("toy")
    for name, fn in hooks.items():
        setattr(mod, name, hookimpl(fn))
    pm = PluginManager(builtins=(), autoload=False)
    pm.register(mod, name="toy")
    assert not pm.failures
    return pm


def test_vbc_modalities():
    spec = ModalitySpec("toy", "a toy", encoder=lambda lvus: lvus)
    pm = _pm(vbc_modalities=lambda: [spec])
    assert pm.modality("toy").encoder([1, 2]) == [1, 2]


def test_vbc_actuators():
    spec = ActuatorSpec("toy", "a toy", modality="toy", factory=dict)
    pm = _pm(vbc_actuators=lambda: [spec])
    assert pm.actuator("toy").factory(port="loop://") == {"port": "loop://"}


def test_vbc_frame_sources():
    spec = FrameSourceSpec("toy", "a toy", open=lambda target: target)
    pm = _pm(vbc_frame_sources=lambda: [spec])
    assert pm.frame_source("toy").open("x") == "x"


def test_vbc_simulators():
    spec = SimulatorSpec("toy", "a toy", modalities=["toy"], render=lambda *a, **k: "rendered")
    pm = _pm(vbc_simulators=lambda: [spec])
    assert pm.simulator_for("toy").render(None, "out.mp4") == "rendered"


def test_vbc_tunables():
    def evaluate(config, split, **_):
        yield ClipScore("clip", ok=config["x"] > 0.5, total=1)

    spec = TuningSpec("toy", [TunableParameter("x", 0.0, 1.0)], evaluate=evaluate)
    pm = _pm(vbc_tunables=lambda: [spec])
    got = pm.tunable("toy")
    assert [p.name for p in got.parameters] == ["x"]
    assert [r.ok for r in got.evaluate({"x": 0.7}, "dev")] == [True]
    with pytest.raises(PluginError, match="no tunable modality named 'mbc'"):
        pm.tunable("mbc")
    with pytest.raises(ValueError, match="needs low < high"):
        TunableParameter("y", 1.0, 1.0)


def test_vbc_grammars(tmp_path):
    f = tmp_path / "toy.toml"
    f.write_text('[grammar]\nname="toy"\n[categories.A]\natomic=true\nchildren=["Go"]\n'
                 '[atomic.Go]\nsentence="go"\n', encoding="utf-8")
    pm = _pm(vbc_grammars=lambda: [GrammarSpec("toy", "a toy", str(f))])
    from vbc_core.grammar_files import resolve_grammar

    assert resolve_grammar("toy", pm).name == "toy"


def test_vbc_on_symbol():
    seen = []
    pm = _pm(vbc_on_symbol=lambda symbol, channel: seen.append((symbol, channel)))
    pm.notify("vbc_on_symbol", symbol="s", channel="mbc")
    assert seen == [("s", "mbc")]


def test_vbc_on_message():
    seen = []
    pm = _pm(vbc_on_message=lambda message: seen.append(message))  # a subset of the arguments
    pm.notify("vbc_on_message", message="m", channel="lbc")
    assert seen == ["m"]


def test_vbc_on_error():
    seen = []
    pm = _pm(vbc_on_error=lambda error, channel: seen.append(channel))
    pm.notify("vbc_on_error", error="e", channel="mbc")
    assert seen == ["mbc"]


def test_entry_points_load_and_can_be_disabled(monkeypatch):
    mod = types.ModuleType("ep_plugin")
    mod.vbc_grammars = hookimpl(lambda: [GrammarSpec("ep", "from an entry point", "/x.toml")])

    class EP:
        name = "ep_plugin"
        value = "ep_plugin"
        dist = None

        def load(self):
            return mod

    class Broken(EP):
        name = "broken_ep"

        def load(self):
            raise ImportError("missing dependency")

    from vbc_core import plugins

    monkeypatch.setattr(plugins.metadata, "entry_points", lambda group: [EP(), Broken()])
    pm = PluginManager(builtins=())
    assert "ep" in pm.grammars()
    assert [f.name for f in pm.failures] == ["broken_ep"]
    monkeypatch.setenv("VBC_DISABLE_PLUGIN_AUTOLOAD", "1")
    pm = PluginManager(builtins=())
    assert pm.grammars() == {} and not pm.failures
