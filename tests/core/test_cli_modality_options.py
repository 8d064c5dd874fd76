"""Modality-specific command-line options, the default modality and the Decoder protocol,
all through a toy plugin: the CLI knows none of them by name."""

from __future__ import annotations

import json
import types

import pytest

from vbc_core import cli
from vbc_core.hookspecs import hookimpl
from vbc_core.interfaces import (
    CliOption,
    EventSinkSpec,
    FrameSourceSpec,
    ModalitySpec,
    SimulatorSpec,
)
from vbc_core.lvu import Symbol, Toggle
from vbc_core.plugins import PluginManager


class Encoded:
    def __init__(self, lvus):
        self.lvus = list(lvus)

    def write_csv(self, path):
        with open(path, "w", encoding="utf-8") as fh:
            fh.write("lvu\n" + "".join(f"{k}\n" for k in self.lvus))

    def summary(self):
        return {"duration_s": float(len(self.lvus))}


class FullDecoder:
    """Reads one symbol per frame from the frame itself (an int): opens, 1, 1, 1, closes."""

    channel = "toy"

    def __init__(self, **options):
        self.options = options
        self.annotated = 0

    def process(self, frame, t, index, invalid=None):
        if frame == 0:
            return [Toggle(t, index, "toy")]
        return [Symbol(frame, raw=float(frame), confidence=1.0, t_start=t, t_end=t,
                       frame_start=index, frame_end=index, channel="toy")]

    def finish(self):
        return []

    def annotate(self, frame):
        self.annotated += 1
        return frame

    def trace(self):
        return []


class NoAnnotate(FullDecoder):
    annotate = None


class Frames:
    """``toy://0,1,1,1,0``: one int per frame; ``x`` stands for a source failing there."""

    fps, width, height, frame_count, time_origin = 10.0, 4, 4, 5, 100.0

    def __init__(self, frames):
        self.frames = frames

    def __iter__(self):
        for i, f in enumerate(self.frames):
            if f == "x":
                raise RuntimeError("the cable was pulled")
            yield i, i / 10.0, int(f)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return None


@pytest.fixture
def toy(monkeypatch):
    seen: dict = {}

    def render(encoded, out, meta=None, **options):
        seen.update(encoded=encoded.lvus, out=out, meta=meta, options=options)
        return types.SimpleNamespace(to_json=lambda: {"frame_count": 3})

    mod = types.ModuleType("toy_modalities")
    mod.vbc_modalities = hookimpl(lambda: [
        ModalitySpec("first", "the default", encoder=Encoded, decoder=FullDecoder, default=True,
                     cli_options=(CliOption("--first-out", "write it", ("encode",), "first_out",
                                            kind="output"),)),
        ModalitySpec("second", "another", encoder=Encoded, decoder=NoAnnotate,
                     cli_options=(CliOption("--other", "another session", ("simulate",),
                                            "other_lvus", kind="session"),
                                  CliOption("--pace", "a number", ("simulate",), "pace",
                                            type=float),
                                  CliOption("--wobble", "a switch", ("simulate",), "wobble",
                                            action="store_true"),
                                  CliOption("--second-out", "write it", ("encode",),
                                            "second_out", kind="output"))),
    ])
    mod.vbc_simulators = hookimpl(lambda: [SimulatorSpec("toy", "t", ["first", "second"],
                                                         render)])
    mod.vbc_frame_sources = hookimpl(lambda: [FrameSourceSpec(
        "toy", "frames from the URL: toy://0,1,1,1,0", open=lambda arg: Frames(
            arg.split(",")))])
    sinks = seen.setdefault("sinks", [])

    class Sink:
        def __init__(self, target, time_origin=0.0):
            self.target, self.origin, self.events, self.closed = target, time_origin, [], False
            sinks.append(self)

        def write(self, event):
            self.events.append(event)

        def close(self):
            self.closed = True

    mod.vbc_event_sinks = hookimpl(lambda: [EventSinkSpec("bag", "a toy bag", open=Sink)])
    pm = PluginManager(builtins=("vbc_grammars.plugin",), autoload=False)
    pm.register(mod, name="toy_modalities")
    assert not pm.failures
    monkeypatch.setattr(cli, "get_plugin_manager", lambda: pm)
    return seen


