"""The LBC benchmark: closed-loop encode -> render -> decode over the widened scene distribution.

Every clip is a scene of :func:`vbc_lbc.lightscene.sample_scene` (640 x 480): a cell of
:data:`CELLS` (1-5 m, nominal or dim, a still LED or one on the moving arm) and, drawn from
the clip's seed, the LED's colour, size, diffuser and beam, other lights (a second LED
blinking elsewhere, lamps, glints, a window, a flickering screen), the room's light switched
and the camera's auto-exposure. The decoder runs with the CLI's defaults, told only the LED's
colour. A session is ``session_ok`` only if the decoder emits exactly ``Toggle, Symbol(k1),
..., Toggle`` with the sent LVUs; with a grammar, a message is ``exact`` / ``wrong`` / ``none``
as parsed. Decoder time is CPU seconds inside ``process`` (one OpenCV thread), full-frame
search and locked window apart. :data:`SCENES` and :func:`decode_clip` are the earlier fixed
presets on 320 x 240 frames, kept for tests and examples.
"""

from __future__ import annotations

import json
import logging
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from vbc_core.bench_messages import split_seed
from vbc_core.lvu import SignalLost, Symbol, Toggle
from vbc_core.progress import enabled, write

from .decoder import LbcDecoder
from .encoder import encode
from .params import LedParams
from .render import Distractor, render_clip

log = logging.getLogger(__name__)

_RED = (30, 30, 255)

#: name -> render_clip options (positions are for the 320 x 240 frames used here).
SCENES: dict[str, dict[str, Any]] = {
    "nominal": {"noise": 2.0},
    "noisy": {"noise": 10.0},
    "dim_scene": {"noise": 6.0, "brightness": 0.25},
    "dim_led": {"noise": 4.0, "gain": 0.45, "radius": 2.0},
    "dim_led_bright_scene": {"noise": 4.0, "gain": 0.45, "radius": 2.0, "brightness": 1.3},
    "jitter_drops": {"noise": 3.0, "jitter": 0.005, "drop_prob": 0.1},
    "variable_fps": {"noise": 3.0, "fps_wobble": 0.35, "drop_prob": 0.03},
    "fps15": {"noise": 3.0, "fps": 15.0},
    "fps60": {"noise": 3.0, "fps": 60.0},
    "long_exposure": {"noise": 3.0, "exposure": 1.0 / 30.0, "jitter": 0.003},
    "other_lights": {
        "noise": 3.0,
        "distractors": (
            Distractor((40.0, 40.0), radius=6.0),
            Distractor((280.0, 40.0), color=_RED, radius=4.0),
            Distractor((280.0, 200.0), color=_RED, period=0.2),
            Distractor((40.0, 200.0), color=_RED, period=1.0, duty=0.6),
            Distractor((200.0, 60.0), color=_RED, period=0.35, duty=0.3),
        ),
    },
}


def random_session(rng: np.random.Generator, max_lvu: int = 6) -> list[int]:
    """A random LVU list like a short message (3..8 symbols of 1..max_lvu LVU)."""
    return [int(k) for k in rng.integers(1, max_lvu + 1, size=int(rng.integers(3, 9)))]


def decode_clip(
    lvus: list[int], scene: dict[str, Any], params: LedParams, seed: int
) -> tuple[list, float, int]:
    """Render and decode one session; return (events, decoder seconds, frames)."""
    rng = np.random.default_rng(seed)
    options = dict(scene)
    options.setdefault("led_center", (float(rng.uniform(60, 260)), float(rng.uniform(60, 180))))
    schedule = encode(lvus, params)
    decoder = LbcDecoder(params)
    events: list = []
    spent = 0.0
    frames = 0
    for index, t, frame in render_clip(schedule, color=params.bgr, seed=seed, **options):
        t0 = time.perf_counter()
        events.extend(decoder.process(frame, t, index))
        spent += time.perf_counter() - t0
        frames += 1
    events.extend(decoder.finish())
    return events, spent, frames


