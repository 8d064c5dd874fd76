"""Two senders in view on the dev split, many scenes: the bench's two-sender row, wider.

``vbc bench --modality mbc --quick --split dev`` runs three two-sender scenes
(``vbc_bench.mbc.two_senders``: each message with the next one's as the second sender, the
first's distance cycling through 1, 3, 5 m, nominal/dim and no/two passers-by alternating).
This runs the same scenes (``two_sender_specs``, ``score_senders``) for the dev split's six
shortest messages on several scene seeds (``split_seed("dev", S)``, S = 0, 10000, 20000, 30000
by default: 24 scenes), decoded by ``vbc decode``'s coordinator (``--max-senders 4``). Grey
frames are rendered once into ``~/.cache/vbc/two/`` (keyed by the scene and the simulator's
source digest, as ``vbc_bench.tuning``'s clip cache), so reruns decode only.

``--designed`` adds the scenes of :data:`DESIGNED` (named ``x:kJ``, dev scene seeds
``DESIGNED_SEED + J``, below the validation base): distance pairs and placements the
bench's cycle draws rarely, e.g. a 1 m first sender with a 3 m second one, dim pairs, and
a second sender standing partly behind the first one's arm.

One JSON line per scene: each true sender (its window centre, distance, the sender id matched
to it and whether its session read exactly), each sender id the decoder reported (its first
opening's centre and d, its sessions, symbols and messages, and the true sender it was matched
to, or none), the wrong messages; then the totals:

    python examples/two_senders_dev.py staged [--seed S ...] [--messages N]
        [--scene S:k ...] [--designed] [--out F.json]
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

#: Dev scene seeds of the designed scenes: ``two_sender_specs`` uses ``base + 500000 + k``
#: for bases up to 90000, and validation starts at 1_000_000.
DESIGNED_SEED = 700_000

#: The designed scenes: (first distance m, lighting, passers-by, second distance m, where
#: the second stands: "drawn" by the simulator, or "behind" the first one's arm, which
#: runs to the lower right of its window).
DESIGNED: tuple[tuple[float, str, int, float, str], ...] = (
    (1.0, "nominal", 0, 3.0, "drawn"),
    (1.0, "dim", 0, 3.0, "drawn"),
    (1.0, "nominal", 2, 2.8, "drawn"),
    (1.0, "dim", 2, 3.0, "drawn"),
    (1.0, "nominal", 0, 2.0, "drawn"),
    (3.0, "dim", 0, 3.0, "drawn"),
    (3.0, "dim", 2, 2.8, "drawn"),
    (2.0, "nominal", 2, 4.0, "drawn"),
    (5.0, "nominal", 0, 1.0, "drawn"),
    (4.0, "dim", 0, 2.5, "drawn"),
    (3.0, "nominal", 0, 4.5, "behind"),
    (2.0, "dim", 0, 4.0, "behind"),
    (1.5, "nominal", 2, 3.5, "behind"),
    (3.0, "dim", 2, 5.0, "behind"),
)

#: Where a "behind" second sender's window stands from the first one's, in the first's
#: plane (m, right and down): under its forearm.
BEHIND_M = (0.3, 0.12)


def designed_specs(msgs: list) -> list[dict]:
    """The :data:`DESIGNED` scenes as ``two_sender_specs`` rows (plus ``second``)."""
    out = []
    for j, (d1, light, people, d2, where) in enumerate(DESIGNED):
        a, b = msgs[j % len(msgs)], msgs[(j + 1) % len(msgs)]
        out.append({"k": j, "names": [a[0], b[0]], "lvus": [list(a[1]), list(b[1])],
                    "distance": d1, "lighting": light, "distractors": people,
                    "seed": DESIGNED_SEED + j, "second": {"distance": d2, "where": where}})
    return out


def cache_folder() -> Path:
    return default_cache().parent / "two"


def scene_key(spec: dict, digest: str) -> str:
    what = {k: spec[k] for k in ("lvus", "distance", "lighting", "distractors", "seed")}
    if "second" in spec:  # (the bench's scenes keep their keys)
        what["second"] = spec["second"]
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
        common = dict(distance=spec["distance"], lighting=spec["lighting"], fps=FPS,
                      distractors=spec["distractors"], seed=spec["seed"])
        other = SenderSpec(second)
        if "second" in spec:
            window = None
            if spec["second"]["where"] == "behind":
                alone = Scene(first, **common)  # the first sender's window, as placed
                (u, v), ppm = alone.window_px, alone.px_per_m
                window = (u + BEHIND_M[0] * ppm, v + BEHIND_M[1] * ppm)
            other = SenderSpec(second, window_px=window, distance=spec["second"]["distance"])
        scene = Scene(first, also=[other], **common)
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
    ap.add_argument("--designed", action="store_true",
                    help="also the designed scenes (x:kJ, DESIGNED)")
    ap.add_argument("--out")
    a = ap.parse_args()
    cv2.setNumThreads(1)
    grammar = resolve_grammar(None)
    msgs = sorted(bench_messages(grammar, "dev"), key=lambda m: len(m[1]))[:a.messages]
    texts = sent_texts(grammar, msgs)
    assert texts is not None
    digest = source_digest()
    rows = []
    runs = [(f"{seed}:k", spec) for seed in a.seed
            for spec in two_sender_specs(msgs, QUICK_DISTANCES, split_seed("dev", seed))]
    if a.designed:
        runs += [("x:k", spec) for spec in designed_specs(msgs)]
    for prefix, spec in runs:
        name = f"{prefix}{spec['k']}"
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
