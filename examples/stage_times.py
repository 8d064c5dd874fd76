"""Where the whole process's CPU time goes, stage by stage, on one video (issue 28, item 6).

Decodes the file as ``python -m vbc_bench.whole --video FILE`` does (``vbc decode``'s code,
one OpenCV thread, CPU time) with the main stages' methods timed in place, and prints one
JSON line: the whole figure and each stage's CPU ms a frame (nested stages are counted in
their callers too: ``search_total`` holds the search flow, blobs, tracker and probes;
``flow_all``, ``blobs_all``, ``gate_all`` and ``corners_all`` count the search's and the
windows' calls)::

    python -m vbc_bench.whole --render busy.mkv --seconds 20 --seed 888
    PYTHONPATH=$PWD:$PWD/plugins python examples/stage_times.py busy.mkv [staged]
"""

from __future__ import annotations

import argparse
import functools
import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
from vbc_bench.whole import decode_whole
from vbc_mbc import flow, gate, ofc, tooltrack
from vbc_mbc.stages import frames, probes, search, window


def _timed(acc: dict[str, float], key: str, f: Callable[..., Any]) -> Callable[..., Any]:
    @functools.wraps(f)
    def run(*a: Any, **k: Any) -> Any:
        c0 = time.process_time()
        try:
            return f(*a, **k)
        finally:
            acc[key] = acc.get(key, 0.0) + time.process_time() - c0
    return run


STAGES = (
    (search.SearchStage, "update", "search_total"),
    (search.SearchStage, "_changed_flow", "search_flow"),
    (flow.FlowEngine, "compute", "flow_all"),
    (ofc.OFCTracker, "update", "tracker"),
    (ofc.BlobExtractor, "split", "tracker_split"),
    (ofc.BlobExtractor, "extract", "blobs_all"),
    (gate.ChangeGate, "update", "gate_all"),
    (window.WindowStage, "update", "window_all"),
    (frames.AreaDownscale, "__call__", "window_downscale"),
    (tooltrack.ToolTracker, "track", "corners_all"),
    (probes.ProbeSet, "propose", "probes_propose"),
    (probes.ProbeSet, "update", "probes_update"),
)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("video")
    ap.add_argument("decoder", nargs="?", default="staged", choices=("staged",))
    a = ap.parse_args()
    acc: dict[str, float] = {}
    for cls, name, key in STAGES:
        if hasattr(cls, name):
            setattr(cls, name, _timed(acc, key, getattr(cls, name)))
    cv2.setNumThreads(1)
    res = decode_whole(Path(a.video), a.decoder)
    n = res["frames"]
    out = {"decoder": a.decoder, "frames": n, "cpu_s": res["cpu_s"],
           "fps_cpu": round(n / res["cpu_s"], 1), "sessions": res["sessions"],
           "ms_per_frame": round(1000 * res["cpu_s"] / n, 2)}
    out.update({k: round(1000 * v / n, 2) for k, v in acc.items()})
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