def session_correct(events: list, lvus: list[int]) -> bool:
    """Exactly one session carrying exactly ``lvus``."""
    if len(events) != len(lvus) + 2:
        return False
    if not (isinstance(events[0], Toggle) and isinstance(events[-1], Toggle)):
        return False
    body = zip(events[1:-1], lvus, strict=True)
    return all(isinstance(e, Symbol) and e.lvu == k for e, k in body)


def _parsed_text(grammar: Any, events: list) -> tuple[str, int]:
    """The session's messages as read by the grammar parser (joined by " ; "), corrections."""
    from vbc_core.grammar.parser import read_messages

    decoded = read_messages(grammar, events, channel="lbc")
    return " ; ".join(m.text for m in decoded), sum(m.correction is not None for m in decoded)


#: The cells of the widened scene distribution (vbc_lbc.lightscene): distance (m) x
#: lighting x a still or moving LED; every scene also draws its LED look, other lights and
#: auto-exposure from its seed.
DISTANCES = (1.0, 2.0, 3.0, 4.0, 5.0)
LIGHTINGS = ("nominal", "dim")
MOTIONS = (False, True)
CELLS = tuple((d, light, moving) for d in DISTANCES for light in LIGHTINGS for moving in MOTIONS)


def scene_clip(lvus: list[int], cell: tuple[float, str, bool], seed: int,
               params: LedParams | None = None, no_sender_s: float = 0.0) -> dict[str, Any]:
    """Render one scene of the distribution (``cell`` = distance, lighting, moving) and decode
    it with the CLI's defaults (only the LED's colour set, as a user would); the events,
    the scene's description and the decoder's CPU seconds by mode.

    ``no_sender_s`` > 0: that many seconds of the scene with its other lights and no LED
    sending (``lvus`` ignored)."""
    import cv2

    from .encoder import LedSchedule
    from .lightscene import render_scene, sample_scene

    cv2.setNumThreads(1)
    base = params or LedParams()
    if no_sender_s > 0:
        schedule = LedSchedule(np.zeros(1), np.zeros(1, np.uint8), float(no_sender_s))
    else:
        schedule = encode(lvus, base)
    rng = np.random.default_rng(seed)
    dist, light, moving = cell
    scene = sample_scene(rng, distance=dist, lighting=light, moving=moving,
                         duration=schedule.duration + 1.2, sender=no_sender_s <= 0)
    led = LedParams(**{**base.to_dict(), "hues": (), "color": scene.look.color})
    decoder = LbcDecoder(led)
    events: list = []
    cpu = {"search": [0.0, 0], "locked": [0.0, 0]}
    for index, t, frame in render_scene(schedule, scene, seed=seed):
        slot = cpu["locked" if decoder.locked else "search"]
        c0 = time.process_time()
        events.extend(decoder.process(frame, t, index))
        slot[0] += time.process_time() - c0
        slot[1] += 1
    events.extend(decoder.finish())
    return {"events": events, "scene": scene.describe(), "cpu": cpu}


def _clip_job(args: tuple) -> tuple[int, dict[str, Any]]:
    k, lvus, cell, seed, *rest = args
    return k, scene_clip(lvus, cell, seed, no_sender_s=float(rest[0]) if rest else 0.0)


#: Seconds of each clip of the no-sender run.
NO_SENDER_CLIP_S = 30.0


