"""The light channel's DEV and VALIDATION scenes, run through the ``vbc`` command as a user would.

Each scene is ``vbc simulate MESSAGE --modality lbc|hybrid --lighting L --distance D --seed S``
(an mp4 through the codec) then ``vbc decode --modality ... --json`` with the CLI's defaults
(no hand-set threshold). A channel's result is ``exact`` when the messages it decoded (the
grammar parser's ``message`` events, corrections included) are the sent ones, ``wrong`` when it
decoded any message that was not sent (or the sent ones out of place), ``none`` otherwise.

DEV (choices are made on it): the benchmark messages of ``vbc_core.bench_messages``, seeds
3100+. VALIDATION (run once, after every choice): other messages, seeds 7100+. The two share
no message and no seed.

``python -m vbc_lbc.splits dev|validation --cache DIR [--jobs N]`` writes one JSON line per
scene and a summary line; rendered clips are cached in ``DIR`` and reused.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from vbc_core.bench_messages import DEFAULT_SET

DISTANCES = (1, 2, 3, 4, 5)
LIGHTINGS = ("nominal", "dim")
MODALITIES = ("lbc", "hybrid")

#: Messages outside the benchmark set (the validation split's).
VALIDATION_MESSAGES = (
    "Movement -> TCPMovement -> Self -> Integer -> 45",
    "Manipulation -> Pick -> Container -> IntegerD -> 7 -> Location -> Nearest",
    "Execute -> SetRegister -> Container -> Nearest -> Register -> 5",
    "Manipulation -> Open -> Container -> Nearest",
    "Atomic -> Halt ; Manipulation -> Activate -> HeldS",
    "Movement -> Navigate -> Agent -> Register -> 4 -> Integer -> 120",
    "Manipulation -> Close -> Portal -> Nearest",
    "Perception -> Track -> Agent -> Nearest -> IntegerD -> 3",
    "Manipulation -> Handling -> Container -> Nearest",
    "Movement -> TCPMovement -> Obstacle -> Nearest",
)


def scenes(split: str) -> list[dict[str, Any]]:
    """The split's scenes: every modality x lighting x distance once, messages in turn."""
    if split == "dev":
        messages, seed0 = [text for _, text in DEFAULT_SET], 3100
    elif split == "validation":
        messages, seed0 = list(VALIDATION_MESSAGES), 7100
    else:
        raise ValueError(f"unknown split {split!r} (dev, validation)")
    out = []
    i = 0
    for modality in MODALITIES:
        for lighting in LIGHTINGS:
            for d in DISTANCES:
                out.append({"split": split, "modality": modality, "lighting": lighting,
                            "distance": d, "seed": seed0 + i,
                            "message": messages[i % len(messages)]})
                i += 1
    return out


def _vbc(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "vbc_core.cli", *args], capture_output=True,
                          text=True, env=os.environ.copy(), check=False)


def _verdict(got: list[str], sent: list[str]) -> str:
    if got == sent:
        return "exact"
    if any(g not in sent for g in got) or got != sent[: len(got)]:
        return "wrong"
    return "none" if not got else "partial"


def run_scene(sc: dict[str, Any], cache: Path) -> dict[str, Any]:
    """Simulate (cached) and decode one scene; the per-channel verdicts."""
    name = (f"{sc['split']}_{sc['modality']}_{sc['lighting']}_{sc['distance']}m_"
            f"{sc['seed']}.mp4")
    clip = cache / name
    if not clip.exists():
        r = _vbc("simulate", sc["message"], "--modality", sc["modality"], "--lighting",
                 sc["lighting"], "--distance", str(sc["distance"]), "--seed", str(sc["seed"]),
                 "--out", str(clip))
        if r.returncode:
            return {**sc, "error": r.stderr.strip()}
    r = _vbc("decode", "--modality", sc["modality"], str(clip), "--json")
    if r.returncode and not r.stdout:
        return {**sc, "error": r.stderr.strip()}
    sent = [m.strip() for m in sc["message"].split(";")]
    got: dict[str, list[str]] = {}
    for line in r.stdout.splitlines():
        ev = json.loads(line)
        if ev.get("event") == "message":
            got.setdefault(ev["channel"], []).append(ev["text"])
    channels = ("lbc",) if sc["modality"] == "lbc" else ("lbc", "mbc", "hybrid")
    return {**sc, "command": f"vbc simulate {sc['message']!r} --modality {sc['modality']} "
            f"--lighting {sc['lighting']} --distance {sc['distance']} --seed {sc['seed']}",
            "result": {ch: _verdict(got.get(ch, []), sent) for ch in channels},
            "decoded": got}


def summary(rows: list[dict[str, Any]]) -> dict[str, dict[str, int]]:
    """Per modality and channel: how many scenes were exact / wrong / partial / none."""
    out: dict[str, Counter] = {}
    for row in rows:
        for ch, v in row.get("result", {}).items():
            out.setdefault(f"{row['modality']}:{ch}", Counter())[v] += 1
    return {k: dict(v) for k, v in sorted(out.items())}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m vbc_lbc.splits")
    ap.add_argument("split", choices=("dev", "validation"))
    ap.add_argument("--cache", required=True, type=Path)
    ap.add_argument("--jobs", type=int, default=1)
    a = ap.parse_args(argv)
    a.cache.mkdir(parents=True, exist_ok=True)
    with ThreadPoolExecutor(max(1, a.jobs)) as pool:
        rows = list(pool.map(lambda sc: run_scene(sc, a.cache), scenes(a.split)))
    for row in rows:
        print(json.dumps(row))
    print(json.dumps({"summary": summary(rows), "split": a.split}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
