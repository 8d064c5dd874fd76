"""Decode MBC sessions from senders that do not keep the protocol's timing.

``python examples/timing_bench.py --split dev --jobs 2 --out dev.json``

Every clip is a default-grammar session encoded by ``vbc_mbc.encoder``, executed by a
sender timed by ``vbc_mbc.timing.SenderTiming`` (a speed scale, with or without a
re-timing controller), rendered by ``vbc_sim`` and decoded by the staged MBC decoder with
its default configuration (or ``--config``'s tables), its events read by the grammar parser
as ``vbc decode`` does.

Splits (docs/decoder.md, "Sender timing", the legacy decoder's log): ``dev`` (seeds 100-119,
messages M04, M05, M07, M08, M09, M12 of ``vbc_core.bench_messages``) is where parameters
may be chosen;
``validation`` (seeds 500-519, seven other messages) is measured once, at the end. Each of
the ten conditions (speed scale 0.6, 0.74, 1.0, 1.18, 1.25, re-timing off and on) gets
``--per-condition`` clips; clip k of condition c uses seed ``base + (n c + k) % 20``, which
sets its distance (1-5 m: ``1 + seed % 5``), its lighting (dim when ``seed // 5`` is odd),
its message (``seed % len(messages)``) and its controller. Prints one JSON line per clip,
then a summary per condition; ``--out`` writes everything as one JSON document.

This is the timing study on plain scenes, a grid of fixed conditions. The benchmark
(``vbc bench --modality mbc``) draws a speed scale and re-timing per clip in its widened
scenes too and reports them apart (``overall.timing``, ``overall.by_factor``).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import sys
from typing import Any

SCALES = (0.6, 0.74, 1.0, 1.18, 1.25)
SPLITS: dict[str, dict[str, Any]] = {
    "dev": {"seed": 100, "messages": ("M04", "M05", "M07", "M08", "M09", "M12")},
    "validation": {"seed": 500, "messages": (
        "Atomic -> Halt",
        "Manipulation -> Open -> Container -> Nearest",
        "Manipulation -> Close -> Portal -> Nearest",
        "Manipulation -> Activate -> HeldR",
        "Perception -> Track -> Tool -> Nearest -> IntegerD -> 3",
        "Execute -> SetRegister -> Agent -> Nearest -> Register -> 2",
        "Manipulation -> Handling -> Container -> Nearest",
    )},
}


def _messages(split: str) -> list[tuple[str, str]]:
    from vbc_core.bench_messages import DEFAULT_SET

    names = dict(DEFAULT_SET)
    return [(m, names[m]) if m in names else (f"V{i + 1:02d}", m)
            for i, m in enumerate(SPLITS[split]["messages"])]


def specs(split: str, per_condition: int) -> list[dict[str, Any]]:
    """Every clip of ``split``: condition, seed, distance, lighting, message."""
    msgs = _messages(split)
    base = SPLITS[split]["seed"]
    out = []
    for retime in (False, True):
        for scale in SCALES:
            c = len(out) // per_condition
            for k in range(per_condition):
                seed = base + (per_condition * c + k) % 20
                name, text = msgs[seed % len(msgs)]
                out.append({"speed_scale": scale, "retime": retime, "seed": seed,
                            "distance": float(1 + seed % 5),
                            "lighting": "dim" if (seed // 5) % 2 else "nominal",
                            "message": name, "text": text})
    return out


def run_clip(spec: dict[str, Any], config: dict[str, Any] | None = None,
             decoder: str = "staged") -> dict[str, Any]:
    """Render, decode and score one clip; a JSON-friendly record."""
    import cv2

    cv2.setNumThreads(1)
    from vbc_bench.mbc import decode_clip, score_clip, score_parsed
    from vbc_mbc.encoder import encode
    from vbc_mbc.stages.config import StagedConfig
    from vbc_mbc.timing import SenderTiming, execute
    from vbc_sim.render import Scene

    from vbc_core.grammar import encode_session, lvus_of, parse_session
    from vbc_core.grammar_files import resolve_grammar

    g = resolve_grammar(None)
    msgs = parse_session(g, spec["text"])
    traj, ctl = execute(encode(lvus_of(encode_session(g, msgs))),
                        SenderTiming(speed_scale=spec["speed_scale"], retime=spec["retime"],
                                     seed=spec["seed"]))
    scene = Scene(traj, distance=spec["distance"], lighting=spec["lighting"],
                  seed=spec["seed"])
    truth = scene.ground_truth().shifts
    res = decode_clip(scene.frames(), StagedConfig.from_mapping(config), decoder)
    rec = dict(spec, **score_clip(truth, res["events"]),
               **score_parsed(g, [m.text() for m in msgs], res["events"]))
    rec["controller"] = {k: v for k, v in ctl.to_dict().items() if k != "corner_rest"}
    rec["gaps"] = sum(1 for e in res["events"] if type(e).__name__ == "Gap")
    return rec


def _arc_errors(rows: list[dict]) -> dict[str, float | None]:
    """Mean signed and absolute error of the raw readings of symbols decoded in place."""
    errs = [r - e for row in rows if len(row["raw"]) == len(row["expected"])
            for r, e in zip(row["raw"], row["expected"], strict=True)]
    if not errs:
        return {"raw_bias": None, "raw_mae": None}
    return {"raw_bias": round(sum(errs) / len(errs), 3),
            "raw_mae": round(sum(abs(x) for x in errs) / len(errs), 3)}


def summarise(rows: list[dict]) -> list[dict]:
    out = []
    for retime in (False, True):
        for scale in SCALES:
            sel = [r for r in rows if r["retime"] == retime and r["speed_scale"] == scale]
            if not sel:
                continue
            out.append({"speed_scale": scale, "retime": retime, "clips": len(sel),
                        "exact": sum(r["message_ok"] for r in sel),
                        "parsed": sum(r["parsed_ok"] for r in sel),
                        "wrong": sum(len(r["wrong_messages"]) for r in sel),
                        "shifts": f"{sum(r['correct'] for r in sel)}/"
                                  f"{sum(r['shifts'] for r in sel)}",
                        **_arc_errors(sel)})
    return out


def _printed(log: str) -> list[dict[str, Any]]:
    """The clip records an earlier run printed (a clip line has a seed). Lines from before
    ``correct`` was printed count a clip's symbols right in place when as many were read
    as sent."""
    rows = []
    with open(log) as fh:
        for line in fh:
            if not line.startswith("{"):
                continue
            rec = json.loads(line)
            if "seed" not in rec:
                continue
            rec.setdefault("shifts", len(rec["expected"]))
            if "correct" not in rec:
                same = len(rec["decoded"]) == len(rec["expected"])
                rec["correct"] = sum(a == b for a, b in zip(rec["decoded"], rec["expected"],
                                                            strict=False)) if same else 0
            rows.append(rec)
    return rows


def _run(args: tuple) -> dict[str, Any]:
    return run_clip(*args)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--split", choices=sorted(SPLITS), default="dev")
    ap.add_argument("--per-condition", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--config", help="decoder TOML (default: the decoder's defaults)")
    ap.add_argument("--decoder", choices=("staged",), default="staged",
                    help="the MBC decoder (staged, the only one: the legacy one was "
                         "removed, docs/decoder.md)")
    ap.add_argument("--out")
    ap.add_argument("--resume", metavar="LOG",
                    help="reuse the clips an interrupted run printed to LOG (its JSON lines)")
    args = ap.parse_args()
    config = None
    if args.config:
        import tomllib
        with open(args.config, "rb") as fh:
            config = tomllib.load(fh)
    rows = _printed(args.resume) if args.resume else []
    done = {(r["speed_scale"], r["retime"], r["seed"]) for r in rows}
    todo = [(sp, config, args.decoder) for sp in specs(args.split, args.per_condition)
            if (sp["speed_scale"], sp["retime"], sp["seed"]) not in done]
    with mp.get_context("spawn").Pool(max(1, args.jobs)) as pool:
        for rec in pool.imap_unordered(_run, todo):
            rows.append(rec)
            print(json.dumps({k: rec[k] for k in (
                "speed_scale", "retime", "seed", "distance", "lighting", "message",
                "message_ok", "parsed_ok", "wrong_messages", "expected", "decoded", "raw",
                "gaps", "lost", "correct", "shifts")}), flush=True)
    summary = summarise(rows)
    for line in summary:
        print(json.dumps(line))
    if args.out:
        with open(args.out, "w") as fh:
            json.dump({"split": args.split, "decoder": args.decoder,
                       "per_condition": args.per_condition,
                       "summary": summary, "clips": rows}, fh, indent=1)
    wrong = sum(s["wrong"] for s in summary)
    sys.exit(1 if wrong else 0)


if __name__ == "__main__":
    main()