def no_sender(minutes: float, split: str = "dev", seed: int = 2026, jobs: int = 1,
              say: Callable[[str], None] = log.info) -> dict[str, Any]:
    """``minutes`` of scenes with other lights (a second LED blinking, lamps, glints, windows,
    screens, the room's light switched, auto-exposure) and no sender, in clips of
    :data:`NO_SENDER_CLIP_S`, the cells in turn: every session the decoder opens is a false
    one (the target is 0). Also the decoder's frame rate on full frames (search mode: no
    session open), CPU seconds of one core."""
    rng = np.random.default_rng(split_seed(split, seed) + 77)
    seed_offset = 1 << 30 if split == "validation" else 0
    n = max(1, math.ceil(minutes * 60.0 / NO_SENDER_CLIP_S))
    jobs_list = [(k, [], CELLS[k % len(CELLS)], seed_offset + int(rng.integers(1 << 30)),
                  NO_SENDER_CLIP_S) for k in range(n)]
    started = time.perf_counter()
    opened = symbols = lost = frames = 0
    cpu = 0.0
    rows = []
    for k, res in _map_clips(jobs_list, max(1, int(jobs))):
        events = res["events"]
        toggles = sum(isinstance(e, Toggle) for e in events)
        opened += (toggles + 1) // 2 if toggles else 0
        symbols += sum(isinstance(e, Symbol) for e in events)
        lost += sum(isinstance(e, SignalLost) for e in events)
        for mode in ("search", "locked"):
            cpu += res["cpu"][mode][0]
            frames += res["cpu"][mode][1]
        rows.append({"clip": k, "seed": jobs_list[k][3], "scene": res["scene"],
                     "toggles": toggles})
        say(f"lbc no sender {k + 1}/{n}: {toggles} toggles")
    rows.sort(key=lambda r: r["clip"])
    return {"modality": "lbc", "split": split, "mode": "no_sender",
            "stream_minutes": round(n * NO_SENDER_CLIP_S / 60.0, 2), "clips": n,
            "frame_size": [640, 480], "sessions_opened": opened, "symbols": symbols,
            "signal_lost": lost, "frames": frames,
            "decoder_fps_full_frame_cpu": round(frames / cpu, 1) if cpu > 0 else None,
            "wall_seconds": round(time.perf_counter() - started, 1), "rows": rows}


def _map_clips(jobs: list[tuple], workers: int) -> Any:
    if workers <= 1:
        for job in jobs:
            yield _clip_job(job)
        return
    import multiprocessing as mp

    with mp.get_context("spawn").Pool(workers) as pool:
        yield from pool.imap_unordered(_clip_job, jobs)


def _scene_seeds(scene_seeds: list[int] | None, split: str, seed: int) -> list[int]:
    """The scene seed offsets to run (default ``[0]``); a ValueError names a bad one."""
    from vbc_core.bench_messages import VALIDATION_SEED_BASE

    offsets = [int(s) for s in (scene_seeds or [0])]
    for s in offsets:
        if s < 0 or (split == "dev" and seed + s >= VALIDATION_SEED_BASE):
            raise ValueError(f"--scene-seed {s}: a {split} scene seed must be >= 0 and, with "
                             f"the base {seed}, below the validation base "
                             f"{VALIDATION_SEED_BASE}")
    if len(set(offsets)) != len(offsets):
        raise ValueError(f"--scene-seed given twice: {offsets}")
    return offsets


