"""Read synthetic MBC sessions with the staged decoder's calibration and stroke reader.

``python examples/reader_bench.py --split dev [--per-condition 2] [--sessions]``

No pixels: each session's tool strokes come from ``vbc_mbc.stages.synthetic`` (the real
encoder and sender timing, a pinhole camera of 640 px and 60 deg HFOV, pixel noise, strokes
cut at rests), and are read by ``calibrate_cross`` + ``StrokeReader`` with their default
configuration. Messages are the grammar's bench messages of the split
(``vbc_core.bench_messages``); seeds of ``validation`` start at ``VALIDATION_SEED_BASE``, so
the two splits share no seed and no message. ``validation`` is measured once, never used to
choose a parameter.

Conditions (every combination, ``--per-condition`` sessions each): distance 1-5 m; speed
scale 0.6, 0.8, 1.0, 1.25; timing ``exact`` (the protocol's, scaled), ``retime`` (a re-timing
controller), ``retime-lag`` (and a servo lag of 0.1-0.2 s), ``blend`` (no rest at reversals),
``blend-lag-rest`` (blended, lagged, a rest inside some arcs); angle ``front`` or ``oblique``
(azimuth up to 40 deg, elevation up to 20 deg, roll up to 5 deg, each side drawn). Pixel noise
is 0.1-0.4 px (drawn); ``--scales``, ``--noise`` and ``--angles`` widen the conditions past
what the reader is built for (a stress run). Prints one JSON line per summary row
(``"by"``: the factor, or
``total``), and with ``--sessions`` one per session first.
"""

from __future__ import annotations

import argparse
import difflib
import itertools
import json
import sys
from typing import Any

import numpy as np

DISTANCES = (1.0, 2.0, 3.0, 4.0, 5.0)
SCALES = (0.6, 0.8, 1.0, 1.25)
TIMINGS = ("exact", "retime", "retime-lag", "blend", "blend-lag-rest")
ANGLES = ("front", "oblique")
#: Pixel noise range (px, drawn per session) and the largest azimuth, elevation, roll (deg).
NOISE = (0.1, 0.4)
ANGLE_MAX = (40.0, 20.0, 5.0)


def specs(split: str, per_condition: int, scales: tuple[float, ...] = SCALES,
          noise: tuple[float, float] = NOISE, angles: tuple[float, float, float] = ANGLE_MAX
          ) -> list[dict[str, Any]]:
    """Every session of ``split``: its condition, seed and message."""
    from vbc_core.bench_messages import bench_messages, split_seed
    from vbc_core.grammar_files import resolve_grammar

    msgs = bench_messages(resolve_grammar(None), split)
    base = split_seed(split, 0)
    out = []
    for n, (dist, scale, timing, angle) in enumerate(
            itertools.product(DISTANCES, scales, TIMINGS, ANGLES)):
        for k in range(per_condition):
            seed = base + per_condition * n + k
            name, lvus, _ = msgs[seed % len(msgs)]
            out.append({"distance": dist, "scale": scale, "timing": timing, "angle": angle,
                        "seed": seed, "message": name, "lvus": list(lvus),
                        "noise": list(noise), "angle_max": list(angles)})
    return out


