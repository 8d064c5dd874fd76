"""Two senders in view on the dev split, many scenes: the bench's two-sender row, wider.

``vbc bench --modality mbc --quick --split dev`` runs three two-sender scenes
(``vbc_bench.mbc.two_senders``: each message with the next one's as the second sender, the
first's distance cycling through 1, 3, 5 m, nominal/dim and no/two passers-by alternating).
This runs the same scenes (``two_sender_specs``, ``score_senders``) for the dev split's six
shortest messages on several scene seeds (``split_seed("dev", S)``, S = 0, 10000, 20000, 30000
by default: 24 scenes), decoded by ``vbc decode``'s coordinator (``--max-senders 4``). Grey
frames are rendered once into ``~/.cache/vbc/two/`` (keyed by the scene and the simulator's
source digest, as ``vbc_bench.tuning``'s clip cache), so reruns decode only.

One JSON line per scene: each true sender (its window centre, distance, the sender id matched
to it and whether its session read exactly), each sender id the decoder reported (its first
opening's centre and d, its sessions, symbols and messages, and the true sender it was matched
to, or none), the wrong messages; then the totals:

    python examples/two_senders_dev.py staged [--seed S ...] [--messages N]
        [--scene S:k ...] [--out F.json]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from vbc_bench.mbc import QUICK_DISTANCES, score_senders, two_sender_specs
from vbc_bench.mbc import _sent_texts as sent_texts
from vbc_bench.tuning import FPS, default_cache, load_frames, store_frames
from vbc_bench.tuning import _source_digest as source_digest
from vbc_mbc.encoder import encode
from vbc_mbc.params import MotionParams
from vbc_mbc.senders import coordinated_staged

from vbc_core.bench_messages import bench_messages, split_seed
from vbc_core.grammar.parser import read_messages
from vbc_core.grammar_files import resolve_grammar
from vbc_core.lvu import SignalLost, Symbol, Toggle


def cache_folder() -> Path:
    return default_cache().parent / "two"


def scene_key(spec: dict, digest: str) -> str:
    what = {k: spec[k] for k in ("lvus", "distance", "lighting", "distractors", "seed")}
    what.update(fps=FPS, motion=MotionParams().to_dict(), code=digest)
    return hashlib.sha256(json.dumps(what, sort_keys=True).encode()).hexdigest()[:24]


def load_scene(spec: dict, digest: str) -> tuple[np.ndarray, list[float], list[dict]]:
    """Grey frames, times and the true senders of one two-sender scene (the bench's
    ``two_senders`` scene), rendered into the cache the first time."""
    from vbc_sim import Scene, SenderSpec

    folder, key = cache_folder(), scene_key(spec, digest)
    cached = load_frames(folder, key)
    if cached is None:
        motion = MotionParams()
        first, second = (encode(lv, motion) for lv in spec["lvus"])
        scene = Scene(first, distance=spec["distance"], lighting=spec["lighting"], fps=FPS,
                      distractors=spec["distractors"], seed=spec["seed"],
                      also=[SenderSpec(second)])
        truth = scene.ground_truth().senders
        grey, times = [], []
        for _i, t, frame in scene.frames():
            grey.append(cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY))
            times.append(float(t))
        store_frames(folder, key, np.stack(grey), {"t": times, "truth": truth})
        cached = load_frames(folder, key)  # as every later run reads it (JSON's types)
    if cached is None:
        raise OSError(f"scene {key} is not in {folder} after rendering it")
    frames, info = cached
    return frames, info["t"], info["truth"]


def describe(events: list[Any], grammar: Any, owner: dict[str, int]) -> dict[str, dict]:
    """Per sender id: its openings (frame, centre, d), closes, losses, symbols, messages."""
    out: dict[str, dict] = {}
    for e in events:
        sid = getattr(e, "sender", "") or ""
        row = out.setdefault(sid, {"opens": [], "closes": 0, "lost": [], "symbols": []})
        if isinstance(e, Toggle) and e.info.get("opens"):
            c = e.info.get("roi_centre_px") or (float("nan"), float("nan"))
            row["opens"].append([e.frame, round(float(c[0])), round(float(c[1])),
                                 round(float(e.info.get("d_px") or 0.0), 1)])
        elif isinstance(e, Toggle):
            row["closes"] += 1
        elif isinstance(e, SignalLost):
            row["lost"].append(e.reason)
        elif isinstance(e, Symbol):
            row["symbols"].append(e.lvu)
    for sid, row in out.items():
        evs = [e for e in events if (getattr(e, "sender", "") or "") == sid]
        row["messages"] = [m.text for m in read_messages(grammar, evs, channel="mbc")]
        row["truth"] = owner.get(sid)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("decoder", choices=("staged",))
    ap.add_argument("--seed", type=int, nargs="+", default=[0, 10000, 20000, 30000])
    ap.add_argument("--messages", type=int, default=6,
                    help="the dev split's N shortest messages (default 6)")
    ap.add_argument("--scene", nargs="*", default=[], help="only these scenes (S:k)")
    ap.add_argument("--out")
    a = ap.parse_args()
    cv2.setNumThreads(1)
    grammar = resolve_grammar(None)
    msgs = sorted(bench_messages(grammar, "dev"), key=lambda m: len(m[1]))[:a.messages]
    texts = sent_texts(grammar, msgs)
    assert texts is not None
    digest = source_digest()
    rows = []
    for seed in a.seed:
        for spec in two_sender_specs(msgs, QUICK_DISTANCES, split_seed("dev", seed)):
            name = f"{seed}:k{spec['k']}"
            if a.scene and name not in a.scene:
                continue
            grey, times, truth = load_scene(spec, digest)
            dec = coordinated_staged(None, max_senders=4)
            events: list[Any] = []
            c0 = time.process_time()
            for i, t in enumerate(times):
                events += dec.process(np.asarray(grey[i]), t, i)
            events += dec.finish()
            cpu = time.process_time() - c0
            sent = {i: texts[n] for i, n in enumerate(spec["names"])}
            sc = score_senders(truth, events, grammar, sent)
            owner = {r["sender"]: i for i, r in enumerate(sc["senders"]) if r["sender"]}
            row = {"scene": name, "messages": spec["names"], "distance": spec["distance"],
                   "lighting": spec["lighting"], "distractors": spec["distractors"],
                   "cpu_s": round(cpu, 1), "both_ok": sc["both_ok"],
                   "wrong": sc["wrong_messages"],
                   "truth": [{"window": [round(v) for v in tr["window_px"][:2]],
                              "distance": round(tr["distance"], 2),
                              "px_per_m": round(tr["px_per_m"], 1),
                              "id": r["sender"], "ok": r["message_ok"]}
                             for tr, r in zip(truth, sc["senders"], strict=True)],
                   "ids": describe(events, grammar, owner)}
            rows.append(row)
            print(json.dumps(row), flush=True)
    total = {"split": "dev", "seeds": a.seed, "decoder": a.decoder, "scenes": len(rows),
             "both_exact": sum(r["both_ok"] for r in rows),
             "wrong_messages": sum(r["wrong"] for r in rows)}
    print(json.dumps(total))
    if a.out:
        Path(a.out).write_text(json.dumps({"total": total, "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
