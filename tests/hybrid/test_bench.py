"""The hybrid benchmark: its records, and the same scenes whether run serially or in workers."""

from __future__ import annotations

import json

import pytest
from vbc_hybrid.bench import HybridBenchError, bench


def test_bench_scenes_do_not_depend_on_jobs(tmp_path) -> None:
    opts = {"distances": (2.0,), "lightings": ("nominal",), "masks": ("blob",), "seed": 3}
    serial = bench(messages=[("T1", [1], "")], **opts)
    out = tmp_path / "hybrid.json"
    parallel = bench(messages=[("T1", [1], ""), ("T2", [2], "")], jobs=2, out=str(out), **opts)
    assert [c["seed"] for c in parallel["clips"]] == [4, 105]  # seed + 100 * message + scene
    assert serial["clips"] == parallel["clips"][:1]
    for rec in parallel["clips"]:
        # each scene draws its LED (colour, size, gain, bloom); the light channel may miss a
        # session (seed 4: a 3 mm magenta LED on the moving arm at 2 m) but never misreads one
        assert rec["led"]["color"] and rec["lbc_alone"]["ok"]
        assert rec["hybrid_blob"]["lbc"]["decoded"] in ([], rec["expected"])
        assert rec["hybrid_blob"]["hybrid"]["decoded"] == rec["expected"]
    assert json.loads(out.read_text())["protocol"]["jobs"] == 2
    speed = parallel["speed"]
    assert speed["hybrid_blob"]["frames_full"] > serial["speed"]["hybrid_blob"]["frames_full"]
    assert speed["lbc"]["full_frame_fps"] > 0


def test_bench_rejects_bad_input() -> None:
    with pytest.raises(HybridBenchError):
        bench(messages=[])
    with pytest.raises(HybridBenchError):
        bench(jobs=0)


def test_validation_scenes_are_not_dev_scenes() -> None:
    opts = {"distances": (2.0,), "lightings": ("nominal",), "masks": ("blob",), "seed": 3}
    val = bench(messages=[("V1", [1], "")], split="validation", **opts)
    assert val["split"] == val["protocol"]["split"] == "validation"
    assert [c["seed"] for c in val["clips"]] == [1_000_004]  # dev's first scene: seed 4
    with pytest.raises(ValueError, match="unknown split"):
        bench(messages=[("V1", [1], "")], split="test", **opts)