def test_an_output_option_selects_its_modality(toy, tmp_path, capsys):
    out = tmp_path / "x.csv"
    assert cli.main(["encode", "Atomic -> Halt", "--second-out", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["modality"]["name"] == "second"
    assert out.read_text().splitlines() == ["lvu", "1", "1", "1"]


def test_an_option_of_another_modality_is_refused(toy, tmp_path, capsys):
    code = cli.main(["encode", "Atomic -> Halt", "--modality", "first",
                     "--second-out", str(tmp_path / "x.csv")])
    err = capsys.readouterr().err
    assert code == 2 and err.strip() == "vbc: error: --second-out needs --modality second"
    code = cli.main(["simulate", "Atomic -> Halt", "--out", "x.mp4", "--other", "Atomic -> Yes"])
    err = capsys.readouterr().err
    assert code == 2 and "--other needs --modality second" in err
    assert toy == {"sinks": []}  # nothing was rendered


def test_a_session_option_reaches_the_simulator_as_lvus(toy, capsys):
    code = cli.main(["simulate", "Atomic -> Halt", "--out", "x.mp4", "--modality", "second",
                     "--other", "Atomic -> Yes"])
    assert code == 0, capsys.readouterr().err
    from vbc_core.grammar import encode_session, lvus_of, parse_session
    from vbc_core.grammar_files import resolve_grammar

    g = resolve_grammar(None)
    yes = lvus_of(encode_session(g, parse_session(g, "Atomic -> Yes")))
    assert toy["options"]["other_lvus"] == yes
    assert toy["meta"]["other_lvus"] == {"text": "Atomic -> Yes", "lvu": yes}
    assert toy["meta"]["modality"] == "second"
    assert "pace" not in toy["options"] and "wobble" not in toy["options"]  # not given
    code = cli.main(["simulate", "Atomic -> Halt", "--out", "x.mp4", "--modality", "second",
                     "--pace", "1.5", "--wobble"])
    assert code == 0 and (toy["options"]["pace"], toy["options"]["wobble"]) == (1.5, True)


def test_the_default_modality_runs_without_modality(toy, capsys):
    assert cli.main(["simulate", "Atomic -> Halt", "--out", "x.mp4"]) == 0
    assert toy["meta"]["modality"] == "first"
    capsys.readouterr()
    code = cli.main(["decode", "toy://0,1,1,1,0", "--json", "--no-progress"])
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert code == 0
    assert [m["text"] for m in lines if m["event"] == "message"] == ["Atomic -> Halt"]


def test_a_decoder_missing_a_protocol_method_is_refused(toy, capsys):
    code = cli.main(["decode", "toy://0,1,1,1,0", "--modality", "second", "--no-progress"])
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1
    assert "does not implement vbc_core.interfaces.Decoder (missing: annotate)" in err


def test_a_source_taking_no_topic_says_so(toy, capsys):
    code = cli.main(["decode", "toy://0,1,1,1,0", "--topic", "/cam", "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2 and err.strip().endswith("this frame source takes no --topic")


def test_the_event_sink_is_finished_when_the_source_fails(toy, capsys):
    code = cli.main(["decode", "toy://0,1,1,1,0,1,x", "--out-bag", "events", "--no-progress"])
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1 and "the cable was pulled" in err
    (sink,) = toy["sinks"]
    assert sink.closed and (sink.target, sink.origin) == ("events", 100.0)
    kinds = [type(e).__name__ for e in sink.events]
    assert "MessageDecoded" in kinds and kinds[-1] == "SessionEnded"  # closed, not lost
