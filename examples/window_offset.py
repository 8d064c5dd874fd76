"""How far the staged decoder's window and its tool point are off the sender's tool.

Renders one-sender sessions with ``vbc_sim`` (dev seeds; the simulator knows the TCP's
pixel path, ``GroundTruth.tcp_px``), decodes each with the staged decoder and reports, per
distance:

* ``start``: the tool point on the cross's first frame (the window stage's start point,
  the search's guess of the cross's top tip) against the TCP there, px;
* ``path``: the median over the seven cross strokes' ends of the tool point against the
  TCP, px (the calibration fits its centre on these points);
* ``centre``: the session's ``roi_centre_px`` against the TCP's cross centre (its position
  at the end of the first cross stroke), px, and in circle radii.

    python examples/window_offset.py --split dev --distances 1,2,3,5 --per-distance 3 \
        [--recentre 0]
"""

from __future__ import annotations

import argparse
import json
import math

import cv2
import numpy as np
from vbc_mbc.encoder import encode
from vbc_mbc.params import MotionParams
from vbc_mbc.stages.config import StagedConfig
from vbc_mbc.stages.pipeline import StagedDecoder
from vbc_sim import Scene

from vbc_core.bench_messages import split_seed
from vbc_core.lvu import Toggle


def measure(distance: float, seed: int, lvus: list[int], recentre: float) -> dict | None:
    scene = Scene(encode(lvus, MotionParams()), distance=distance, seed=seed)
    gt = scene.ground_truth()
    tcp = np.asarray(gt.tcp_px, np.float64)
    dec = StagedDecoder(StagedConfig.from_mapping({"lookback": {"recentre": recentre}}))
    opened = None
    cv2.setNumThreads(1)
    for index, t, frame in scene.frames():
        for e in dec.process(frame, t, index):
            if isinstance(e, Toggle) and e.info.get("opens") and opened is None:
                opened = e.info
    dec.finish()
    cross = [r for r in dec.trace() if r["kind"] == "cross"][:7]
    if opened is None or len(cross) < 7:
        return None
    start = math.dist(cross[0]["start_px"], tcp[cross[0]["frame_start"]])
    ends = [math.dist(r["end_px"], tcp[r["frame_end"]]) for r in cross]
    centre_tcp = tcp[cross[0]["frame_end"]]
    centre = math.dist(opened["roi_centre_px"], centre_tcp)
    return {"distance": distance, "seed": seed, "r_c_px": round(gt.r_c_px, 1),
            "start": round(start, 1), "path": round(float(np.median(ends)), 1),
            "centre": round(centre, 1), "centre_r": round(centre / gt.r_c_px, 2)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--split", default="dev", choices=("dev", "validation"))
    ap.add_argument("--distances", default="1,2,3,5")
    ap.add_argument("--per-distance", type=int, default=3)
    ap.add_argument("--recentre", type=float, default=StagedConfig().lookback.recentre,
                    help="lookback.recentre (0: the window stays where the search put it)")
    args = ap.parse_args()
    base = split_seed(args.split, 7000)
    rows = []
    for k, d in enumerate(float(v) for v in args.distances.split(",")):
        for j in range(args.per_distance):
            row = measure(d, base + 100 * k + j, [2, 1, 3], args.recentre)
            print(json.dumps(row if row else {"distance": d, "seed": base + 100 * k + j,
                                              "opened": False}), flush=True)
            if row:
                rows.append(row)
    for d in sorted({r["distance"] for r in rows}):
        rs = [r for r in rows if r["distance"] == d]
        print(f"{args.split} {d:g} m ({len(rs)} sessions): start "
              f"{np.median([r['start'] for r in rs]):.1f} px, path "
              f"{np.median([r['path'] for r in rs]):.1f} px, centre "
              f"{np.median([r['centre'] for r in rs]):.1f} px "
              f"({np.median([r['centre_r'] for r in rs]):.2f} r_c)")


if __name__ == "__main__":
    main()
