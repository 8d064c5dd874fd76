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
    BenchmarkSpec,
    ClipScore,
    EventSinkSpec,
    FrameSinkSpec,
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


def test_vbc_frame_sources_claims_plain_paths(tmp_path):
    from vbc_core.sources import split_source

    bag = tmp_path / "run1"
    bag.mkdir()
    spec = FrameSourceSpec("toy", "a toy", open=lambda target: target,
                           claims=lambda path: path.endswith("run1"))
    pm = _pm(vbc_frame_sources=lambda: [spec])
    assert split_source(str(bag), pm) == ("toy", str(bag))
    assert split_source(str(tmp_path / "clip.mp4"), pm) == ("file", str(tmp_path / "clip.mp4"))


class _Collect:
    """A sink keeping what it was given (frames with times, or events)."""

    def __init__(self, target, **options):
        self.target, self.options, self.items, self.closed = target, options, [], False

    def write(self, item, t=None):
        self.items.append(item if t is None else (item, t))

    def close(self):
        self.closed = True

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def test_vbc_frame_sinks():
    spec = FrameSinkSpec("toy", "a toy", open=_Collect)
    pm = _pm(vbc_frame_sinks=lambda: [spec])
    from vbc_core.sources import open_frame_sink

    with open_frame_sink("out.toy", pm, default_scheme="toy", fps=5.0) as sink:
        sink.write("frame", 0.2)
    assert (sink.target, sink.options, sink.items, sink.closed) == (
        "out.toy", {"fps": 5.0}, [("frame", 0.2)], True)
    assert open_frame_sink("toy://x", pm).target == "x"  # an explicit scheme wins


def test_vbc_event_sinks():
    spec = EventSinkSpec("toy", "a toy", open=_Collect)
    pm = _pm(vbc_event_sinks=lambda: [spec])
    from vbc_core.sources import open_event_sink

    sink = open_event_sink("events", pm, default_scheme="toy", time_origin=12.5)
    sink.write("event")
    assert (sink.items, sink.options) == (["event"], {"time_origin": 12.5})


def test_vbc_benchmarks():
    spec = BenchmarkSpec("toy", "a toy benchmark", run=lambda **kw: {"ran": sorted(kw)})
    own = ModalitySpec("own", "benchmarks itself", bench=lambda **kw: {"own": True})
    pm = _pm(vbc_benchmarks=lambda: [spec], vbc_modalities=lambda: [own])
    assert pm.benchmark("toy").run(quick=True) == {"ran": ["quick"]}
    assert pm.benchmark("own").run() == {"own": True}
    clash = _pm(vbc_benchmarks=lambda: [BenchmarkSpec("own", "again", run=dict)],
                vbc_modalities=lambda: [own])
    assert clash.benchmark("own").run() == {"own": True}
    assert any("already has a benchmark" in f.error for f in clash.failures)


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
