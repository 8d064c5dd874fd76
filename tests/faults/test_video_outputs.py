"""Every command that writes files refuses an output that is, or resolves to, one of its
inputs (issue 30, item 3: ``vbc decode v.mp4 --annotate v.mp4`` destroyed the video)."""

from __future__ import annotations

import os
import shlex
import shutil
from pathlib import Path

import pytest

from vbc_core.cli import main

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def files(tmp_path) -> dict[str, Path]:
    """A fake video with its ground truth beside it, a grammar file, a config and a
    symbolic link to the video; contents that must survive every refused command."""
    video = tmp_path / "v.mkv"
    video.write_bytes(b"not really a video, but it must not be overwritten")
    (tmp_path / "v.json").write_text('{"shifts": []}')
    shutil.copy(ROOT / "grammars" / "default.toml", tmp_path / "g.toml")
    (tmp_path / "c.toml").write_text("[decoder]\n")
    (tmp_path / "link.mkv").symlink_to(video)
    (tmp_path / "sub").mkdir()
    return {p.name: p for p in tmp_path.iterdir()}


CASES = [
    # (command line, {name} standing for the fixture's files; what the error must name)
    ("decode {video} --annotate {video}", "--annotate"),
    ("decode {video} --annotate {link}", "--annotate"),           # a link to the input
    ("decode {link} --annotate {video}", "--annotate"),           # the input is the link
    ("decode {video} --annotate {sub}/../v.mkv", "--annotate"),   # .. in the path
    ("decode replay://{video}?loops=2 --annotate {video}", "--annotate"),  # a source URL
    ("decode file://{video} --annotate {video}", "--annotate"),
    ("decode {video} --plot {truth}", "ground truth"),            # read by --plot
    ("decode {video} --plot {config} --config {config}", "--config"),
    ("decode {video} --plot {sub}/o.png --annotate {sub}/o.png", "also --annotate"),
    ("simulate 'Atomic -> Halt' --out {grammar} --grammar {grammar}", "--out"),
    ("simulate 'Atomic -> Halt' --out {video} --background {truth}", "--background"),
    ("encode 'Atomic -> Halt' --waypoints {grammar} --grammar {grammar}", "--waypoints"),
    ("encode 'Atomic -> Halt' --led-schedule {grammar} --grammar {grammar}",
     "--led-schedule"),
    ("grammar show {grammar} --dot {grammar}", "--dot"),
    ("bench --quick --out {grammar} --grammar {grammar}", "--out"),
    ("send 'Atomic -> Halt' --actuator led --log {grammar} --grammar {grammar}", "--log"),
    ("demo --out {grammar} --grammar {grammar}", "--out"),
    ("tune --report --plot {config} --storage {config}", "--plot"),
    ("decode {video} --key {config} --link-state {video}", "--link-state"),
    ("decode {video} --key {config} --link-state {config}", "--link-state"),
]

NAMES = {"video": "v.mkv", "truth": "v.json", "grammar": "g.toml", "config": "c.toml",
         "link": "link.mkv", "sub": "sub"}


@pytest.mark.parametrize("line,names", CASES)
def test_an_output_that_is_an_input_is_refused(files, capsys, line, names) -> None:
    before = {p: p.read_bytes() for p in files.values() if p.is_file()}
    argv = [a.format(**{k: str(files[v]) for k, v in NAMES.items()})
            for a in shlex.split(line)]
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "refusing to write" in err and names in err, err
    assert {p: p.read_bytes() for p in before} == before  # nothing was touched
    assert os.path.islink(files["link.mkv"])


def test_outputs_elsewhere_are_not_refused(files, tmp_path, capsys) -> None:
    out = tmp_path / "sub" / "w.csv"
    assert main(["encode", "Atomic -> Halt", "--waypoints", str(out), "--grammar",
                 str(files["g.toml"])]) == 0
    assert out.read_text().startswith("t,")
