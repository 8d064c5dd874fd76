"""How far MBC readings lie from their whole counts, right symbols against misreads: the
measurement that chose the parser's ``max_offset`` (docs/protocol.md, section 6).

On the quick bench's cached dev clips (``examples/quick_cached.py``), each decoded symbol is
matched to the true shift it overlaps most (``vbc_bench.mbc.match_symbols``); its offset is
``|raw - lvu|`` (0 for a 1 read below 1: no count lies there). Printed as JSON lines: per
clip, whether the parser read the messages sent and the farthest offset in it; then totals:
the offsets of right and misread symbols, and how many clips read right a threshold refuses.

    python examples/offset_distribution.py staged [kN ...] [--split dev]
"""

from __future__ import annotations

import argparse
import json

import cv2
from quick_cached import cached_clips, quick_plan  # this folder (run as a script)
from vbc_bench.mbc import clip_label, decode_clip, match_symbols, score_parsed

from vbc_core.lvu import Symbol

THRESHOLDS = (0.3, 0.35, 0.4, 0.45)


def offset(s: Symbol) -> float:
    raw = float(s.raw if s.raw is not None else s.lvu)
    return 0.0 if s.lvu == 1 and raw < 1.0 else abs(raw - s.lvu)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("decoder", choices=("staged",))
    ap.add_argument("clips", nargs="*", help="clip numbers (k1..k36) to run; all by default")
    ap.add_argument("--split", default="dev", choices=("dev", "validation"))
    a = ap.parse_args()
    cv2.setNumThreads(1)
    grammar, msgs, sent = quick_plan(a.split)
    right: list[float] = []
    wrong: list[float] = []
    read_right: list[float] = []  # the farthest offset of each clip read right
    for spec, frames, truth in cached_clips(msgs, a.split, a.clips):
        events = decode_clip(frames, None, a.decoder)["events"]
        symbols = [e for e in events if isinstance(e, Symbol)]
        for t, s in zip(truth, match_symbols(truth, symbols), strict=True):
            if s is not None:
                (right if s.lvu == t["lvu"] else wrong).append(round(offset(s), 3))
        ok = bool(score_parsed(grammar, sent[spec["name"]], events)["parsed_ok"])
        far = max((offset(s) for s in symbols), default=0.0)
        if ok:
            read_right.append(far)
        print(json.dumps({"k": spec["k"], "clip": clip_label(spec), "parsed_ok": ok,
                          "farthest": round(far, 3)}), flush=True)
    print(json.dumps({
        "split": a.split, "decoder": a.decoder, "right_symbols": len(right),
        "farthest_right": max(right, default=0.0),
        "misread_offsets": sorted(wrong, reverse=True), "clips_read_right": len(read_right),
        "refused_by": {str(x): sum(f > x for f in read_right) for x in THRESHOLDS}}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
