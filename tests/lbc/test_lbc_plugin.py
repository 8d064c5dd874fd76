"""The lbc modality as the core sees it: plugin spec, CLI-style factory calls, bench, trace."""

from __future__ import annotations

import json

import numpy as np
import pytest
from vbc_lbc.encoder import LedSchedule
from vbc_lbc.render import render_clip

from vbc_core.bench_messages import bench_messages
from vbc_core.grammar_files import resolve_grammar
from vbc_core.interfaces import Decoder
from vbc_core.plugins import get_plugin_manager


def test_modality_spec_and_cli_style_calls(tmp_path) -> None:
    spec = get_plugin_manager().modality("lbc")
    schedule = spec.encoder([2, 1])
    assert isinstance(schedule, LedSchedule)
    assert schedule.write_csv(tmp_path / "s.csv").read_text().startswith("t,on\n")
    # what `vbc decode` passes: the source's fps and size, plus the --config values
    decoder = spec.decoder(fps=30.0, width=160, height=120, **spec.decoder_defaults)
    assert isinstance(decoder, Decoder) and decoder.channel == "lbc"
    json.dumps(spec.decoder_defaults)  # plain data, as a TOML would hold it
    events = []
    last = None
    for index, t, frame in render_clip(schedule, size=(160, 120), led_center=(80.0, 60.0)):
        events.extend(decoder.process(frame, t, index))
        if decoder._locked is not None and last is None:
            last = decoder.annotate(frame)
    events.extend(decoder.finish())
    assert [getattr(e, "lvu", None) for e in events] == [None, 2, 1, None]
    assert [row["lvu"] for row in decoder.trace()] == [2, 1]
    assert last is not None and last.shape == (120, 160, 3) and not np.array_equal(last, frame)


def test_bench_with_grammar_messages(tmp_path) -> None:
    grammar = resolve_grammar()
    messages = [m for m in bench_messages(grammar) if m[0] == "M05"]
    spec = get_plugin_manager().modality("lbc")
    # the default scenes (0) and another seed's: the same plan on another scene
    report = spec.bench(quick=True, out=tmp_path, grammar=grammar, messages=messages,
                        progress=False, scene_seeds=[0, 10000])
    assert report["sessions"] == 2 and report["scene_seeds"] == [0, 10000]
    rows = report["clips"]
    assert [r["scene_seed"] for r in rows] == [0, 10000]
    assert rows[0]["message"] == rows[1]["message"] and rows[0]["seed"] != rows[1]["seed"]
    assert rows[0]["scene"] != rows[1]["scene"]
    assert rows[0]["session_ok"] and rows[0]["verdict"] == "exact"
    # the failures table counts every clip once per factor, and lists each failure
    failures = report["failures"]
    exact = sum(r["verdict"] == "exact" for r in rows)
    assert failures["count"] == len(failures["list"]) == 2 - exact
    for values in failures["by_factor"].values():
        assert sum(v["clips"] for v in values.values()) == 2
        assert sum(v["failed"] for v in values.values()) == failures["count"]
    assert json.loads((tmp_path / "lbc_bench.json").read_text())["sessions"] == 2


def test_bench_refuses_a_dev_scene_seed_at_the_validation_base() -> None:
    spec = get_plugin_manager().modality("lbc")
    messages = [m for m in bench_messages(resolve_grammar()) if m[0] == "M05"]
    for bad in ([1_000_000 - 2026], [-1], [5, 5]):
        with pytest.raises(ValueError, match="scene-seed"):
            spec.bench(quick=True, messages=messages, progress=False, scene_seeds=bad)
