"""Sweep the staged decoder's calibration and stroke reader over sender timing (no pixels).

``python examples/timing_sweep.py [--per-condition 2] [--sessions]``

Synthetic strokes (``vbc_mbc.stages.synthetic``: the real encoder and sender timing, a
pinhole camera of 640 px / 60 deg, pixel noise, strokes cut at rests) over every combination
of speed scale (0.6-1.25x), servo lag (0-0.2 s), corner rests (the protocol's dwell only, a
re-timing controller's 0.1-0.3 s, or a long 0.3-0.6 s), blended reversals, and distance 1 m
(tool point noise 0.2 px) or 5 m (0.2 and 0.4 px); messages of 1-6 symbols of 1-9 LVU drawn
per session (dev seeds only). Each session is read twice: the cross as ``session_strokes``
gives it to the reader's tests (``reader``: the first seven strokes, rounded corners cut)
and as the pipeline takes it (``lookback``: ``find_cross`` over the strokes, a mended cross
allowed). Prints one JSON line per (path, outcome) total, per refusal reason and per factor,
then with ``--sessions`` one per session not read exactly on either path.
"""

from __future__ import annotations

import argparse
import itertools
import json
import re
from collections import Counter
from typing import Any

import numpy as np

SCALES = (0.6, 0.8, 1.0, 1.1, 1.25)
LAGS = (0.0, 0.1, 0.15, 0.2)
RESTS = ("dwell", "retime", "long")
BLENDS = (False, True)
VIEWS = ((1.0, 0.2), (5.0, 0.2), (5.0, 0.4))


def specs(per_condition: int) -> list[dict[str, Any]]:
    out = []
    for n, (scale, lag, rest, blend, (dist, noise)) in enumerate(
            itertools.product(SCALES, LAGS, RESTS, BLENDS, VIEWS)):
        for k in range(per_condition):
            seed = 7000 + per_condition * n + k
            rng = np.random.default_rng(seed)
            lvus = [int(v) for v in rng.integers(1, 10, int(rng.integers(1, 7)))]
            out.append({"scale": scale, "lag": lag, "rest": rest, "blend": blend,
                        "distance": dist, "noise": noise, "seed": seed, "lvus": lvus,
                        "azimuth": float(rng.uniform(-40, 40)),
                        "elevation": float(rng.uniform(-20, 20)),
                        "roll": float(rng.uniform(-5, 5))})
    return out


def _read(cal, strokes, protocol) -> dict[str, Any]:
    """Read ``strokes`` after a cross calibrated as ``cal``."""
    from vbc_mbc.stages.reader import StrokeReader

    from vbc_core.lvu import Gap, Symbol

    reader = StrokeReader(cal, protocol)
    events = [e for s in strokes for e in reader.update(s)] + reader.finish()
    return {"read": [e.lvu for e in events if isinstance(e, Symbol)],
            "confidence": [round(e.confidence, 3) for e in events if isinstance(e, Symbol)],
            "residual": round(cal.residual, 3),
            "gaps": [e.reason for e in events if isinstance(e, Gap)],
            "closed": bool(reader.closed)}


def run(spec: dict[str, Any]) -> dict[str, Any]:
    from vbc_mbc.params import MotionParams
    from vbc_mbc.stages.calibration import calibrate_cross
    from vbc_mbc.stages.config import StagedConfig
    from vbc_mbc.stages.lookback import end_offset_frames, find_cross, replay_params
    from vbc_mbc.stages.synthetic import Sender, View, opening_cross, session_path, strokes_of
    from vbc_mbc.stages.types import CrossCandidate
    from vbc_mbc.timing import SenderTiming

    p = MotionParams()
    rests = {"dwell": (0.0, 0.0), "retime": (0.1, 0.3), "long": (0.3, 0.6)}
    retime = spec["rest"] != "dwell"
    timing = SenderTiming(spec["scale"], retime, spec["seed"],
                          corner_rest=rests[spec["rest"]])
    sender = Sender(timing, lag=spec["lag"], blend=spec["blend"])
    view = View(spec["distance"], spec["azimuth"], spec["elevation"], spec["roll"],
                noise_px=spec["noise"])
    path = session_path(spec["lvus"], sender, p)
    strokes = strokes_of(path, view, spec["seed"])
    rec = dict(spec)
    why: list[str] = []
    cross, after = opening_cross(strokes, path)
    cal = calibrate_cross(cross, p, why=why)
    rec["reader"] = _read(cal, after, p) if cal is not None else {"refused": why[0]}
    # The pipeline's way: the cross found among the strokes near where the search saw it end.
    t_cross = max(s.t1 for s in path.segments if s.kind == "tc_open")
    dt = 1.0 / view.fps
    ends = [k for k, s in enumerate(strokes) if s.t_end <= t_cross + 2 * dt]
    cfg = StagedConfig()
    if not ends:
        rec["lookback"] = {"refused": "no stroke ends in the cross"}
    else:
        cand = CrossCandidate(centre=view.at, d=float(np.median([s.chord for s in strokes[:7]])),
                              strokes=tuple((s.frame_start, s.frame_end)
                                            for s in strokes[:ends[-1] + 1]), size=6.0)
        cut, at, n = find_cross(strokes, cand, replay_params(cfg), end_offset_frames(cfg, dt))
        if at is None:
            rec["lookback"] = {"refused": "find_cross: no cross"}
        else:
            why = []
            cal = calibrate_cross(cut[at:at + n], p, cfg.reader.calibration, why=why)
            rec["lookback"] = (_read(cal, cut[at + n:], p) if cal is not None
                               else {"refused": why[0]})
    for key in ("reader", "lookback"):
        r = rec[key]
        if "refused" in r:
            r["outcome"] = "refused"
        elif r["read"] == spec["lvus"] and not r["gaps"]:
            r["outcome"] = "exact"
        elif _subseq(r["read"], spec["lvus"]) and r["gaps"]:
            r["outcome"] = "gap"
        else:
            r["outcome"] = "WRONG"
    return rec


def _subseq(read: list[int], sent: list[int]) -> bool:
    it = iter(sent)
    return all(any(k == s for s in it) for k in read)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-condition", type=int, default=1)
    ap.add_argument("--sessions", action="store_true")
    args = ap.parse_args()
    recs = [run(s) for s in specs(args.per_condition)]
    for key in ("reader", "lookback"):
        outcomes = Counter(r[key]["outcome"] for r in recs)
        print(json.dumps({"path": key, "sessions": len(recs), **outcomes}))
        reasons = Counter(re.sub(r"[\d.]+", "N", r[key]["refused"]) for r in recs
                          if "refused" in r[key])
        for why, n in reasons.most_common():
            print(json.dumps({"path": key, "refused": why, "n": n}))
        for factor in ("scale", "lag", "rest", "blend", "distance", "noise"):
            rows: dict[Any, Counter] = {}
            for r in recs:
                rows.setdefault(r[factor], Counter())[r[key]["outcome"]] += 1
            for value, c in rows.items():
                print(json.dumps({"path": key, "by": factor, "value": value, **c}))
    if args.sessions:
        for r in recs:
            if r["reader"]["outcome"] != "exact" or r["lookback"]["outcome"] != "exact":
                print(json.dumps(r))


if __name__ == "__main__":
    main()