def _plan(rng: np.random.Generator, messages: list[tuple[str, list[int], str]] | None,
          quick: bool, per_cell: int, sessions: int | None
          ) -> list[tuple[tuple[float, str, bool], str, list[int], str | None]]:
    """The clips of one scene seed: (cell, message name, LVUs, message text or None)."""
    if not messages:
        n = sessions if sessions is not None else 1
        return [(cell, f"random{i}", random_session(rng), None) for cell in CELLS
                for i in range(n)]
    if quick:
        return [(CELLS[i % len(CELLS)], name, list(lv), text)
                for i, (name, lv, text) in enumerate(messages)]
    plan = []
    for k in range(len(CELLS) * per_cell):
        name, lv, text = messages[k % len(messages)]
        plan.append((CELLS[k // per_cell], name, list(lv), text))
    return plan


#: The scene factors :func:`failure_kinds` sorts the failed clips by (row -> value).
FAILURE_FACTORS: dict[str, Callable[[dict[str, Any]], Any]] = {
    "distance_m": lambda r: r["cell"]["distance_m"],
    "lighting": lambda r: r["cell"]["lighting"],
    "moving": lambda r: r["cell"]["moving"],
    "color": lambda r: r["scene"]["color"],
    "diffused": lambda r: r["scene"]["diffuser"] > 0,
    "other_lights": lambda r: r["scene"]["lights"] > 0,
    "screens_windows": lambda r: r["scene"]["panels"] > 0,
    "auto_exposure": lambda r: r["scene"]["auto_exposure"],
    "room_light_switched": lambda r: r["scene"]["room_steps"] > 0,
    "occluded": lambda r: r["scene"]["occlusions"] > 0,
}


def failure_kinds(clips: list[dict[str, Any]]) -> dict[str, Any]:
    """The clips that were not exact (parsed verdict if there is one, else the raw session),
    by kind: for every factor of :data:`FAILURE_FACTORS` and each of its values, the clips
    with that value and how many of them failed, then the failed clips themselves with their
    verdict and factors, the most common kind first."""
    def failed(r: dict[str, Any]) -> bool:
        return r.get("verdict", "exact" if r["session_ok"] else "none") != "exact"

    bad = [r for r in clips if failed(r)]
    table: dict[str, dict[str, list[int]]] = {}
    for name, get in FAILURE_FACTORS.items():
        col = table.setdefault(name, {})
        for r in clips:
            cell = col.setdefault(str(get(r)), [0, 0])
            cell[0] += 1
            cell[1] += failed(r)
    listed = [{"scene_seed": r.get("scene_seed", 0), "message": r["message"],
               "verdict": r.get("verdict", "none"), "signal_lost": r["signal_lost"],
               "sent": r["sent"], "decoded": r["decoded"],
               **{n: get(r) for n, get in FAILURE_FACTORS.items()}} for r in bad]
    listed.sort(key=lambda f: (f["distance_m"], f["lighting"], f["moving"], f["color"]))
    return {"count": len(bad), "clips": len(clips),
            "by_factor": {n: {v: {"clips": c[0], "failed": c[1]} for v, c in sorted(col.items())}
                          for n, col in table.items()},
            "list": listed}


def bench(
    quick: bool = True,
    out: str | Path | None = None,
    grammar: Any = None,
    messages: list[tuple[str, list[int], str]] | None = None,
    progress: Callable[[str], None] | bool | None = None,
    sessions: int | None = None,
    seed: int = 2026,
    split: str = "dev",
    jobs: int = 1,
    per_cell: int = 2,
    no_sender_minutes: float | None = None,
    scene_seeds: list[int] | None = None,
) -> dict:
    """Run the benchmark on the widened scene distribution; a report (JSON to ``out``).

    The cells are :data:`CELLS` (1-5 m, nominal and dim, a still LED and one on the moving
    arm); each scene draws the rest (LED colour, size, diffuser and beam, its path, other
    lights, a screen or window, auto-exposure, dropped frames) from its seed. ``messages``
    (``(name, lvus, text)``, the CLI passes the split's): ``quick`` sends each once, the
    cells in turn; else every cell gets ``per_cell`` messages in turn. Without messages,
    ``sessions`` random LVU sessions per cell (default 1). With ``grammar`` the events go
    through the grammar parser: a message is ``exact`` when the parsed messages are the sent
    ones, ``wrong`` when any parsed message was not sent (the figure that must stay 0).
    ``no_sender_minutes``: instead, that many minutes of scenes with no sender
    (:func:`no_sender`). ``split`` ("dev" or "validation") draws the scene seeds from
    disjoint streams (``vbc_core.bench_messages.split_seed``; validation's from [2^30,
    2^31)). ``jobs`` > 1 renders and decodes that many clips at once in worker processes
    (one OpenCV thread each: the FPS figures are CPU seconds of one core).
    ``scene_seeds`` (``vbc bench --modality lbc --scene-seed S``, repeatable): the same plan
    once per S, its scenes drawn from ``split_seed(split, seed + S)`` (0: the default
    scenes); a dev ``seed + S`` must stay below the validation base, so no dev scene is a
    validation one. The report's ``failures`` sorts the clips that were not exact by their
    scene's factors.
    """
    say: Callable[[str], None]
    if callable(progress):
        say = progress
    elif progress and enabled():
        say = lambda s: write(s)  # noqa: E731 - a line above the CLI's bar, on a terminal
    else:
        say = log.info
    if no_sender_minutes:
        report = no_sender(no_sender_minutes, split, seed, jobs, say)
        if out is not None:
            Path(out).write_text(json.dumps(report, indent=2))
        return report
    params = LedParams()
    offsets = _scene_seeds(scene_seeds, split, seed)
    seed_offset = 1 << 30 if split == "validation" else 0
    plan: list[tuple[tuple[float, str, bool], str, list[int], str | None]] = []
    seeds: list[int] = []
    scene_of: list[int] = []
    for offset in offsets:
        rng = np.random.default_rng(split_seed(split, seed + offset))
        part = _plan(rng, messages, quick, per_cell, sessions)
        plan += part
        seeds += [seed_offset + int(rng.integers(1 << 30)) for _ in part]
        scene_of += [offset] * len(part)
    started = time.perf_counter()
    jobs_list = [(k, lv, cell, seeds[k]) for k, (cell, _, lv, _) in enumerate(plan)]
    results: dict[int, dict[str, Any]] = {}
    for k, res in _map_clips(jobs_list, max(1, int(jobs))):
        results[k] = res
        cell, name, lvus, _ = plan[k]
        say(f"lbc {cell[0]:g} m {cell[1]} {'moving' if cell[2] else 'still'} {name}: "
            f"{'ok' if session_correct(res['events'], lvus) else 'WRONG'}")
    clips = []
    correct = parsed_ok = parsed_wrong = corrections = 0
    cpu = {"search": [0.0, 0], "locked": [0.0, 0]}
    by_cell: dict[str, list[int]] = {}
    for k, (cell, name, lvus, text) in enumerate(plan):
        res = results[k]
        events = res["events"]
        good = session_correct(events, lvus)
        correct += good
        for mode in cpu:
            cpu[mode][0] += res["cpu"][mode][0]
            cpu[mode][1] += res["cpu"][mode][1]
        row = {"cell": {"distance_m": cell[0], "lighting": cell[1], "moving": cell[2]},
               "message": name, "scene_seed": scene_of[k], "seed": seeds[k], "sent": lvus,
               "scene": res["scene"],
               "decoded": [e.lvu for e in events if isinstance(e, Symbol)],
               "session_ok": good,
               "signal_lost": any(isinstance(e, SignalLost) for e in events)}
        key = f"{cell[0]:g}m_{cell[1]}_{'moving' if cell[2] else 'still'}"
        tally = by_cell.setdefault(key, [0, 0, 0])
        tally[1] += 1
        if grammar is not None and text is not None:
            got, fixed = _parsed_text(grammar, events)
            sent = [m.strip() for m in text.split(";")]
            parts = [m.strip() for m in got.split(";")] if got else []
            row["parsed"] = got
            row["verdict"] = ("exact" if parts == sent else
                              "wrong" if any(p not in sent for p in parts) else "none")
            parsed_ok += row["verdict"] == "exact"
            parsed_wrong += row["verdict"] == "wrong"
            tally[0] += row["verdict"] == "exact"
            tally[2] += row["verdict"] == "wrong"
            corrections += fixed
        else:
            tally[0] += good
        clips.append(row)
    total = len(plan)

    def fps(slot: list) -> float | None:
        return round(slot[1] / slot[0], 1) if slot[0] > 0 else None

    report: dict[str, Any] = {
        "modality": "lbc",
        "split": split,
        "distribution": "vbc_lbc.lightscene.sample_scene",
        "frame_size": [640, 480],
        "params": params.to_dict(),
        "sessions": total,
        "message_accuracy": round(correct / total, 4) if total else 0.0,
        "cells": {k: {"exact": v[0], "clips": v[1], "wrong": v[2]}
                  for k, v in sorted(by_cell.items())},
        "decoder_fps_full_frame_cpu": fps(cpu["search"]),
        "decoder_fps_locked_cpu": fps(cpu["locked"]),
        "decoder_fps_cpu": fps([cpu["search"][0] + cpu["locked"][0],
                                cpu["search"][1] + cpu["locked"][1]]),
        "wall_seconds": round(time.perf_counter() - started, 1),
    }
    if grammar is not None and messages:
        report["parsed_message_accuracy"] = round(parsed_ok / total, 4) if total else 0.0
        report["wrong_messages"] = parsed_wrong
        report["parser_corrections"] = corrections
    report["scene_seeds"] = offsets
    report["failures"] = failure_kinds(clips)
    report["clips"] = clips
    if out is not None:
        path = Path(out)
        if path.is_dir():
            path = path / "lbc_bench.json"
        path.write_text(json.dumps(report, indent=2))
        report["out"] = str(path)
    return report
