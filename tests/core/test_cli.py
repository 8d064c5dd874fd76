"""The vbc command line: outputs, JSON shapes, and one-line errors (never a traceback)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from vbc_core.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_encode_json(capsys):
    code, out, _ = run(capsys, "encode", "Manipulation -> Handling -> Tool -> Nearest", "--json")
    data = json.loads(out)
    assert code == 0
    assert data["lvu"] == [s["lvu"] for s in data["symbols"]]
    assert data["symbols"][0] == {"group": "CategoryType", "name": "Manipulation", "lvu": 3}
    assert data["sentences"] == ["Pick up the nearest Tool"]


def test_parse_json_round_trip(capsys):
    _, out, _ = run(capsys, "encode", "Atomic -> Help ; Atomic -> Yes", "--json")
    lvus = ",".join(map(str, json.loads(out)["lvu"]))
    code, out, _ = run(capsys, "parse", lvus, "--json")
    data = json.loads(out)
    assert code == 0 and data["errors"] == []
    assert [m["text"] for m in data["messages"]] == ["Atomic -> Help", "Atomic -> Yes"]


def test_parse_error_json(capsys):
    code, out, _ = run(capsys, "parse", "1,1,1,9", "--json")
    data = json.loads(out)
    assert code == 1
    assert data["messages"][0]["text"] == "Atomic -> Halt"
    assert data["errors"][0]["kind"] == "impossible_symbol" and data["errors"][0]["lvu"] == 9


def test_grammar_option_swaps_the_language(capsys):
    code, out, _ = run(capsys, "encode", "Movement -> TCPMovement -> None -> Integer -> 20",
                       "--grammar", "phase1", "--json")
    assert code == 0 and json.loads(out)["lvu"][:2] == [2, 1]
    code, _, err = run(capsys, "encode", "Movement -> TCPMovement -> None -> Integer -> 20")
    assert code == 2 and err.count("\n") == 1 and "EntityType" in err


def test_grammar_validate_and_show(capsys, tmp_path):
    code, out, _ = run(capsys, "grammar", "validate", "default", )
    assert code == 1  # "default" is not a file path: validate takes files
    from vbc_core.plugins import get_plugin_manager

    path = get_plugin_manager().grammars()["default"].path
    code, out, _ = run(capsys, "grammar", "validate", path)
    assert code == 0 and "ok" in out
    code, out, _ = run(capsys, "grammar", "show", "default")
    assert "Halt=1" in out and "TCPMovement" in out
    dot = tmp_path / "g.dot"
    code, _, _ = run(capsys, "grammar", "show", "phase1", "--dot", str(dot))
    text = dot.read_text()
    assert code == 0 and text.startswith("digraph") and "TCPMovement" in text


def test_plugins_lists_builtins(capsys):
    code, out, _ = run(capsys, "plugins", "--json")
    data = json.loads(out)
    assert code == 0
    names = {p["name"] for p in data["plugins"]}
    assert "vbc_grammars.plugin" in names
    assert set(data["grammars"]) >= {"default", "phase1"}
    assert "gate_k" in data["tunables"]["mbc"]


@pytest.mark.parametrize("argv,needle", [
    (["encode", "Movement -> Fly"], "not a ActionType"),
    (["parse", "1,x"], "not an LVU count"),
    (["parse", "0"], "not an LVU count"),
    (["encode", "Atomic -> Halt", "--grammar", "/nope/g.toml"], "cannot read"),
    (["decode", "/nope/video.mp4", "--modality", "nosuch"], "no modality named 'nosuch'"),
])
def test_bad_input_is_one_line(capsys, argv, needle):
    code, out, err = run(capsys, *argv)
    assert code != 0
    lines = [line for line in err.splitlines() if not line.startswith("vbc: WARNING")]
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in err


def test_console_script_runs_without_traceback():
    proc = subprocess.run([sys.executable, "-m", "vbc_core.cli", "parse", "2,2,2,2,2"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    assert "error at symbol" in proc.stderr


def test_frame_source_urls():
    from vbc_core.sources import split_source

    assert split_source("clip.mp4") == ("file", "clip.mp4")
    assert split_source("camera:2") == ("camera", 2)
    assert split_source(0) == ("camera", 0)
    assert split_source("rtsp://host/stream") == ("rtsp", "host/stream")


def test_bench_rejects_a_non_positive_job_count(capsys):
    code, out, err = run(capsys, "bench", "--modality", "mbc", "--jobs", "0")
    assert code != 0 and out == ""
    assert "--jobs must be 1..64" in err and "Traceback" not in err


def test_jobs_only_reach_benchmarks_that_take_them():
    from vbc_core.cli import _accepts

    def serial(quick=False, out=None):
        return {}

    def parallel(quick=False, jobs=1):
        return {}

    def open_ended(**options):
        return {}

    assert not _accepts(serial, "jobs")
    assert _accepts(parallel, "jobs") and _accepts(open_ended, "jobs")


def test_grammar_show_json(capsys):
    code, out, _ = run(capsys, "grammar", "show", "default", "--json")
    g = json.loads(out)
    assert code == 0 and g["name"] == "default"
    assert g["categories"]["Atomic"]["children"]["Halt"] == 1
    assert "Tool" in g["categories"]["Manipulation"]["actions"]["Handling"]["entities"]


def test_simulate_json_names_what_it_wrote(halt_render):
    # `vbc simulate "Atomic -> Halt" --distance 2 --json --out VIDEO [--out-bag BAG]`,
    # rendered once in tests/conftest.py (exit code 0 asserted there)
    video, bag, summary = halt_render["video"], halt_render["bag"], halt_render["summary"]
    assert halt_render["stderr"] == ""  # no progress bar off a terminal
    assert summary["video"] == str(video) and summary["frames"] > 0
    assert summary["bag"] == (str(bag) if bag else None)
    assert summary["ground_truth"] == str(video.with_suffix(".json"))
    assert summary["distance"] == 2.0 and summary["text"] == "Atomic -> Halt"
    assert json.loads(video.with_suffix(".json").read_text())["frame_count"] == summary["frames"]


def test_a_benchmark_without_splits_refuses_validation(capsys, monkeypatch):
    from vbc_core import cli
    from vbc_core.interfaces import ModalitySpec
    from vbc_core.plugins import PluginManager

    pm = PluginManager(builtins=("vbc_grammars.plugin",), autoload=False)
    pm.modalities = lambda: {"toy": ModalitySpec("toy", "a toy", bench=lambda **kw: {"ok": 1})}
    monkeypatch.setattr(cli, "get_plugin_manager", lambda: pm)
    code, out, err = run(capsys, "bench", "--modality", "toy", "--split", "validation")
    assert code == 2 and "no validation split" in err and err.count("\n") == 1
    code, out, err = run(capsys, "bench", "--modality", "toy", "--config", "x.toml")
    assert code == 2 and "takes no --config" in err
    code, out, _ = run(capsys, "bench", "--modality", "toy", "--json")
    assert code == 0 and json.loads(out) == {"ok": 1, "split": "dev"}


def test_no_sender_run_goes_to_a_benchmark_that_has_one(capsys, monkeypatch):
    from vbc_core import cli
    from vbc_core.interfaces import ModalitySpec
    from vbc_core.plugins import PluginManager

    seen: dict = {}

    def quiet(no_sender_minutes=None, **kw):
        seen["minutes"] = no_sender_minutes
        return {"sessions_opened": 0}

    pm = PluginManager(builtins=("vbc_grammars.plugin",), autoload=False)
    pm.modalities = lambda: {"toy": ModalitySpec("toy", "a toy", bench=lambda **kw: {"ok": 1}),
                             "lit": ModalitySpec("lit", "lights", bench=quiet)}
    monkeypatch.setattr(cli, "get_plugin_manager", lambda: pm)
    code, out, err = run(capsys, "bench", "--modality", "toy", "--no-sender", "1")
    assert code == 2 and "no --no-sender run" in err and err.count("\n") == 1
    code, out, err = run(capsys, "bench", "--modality", "lit", "--no-sender", "0")
    assert code == 2 and "--no-sender takes minutes" in err
    code, out, _ = run(capsys, "bench", "--modality", "lit", "--no-sender", "2.5", "--json")
    assert code == 0 and json.loads(out)["sessions_opened"] == 0 and seen["minutes"] == 2.5
