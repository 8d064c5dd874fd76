"""Score the mbc defaults, or a ``vbc tune --out`` file, on the first N clips of a split.

    python examples/tune_check.py validation 24 [best.toml] [--cache DIR]

The clips are the ones ``vbc tune`` would decode (``vbc_mbc.tuning.subset``: stratified by
condition), rendered into the cache if missing, and scored as ``vbc tune`` scores a trial.
Unlike ``vbc tune`` it takes the validation split: it measures, it chooses nothing. Prints one
JSON line.
"""

from __future__ import annotations

import argparse
import json
import time
import tomllib

from vbc_mbc.tuning import evaluate, prepare

from vbc_core.grammar_files import resolve_grammar
from vbc_core.tune import score


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("split", choices=["dev", "validation"])
    ap.add_argument("clips", type=int)
    ap.add_argument("config", nargs="?", help="a TOML file with a [decoder] table")
    ap.add_argument("--cache", help="rendered clips (default ~/.cache/vbc/clips)")
    ap.add_argument("--jobs", type=int, default=2, help="processes rendering missing clips")
    args = ap.parse_args()
    g = resolve_grammar(None)
    prepare(split=args.split, clips=args.clips, grammar=g, cache=args.cache, jobs=args.jobs)
    config = {}
    if args.config:
        with open(args.config, "rb") as fh:
            config = tomllib.load(fh).get("decoder", {})
    t0 = time.time()
    res = list(evaluate(config=config, split=args.split, clips=args.clips, grammar=g,
                        cache=args.cache))
    print(json.dumps({"split": args.split, "clips": len(res),
                      "config": args.config or "defaults",
                      "score": round(score(res, len(res)), 3), "ok": sum(r.ok for r in res),
                      "wrong": sum(r.wrong for r in res),
                      "precision": round(sum(r.precision for r in res) / len(res), 4),
                      "not_read": [r.label for r in res if not r.ok],
                      "seconds": round(time.time() - t0)}))


if __name__ == "__main__":
    main()
