"""The quick MBC bench's 36 clips, rendered once into the tuning cache and decoded from it.

``vbc bench --modality mbc --quick --split dev`` renders every clip again on each run (most
of its time on a shared machine); this decodes the same clips (``clip_specs`` of the split's
three shortest messages x 1, 3, 5 m x nominal, dim x 0, 2 passers-by), with the same
``decode_clip`` and the same scores (the grammar parser reads exactly the messages sent), from
grey frames rendered once into ``vbc_bench.tuning``'s cache. One line per clip, then totals:

    python examples/quick_cached.py staged [kN | S:kN ...] [--split dev] [--seed S ...]
        [--out F.json]

``--seed`` draws other scene layouts of the same split (``split_seed(split, S)``: the clip
seeds are ``S + 1000 * message + k``, so seeds 10000, 20000, ... never share a scene with the
default 0, and dev ones stay below the validation base). Several seeds run one after the other;
clips are then named ``S:kN``. The first run of a new seed renders its 36 clips (minutes).
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Iterator
from typing import Any

import cv2
from vbc_bench.mbc import (
    QUICK_DISTANCES,
    clip_label,
    clip_specs,
    decode_clip,
    score_clip,
    score_parsed,
)
from vbc_bench.mbc import _sent_texts as sent_texts
from vbc_bench.tuning import _load as load_clip
from vbc_bench.tuning import _source_digest as source_digest
from vbc_bench.tuning import default_cache

from vbc_core.bench_messages import bench_messages, split_seed
from vbc_core.grammar_files import resolve_grammar
from vbc_core.lvu import Toggle

SCENE_KEYS = ("arm", "background", "distractor_near_fraction", "distractor_front_fraction",
              "robots", "azimuth_deg", "elevation_deg", "speed_scale", "retime")
"""The scene factors each row shows, to sort failures by kind."""


def quick_plan(split: str) -> tuple[Any, list, dict[str, list[str]]]:
    """The default grammar, the split's three shortest bench messages (the quick bench's)
    and the texts each one sends."""
    grammar = resolve_grammar(None)
    msgs = sorted(bench_messages(grammar, split), key=lambda m: len(m[1]))[:3]
    sent = sent_texts(grammar, msgs)
    assert sent is not None
    return grammar, msgs, sent


def cached_clips(msgs: list, split: str, clips: list[str],
                 seed: int = 0) -> Iterator[tuple[dict, Any, Any]]:
    """(spec, frames, truth) of each quick clip (all, or those numbered ``clips``: "k1"... or
    "S:k1" for scene seed S), rendered into the tuning cache the first time."""
    want = set()
    for k in clips:
        s, _, num = k.rpartition(":")
        if not s or int(s) == seed:
            want.add(int(num.lstrip("k")))
    if clips and not want:
        return
    for spec in clip_specs(msgs, QUICK_DISTANCES, split_seed(split, seed)):
        if want and spec["k"] not in want:
            continue
        frames, truth = load_clip(spec, default_cache(), source_digest())
        yield spec, frames, truth


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("decoder", choices=("staged",),
                    help="the MBC decoder (staged, the only one: the legacy one was "
                         "removed, docs/decoder.md)")
    ap.add_argument("clips", nargs="*", help="clip numbers (k1..k36) to run; all by default")
    ap.add_argument("--split", default="dev", choices=("dev", "validation"))
    ap.add_argument("--seed", type=int, nargs="+", default=[0],
                    help="scene seeds of the split (default 0: the bench's quick clips)")
    ap.add_argument("--out")
    a = ap.parse_args()
    cv2.setNumThreads(1)
    grammar, msgs, sent = quick_plan(a.split)
    rows = []
    clips = ((seed, *clip) for seed in a.seed
             for clip in cached_clips(msgs, a.split, a.clips, seed))
    for seed, spec, frames, truth in clips:
        c0 = time.process_time()
        res = decode_clip(frames, None, a.decoder)
        cpu = time.process_time() - c0
        sc = score_clip(truth, res["events"])
        sc.update(score_parsed(grammar, sent[spec["name"]], res["events"]))
        opens = [e.info for e in res["events"] if isinstance(e, Toggle) and e.info.get("opens")]
        scene = spec.get("scene", {})
        row = {"k": spec["k"] if seed == 0 else f"{seed}:k{spec['k']}", "clip": clip_label(spec),
               "cpu_s": round(cpu, 2),
               "scene": {key: scene.get(key) for key in SCENE_KEYS},
               "opened_at": [[round(o.get("d_px", 0.0), 1), *(round(v) for v in
                                                             o["roi_centre_px"])] for o in opens],
               **{key: sc[key] for key in ("parsed_ok", "wrong_messages", "opened", "decoded",
                                           "expected")}}
        rows.append(row)
        print(json.dumps(row), flush=True)

    def parsed(rs: list[dict]) -> str:
        return f"{sum(r['parsed_ok'] for r in rs)}/{len(rs)}"

    clean = [r for r in rows if "distractors=0" in r["clip"]]
    busy = [r for r in rows if "distractors=2" in r["clip"]]
    total = {"split": a.split, "seeds": a.seed, "decoder": a.decoder, "parsed": parsed(rows),
             "clean": parsed(clean), "passers_by": parsed(busy),
             "wrong_messages": sum(len(r["wrong_messages"]) for r in rows)}
    print(json.dumps(total))
    if a.out:
        with open(a.out, "w") as fh:
            json.dump({"total": total, "clips": rows}, fh, indent=1, default=str)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