def run(spec: dict[str, Any]) -> dict[str, Any]:
    """Synthesise and read one session; a JSON-friendly record."""
    from vbc_mbc.params import MotionParams
    from vbc_mbc.stages.calibration import calibrate_cross
    from vbc_mbc.stages.reader import StrokeReader
    from vbc_mbc.stages.synthetic import Sender, View, session_strokes
    from vbc_mbc.timing import SenderTiming

    from vbc_core.lvu import Gap, Symbol

    rng = np.random.default_rng(spec["seed"])
    timing = spec["timing"]
    retime = timing != "exact" and timing != "blend"
    lvus = spec["lvus"]
    rest_in = tuple(int(i) for i in rng.choice(len(lvus), size=min(2, len(lvus)),
                                               replace=False)) if "rest" in timing else ()
    sender = Sender(SenderTiming(spec["scale"], retime, spec["seed"]),
                    lag=float(rng.uniform(0.1, 0.2)) if "lag" in timing else 0.0,
                    blend=timing.startswith("blend"), rest_in=rest_in)
    if spec["angle"] == "oblique":
        az, el, roll = (float(rng.uniform(-1, 1) * m) for m in spec["angle_max"])
    else:
        az = el = roll = 0.0
    at = (float(rng.uniform(200, 440)), float(rng.uniform(160, 320)))
    view = View(spec["distance"], az, el, roll, at=at, noise_px=float(rng.uniform(*spec["noise"])))
    p = MotionParams()
    cross, rest = session_strokes(lvus, sender, view, spec["seed"])
    rec = dict(spec, azimuth=az, elevation=el, roll=roll, noise_px=view.noise_px)
    why: list[str] = []
    cal = calibrate_cross(cross, p, why=why)
    if cal is None:
        return dict(rec, calibrated=False, why=why[0], read=[], raw=[], gaps=0, closed=False,
                    correct=0, wrong=0, confident_wrong=0, exact=False)
    reader = StrokeReader(cal, p)
    events = []
    for s in rest:
        events += reader.update(s)
    events += reader.finish()
    syms = [e for e in events if isinstance(e, Symbol)]
    read = [e.lvu for e in syms]
    sm = difflib.SequenceMatcher(a=lvus, b=read, autojunk=False)
    matched = {j + t for a, j, size in sm.get_matching_blocks() for t in range(size)}
    wrong = [syms[j] for j in range(len(syms)) if j not in matched]
    gaps = [e.reason for e in events if isinstance(e, Gap)]
    return dict(rec, calibrated=True, pace=round(cal.clock.pace, 3), read=read,
                raw=[round(float(e.raw), 3) for e in syms],
                confidence=[round(e.confidence, 3) for e in syms], gaps=len(gaps),
                gap_reasons=gaps, closed=reader.closed, correct=len(matched),
                wrong=len(wrong), confident_wrong=sum(e.confidence >= 0.5 for e in wrong),
                exact=read == lvus and not gaps and reader.closed)


def summarise(rows: list[dict[str, Any]], split: str) -> list[dict[str, Any]]:
    def row(by: str, value: Any, sel: list[dict[str, Any]]) -> dict[str, Any]:
        sent = sum(len(r["lvus"]) for r in sel)
        return {"split": split, "noise": sel[0]["noise"], "angle_max": sel[0]["angle_max"],
                "by": by, "value": value, "sessions": len(sel),
                "exact_sessions": sum(r["exact"] for r in sel),
                "exact_session_rate": round(sum(r["exact"] for r in sel) / len(sel), 4),
                "symbols": sent, "exact_symbol_rate": round(
                    sum(r["correct"] for r in sel) / sent, 4) if sent else None,
                "wrong_symbols": sum(r["wrong"] for r in sel),
                "confident_wrong": sum(r["confident_wrong"] for r in sel),
                "gaps": sum(r["gaps"] for r in sel),
                "not_calibrated": sum(not r["calibrated"] for r in sel),
                "not_closed": sum(not r["closed"] for r in sel)}

    out = []
    for by in ("distance", "scale", "timing", "angle"):
        for value in dict.fromkeys(r[by] for r in rows):
            out.append(row(by, value, [r for r in rows if r[by] == value]))
    out.append(row("total", None, rows))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--split", choices=("dev", "validation"), default="dev")
    ap.add_argument("--per-condition", type=int, default=1)
    ap.add_argument("--sessions", action="store_true", help="also one JSON line per session")
    ap.add_argument("--scales", default=",".join(map(str, SCALES)),
                    help="speed scales, comma-separated (default: %(default)s)")
    ap.add_argument("--noise", default=",".join(map(str, NOISE)),
                    help="pixel noise range LO,HI in px (default: %(default)s)")
    ap.add_argument("--angles", default=",".join(map(str, ANGLE_MAX)),
                    help="largest azimuth,elevation,roll in deg (default: %(default)s)")
    args = ap.parse_args(argv)
    try:
        scales = tuple(float(x) for x in args.scales.split(","))
        lo, hi = (float(x) for x in args.noise.split(","))
        az, el, roll = (float(x) for x in args.angles.split(","))
    except ValueError:
        print("reader_bench: --scales, --noise LO,HI and --angles AZ,EL,ROLL take numbers",
              file=sys.stderr)
        return 2
    if args.per_condition < 1:
        print("reader_bench: --per-condition must be >= 1", file=sys.stderr)
        return 2
    rows = [run(s) for s in specs(args.split, args.per_condition, scales, (lo, hi),
                                  (az, el, roll))]
    if args.sessions:
        for r in rows:
            print(json.dumps(r))
    for s in summarise(rows, args.split):
        print(json.dumps(s))
    return 0


if __name__ == "__main__":
    sys.exit(main())
