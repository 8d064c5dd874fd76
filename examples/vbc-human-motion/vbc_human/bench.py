"""The human benchmark: message accuracy at 1-5 m on simulated human senders.

Every message is traced by a differently seeded person (irregular speed, wobble, pauses,
tremor, drift, a moving body) and rendered by ``vbc_sim`` at each distance (nominal light;
the full run adds dim light), decoded by :class:`~vbc_human.decoder.HumanDecoder`. A message
is right when the decoder opened one session, read every symbol right and closed it. Symbol
accuracy matches each true arc to the decoded symbol overlapping it most in frames.
"""

from __future__ import annotations

import json
import logging
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from vbc_core.lvu import SignalLost, Symbol, Toggle

from .decoder import HumanDecoder
from .errors import HumanError
from .simulate import human_scene

log = logging.getLogger(__name__)

DISTANCES = (1.0, 2.0, 3.0, 4.0, 5.0)
#: Stand-in messages when the caller gives none (the CLI passes the grammar's set).
DEFAULT_MESSAGES = [("A", [3, 1, 2], ""), ("B", [2, 1, 1, 2, 1, 2, 6, 1, 1, 2, 1, 1, 2], ""),
                    ("C", [3, 2, 1, 1, 1, 1], "")]


def _match(truth: list[dict], symbols: list[Symbol]) -> list[int | None]:
    """For each true shift, the decoded LVU that overlaps it most in frames (or None)."""
    pairs = []
    for i, s in enumerate(truth):
        for j, d in enumerate(symbols):
            if d.frame_start is None or d.frame_end is None:
                continue
            ov = min(s["frame_end"], d.frame_end) - max(s["frame_start"], d.frame_start)
            if ov > 0:
                pairs.append((ov, i, j))
    got: list[int | None] = [None] * len(truth)
    used: set[int] = set()
    for _, i, j in sorted(pairs, reverse=True):
        if got[i] is None and j not in used:
            got[i] = symbols[j].lvu
            used.add(j)
    return got


def run_clip(lvus: Sequence[int], *, distance: float, lighting: str = "nominal",
             seed: int = 0, distractors: int = 0) -> dict[str, Any]:
    """Simulate one person sending ``lvus`` and decode it; what came out and how long."""
    scene = human_scene(list(lvus), seed=seed, distance=distance, lighting=lighting,
                        distractors=distractors)
    gt = scene.ground_truth()
    dec = HumanDecoder(fps=scene.fps, width=scene.params.width, height=scene.params.height)
    events: list[Any] = []
    t_dec = 0.0
    for index, t, frame in scene.frames():
        t0 = time.perf_counter()
        events.extend(dec.process(frame, t, index))
        t_dec += time.perf_counter() - t0
    events.extend(dec.finish())
    symbols = [e for e in events if isinstance(e, Symbol)]
    kinds = [type(e).__name__ for e in events]
    decoded = [s.lvu for s in symbols]
    ok = (kinds == ["Toggle"] + ["Symbol"] * len(symbols) + ["Toggle"]
          and decoded == list(lvus))
    got = _match(gt.shifts, symbols)
    right = sum(1 for s, g in zip(gt.shifts, got, strict=True) if g == s["lvu"])
    return {
        "distance": distance, "lighting": lighting, "seed": seed, "lvus": list(lvus),
        "decoded": decoded, "message_ok": ok, "shifts": len(gt.shifts), "shifts_right": right,
        "opened": any(isinstance(e, Toggle) for e in events),
        "lost": [e.reason for e in events if isinstance(e, SignalLost)],
        "raw": [round(float(s.raw or 0.0), 3) for s in symbols],
        "frames": scene.frame_count, "decode_s": t_dec,
    }


def run(*, quick: bool = False, out: str | Path | None = None, grammar: Any = None,
        messages: Sequence[tuple[str, Sequence[int], str]] | None = None,
        progress: bool = True, distances: Sequence[float] = DISTANCES) -> dict[str, Any]:
    """Run the benchmark; prints a table (stdout) and returns (and optionally writes) a dict.

    ``quick``: the first three messages, nominal light only. ``grammar`` is unused (the
    messages are already LVU lists) but accepted because the core passes it.
    """
    msgs = list(messages or DEFAULT_MESSAGES)
    if not msgs:
        raise HumanError("the benchmark needs at least one message")
    if quick:
        msgs = msgs[:3]
    lightings = ("nominal",) if quick else ("nominal", "dim")
    clips: list[dict[str, Any]] = []
    started = time.perf_counter()
    for mi, (name, lvus, _text) in enumerate(msgs):
        for di, dist in enumerate(distances):
            for li, light in enumerate(lightings):
                seed = 1000 * mi + 10 * di + li + 1
                rec = run_clip(lvus, distance=dist, lighting=light, seed=seed)
                rec["message"] = name
                clips.append(rec)
                if progress:
                    print(f"  {name} {dist:g} m {light:7s} "
                          f"{'ok ' if rec['message_ok'] else 'BAD'} {rec['decoded']}",
                          file=sys.stderr, flush=True)
    result = _summary(clips, msgs, distances, lightings)
    result["wall_s"] = round(time.perf_counter() - started, 1)
    result["clips"] = clips
    print(format_table(result))
    if out is not None:
        path = Path(out)
        if path.suffix != ".json":
            path.mkdir(parents=True, exist_ok=True)
            path = path / "human_bench.json"
        path.write_text(json.dumps(result, indent=2) + "\n")
        result["written"] = str(path)
    return result


def _summary(clips: list[dict], msgs: list, distances: Sequence[float],
             lightings: Sequence[str]) -> dict[str, Any]:
    def acc(sel: list[dict]) -> float:
        return sum(c["message_ok"] for c in sel) / len(sel) if sel else 0.0

    def sym(sel: list[dict]) -> float:
        n = sum(c["shifts"] for c in sel)
        return sum(c["shifts_right"] for c in sel) / n if n else 0.0

    frames = sum(c["frames"] for c in clips)
    dec_s = sum(c["decode_s"] for c in clips)
    return {
        "modality": "human",
        "messages": len(msgs), "clip_count": len(clips), "lightings": list(lightings),
        "message_accuracy": acc(clips), "symbol_accuracy": sym(clips),
        "by_distance": {f"{d:g}": {"message_accuracy": acc([c for c in clips
                                                            if c["distance"] == d]),
                                   "symbol_accuracy": sym([c for c in clips
                                                           if c["distance"] == d])}
                        for d in distances},
        "by_lighting": {lt: acc([c for c in clips if c["lighting"] == lt]) for lt in lightings},
        "decoder_fps": frames / dec_s if dec_s > 0 else 0.0,
    }


def format_table(result: dict[str, Any]) -> str:
    """The benchmark as a readable table."""
    lines = [f"human modality: {result['clip_count']} clips ({result['messages']} messages x "
             f"{len(result['by_distance'])} distances x {', '.join(result['lightings'])})",
             "distance  message acc  symbol acc"]
    for d, row in result["by_distance"].items():
        lines.append(f"{d:>6} m  {row['message_accuracy']:10.1%}  {row['symbol_accuracy']:9.1%}")
    lines.append(f"   all    {result['message_accuracy']:10.1%}  "
                 f"{result['symbol_accuracy']:9.1%}")
    for lt, a in result["by_lighting"].items():
        lines.append(f"  {lt}: message accuracy {a:.1%}")
    lines.append(f"decoder speed: {result['decoder_fps']:.0f} frames/s (one stream)")
    return "\n".join(lines)
