"""An arc cut by a passer-by in front of the tool, on the dev split: the clip behind the
split-arc rule (the legacy decoder's first, then the staged reader's; docs/reliability.md).

The validation run's message (V04, ``[3, 1, 1, 1, 2, 2, 2, 2]``) at 1 m, dim, two lanes of
passers-by, all of them walking between the camera and the sender (``vbc_sim``'s
``distractor_front_fraction`` 1.0), scene seed 101 (not a validation seed). Rendered once into
``/tmp/vbc_split_arc`` (a minute or two), then decoded by the chosen decoder; one JSON line
per symbol or Gap, then the parser's messages and errors:

    python examples/split_arc_dev.py [staged] [--seed 101]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import cv2
import numpy as np
from vbc_bench.mbc import bench_scene, draw_scene, new_decoder
from vbc_mbc.params import MotionParams

from vbc_core.grammar.parser import read_messages
from vbc_core.grammar_files import resolve_grammar
from vbc_core.lvu import Gap, Symbol

LVUS = [3, 1, 1, 1, 2, 2, 2, 2]
CACHE = Path("/tmp/vbc_split_arc")


def clip(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Grey frames and their times, rendered the first time."""
    path = CACHE / f"v04_1m_dim_front_{seed}.npz"
    if not path.exists():
        scene = {**draw_scene(seed, 2), "distractor_front_fraction": 1.0}
        sc, _ = bench_scene(LVUS, 1.0, "dim", 2, seed, 30.0, MotionParams(), None, scene)
        grey, times = [], []
        for _i, t, frame in sc.frames():
            grey.append(cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY))
            times.append(t)
        CACHE.mkdir(parents=True, exist_ok=True)
        np.savez(path, grey=np.stack(grey), t=np.array(times))
    z = np.load(path)
    return z["grey"], z["t"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("decoder", nargs="?", default="staged", choices=("staged",))
    ap.add_argument("--seed", type=int, default=101)
    a = ap.parse_args()
    cv2.setNumThreads(1)
    grey, times = clip(a.seed)
    dec = new_decoder(None, a.decoder)
    events = []
    for i, (t, frame) in enumerate(zip(times, grey, strict=True)):
        events += dec.process(frame, float(t), i)
    events += dec.finish()
    for e in events:
        if isinstance(e, Symbol):
            print(json.dumps({"symbol": e.lvu, "raw": round(e.raw, 3),
                              "confidence": round(e.confidence, 3),
                              "frames": [e.frame_start, e.frame_end]}))
        elif isinstance(e, Gap):
            print(json.dumps({"gap": e.reason, "frames": [e.frame_start, e.frame_end]}))
    for p in read_messages(resolve_grammar(None), events):
        name = type(p).__name__
        if name in ("MessageDecoded", "ParseError"):
            print(json.dumps({"parsed": name, "text": getattr(p, "text", None),
                              "kind": getattr(p, "kind", None)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
