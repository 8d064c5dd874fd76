"""Motion alone, light alone and hybrid, in one benchmark run on simulated clips.

For every message, distance (1-5 m) and lighting (nominal, dim) three clips are rendered: the
arm without an LED (the motion-only figures), the LED on a still arm (light alone) and the arm
with the LED blinking the same session (hybrid, the redundant mode). Each scene draws its LED
from its seed (:func:`led_look`: colour, size, gain, diffuser); the light decoder is told its
colour only, with no threshold set for dim light. The hybrid clip's frames
go to one hybrid decoder per LED-suppression method (``light``, ``blob``, ``fft``, ``none``,
each with the default fill) in the same pass, so the methods are compared on identical
frames. A message counts as right on a channel only if that channel emitted exactly ``Toggle,
Symbol(k1..kn), Toggle`` (raw, before any grammar correction). Speed: seconds inside
``process`` with one OpenCV thread, split by whether the motion decoder was searching the whole
frame or locked on its ROI.
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from vbc_lbc.encoder import encode as encode_led
from vbc_lbc.lightscene import COLORS
from vbc_lbc.params import LedParams
from vbc_sim import iter_frames

from vbc_core.bench_messages import split_seed
from vbc_core.lvu import SignalLost, Symbol, Toggle
from vbc_core.progress import bar

from .decoder import MOTION_DECODER, HybridDecoder, channel_factory
from .encoder import encode
from .mask import MASK_METHODS
from .simulate import iter_hybrid_frames

log = logging.getLogger(__name__)

DISTANCES = (1.0, 2.0, 3.0, 4.0, 5.0)
QUICK_DISTANCES = (1.0, 3.0, 5.0)
LIGHTINGS = ("nominal", "dim")
#: Light-decoder settings per lighting: none. The simulator's dim preset scales the whole
#: image, emitters included, to 0.6 of full scale (the LED's core tops out near 153); the
#: decoder's levels come from the session's own opening signal (vbc_lbc.levels) and the
#: hybrid masks follow them, so nothing is set by hand for the room.
LBC_BY_LIGHTING: dict[str, dict[str, Any]] = {"nominal": {}, "dim": {}}


def led_look(seed: int) -> dict[str, Any]:
    """The LED of one scene, drawn from its seed as the light bench's distribution does
    (``vbc_lbc.lightscene``): red half the time, else another colour; a 2.5-5 mm emitter;
    its gain; a clear lens or a diffuser (a wider bloom)."""
    rng = np.random.default_rng((seed, 29))
    color = str(rng.choice(COLORS)) if rng.random() < 0.5 else "red"
    return {"color": color, "led_radius_m": round(float(rng.uniform(0.0025, 0.005)), 4),
            "led_gain": round(float(rng.uniform(0.7, 1.0)), 3),
            "led_bloom": float(rng.choice((1.5, 1.5, 2.2, 3.0)))}


class HybridBenchError(ValueError):
    """Bad benchmark input (no messages)."""


def channel_ok(events: Sequence[Any], channel: str, want: Sequence[int]) -> bool:
    """Whether ``channel`` emitted exactly one clean session carrying ``want``."""
    evs = [e for e in events if e.channel == channel]
    if any(isinstance(e, SignalLost) for e in evs):
        return False
    kinds = ["T" if isinstance(e, Toggle) else "S" for e in evs if isinstance(e, Toggle | Symbol)]
    syms = [e.lvu for e in evs if isinstance(e, Symbol)]
    return kinds == ["T"] + ["S"] * len(want) + ["T"] and syms == list(want)


def _decoded(events: Sequence[Any], channel: str) -> list[int]:
    return [e.lvu for e in events if isinstance(e, Symbol) and e.channel == channel]


class _Clock:
    """Accumulates decode seconds (wall and this process's CPU), full-frame search vs ROI.

    CPU seconds are what one core spends; on a shared machine the wall clock also counts the
    time other jobs hold the core.
    """

    def __init__(self) -> None:
        self.full = [0.0, 0.0, 0]
        self.roi = [0.0, 0.0, 0]

    def run(self, dec: Any, frame: Any, t: float, index: int, out: list) -> None:
        roi = bool(getattr(dec, "locked", False))
        t0, c0 = time.perf_counter(), time.process_time()
        out.extend(dec.process(frame, t, index))
        slot = self.roi if roi else self.full
        slot[0] += time.perf_counter() - t0
        slot[1] += time.process_time() - c0
        slot[2] += 1

    def add(self, other: _Clock) -> None:
        """Count another clock's frames and seconds in (a worker process's)."""
        for mine, theirs in ((self.full, other.full), (self.roi, other.roi)):
            for j in range(3):
                mine[j] += theirs[j]

    def fps(self) -> dict[str, float | None]:
        def rate(n: float, s: float) -> float | None:
            return round(n / s, 1) if s > 0 and n else None

        f, r = self.full, self.roi
        return {"full_frame_fps": rate(f[2], f[0]), "roi_fps": rate(r[2], r[0]),
                "full_frame_fps_cpu": rate(f[2], f[1]), "roi_fps_cpu": rate(r[2], r[1]),
                "frames_full": int(f[2]), "frames_roi": int(r[2])}


def _pct(n: int, d: int) -> float | None:
    return round(100.0 * n / d, 2) if d else None


def bench(quick: bool = False, out: str | None = None,
          messages: Sequence[tuple[str, Sequence[Any], str]] | None = None,
          progress: bool = False, distances: Sequence[float] | None = None,
          lightings: Sequence[str] | None = None, masks: Sequence[str] = MASK_METHODS,
          seed: int = 0, max_messages: int | None = None, jobs: int = 1, split: str = "dev",
          **_: Any) -> dict:
    """Run the benchmark; returns (and writes to ``out`` as JSON) the results.

    ``quick`` keeps the 2 shortest messages at 1, 3 and 5 m. ``messages`` are
    ``(name, lvus, text)``; ``max_messages`` keeps that many of the shortest. ``jobs`` > 1
    renders and decodes that many scenes at once in worker processes, each decoder still on
    one OpenCV thread (the speed figures are per core as long as ``jobs`` does not exceed
    the machine's idle cores); the scenes and their seeds do not depend on it. ``split``
    ("dev" or "validation") picks the scene seeds (``vbc_core.bench_messages.split_seed``:
    no scene layout is shared between the two); the caller passes the split's messages.
    """
    if messages is None:
        messages = [("R1", [3, 1, 4, 2], ""), ("R2", [2, 5, 1], ""), ("R3", [1, 2, 3, 1, 2], "")]
    msgs = [(str(n), [int(getattr(k, "lvu", k)) for k in lv], str(tx)) for n, lv, tx in messages]
    if not msgs:
        raise HybridBenchError("the benchmark needs at least one message")
    jobs = int(jobs)
    if jobs < 1:
        raise HybridBenchError(f"jobs must be >= 1, got {jobs}")
    if quick or max_messages:
        msgs = sorted(msgs, key=lambda m: sum(m[1]))[: (max_messages or 2)]
    dists = tuple(distances or (QUICK_DISTANCES if quick else DISTANCES))
    lights = tuple(lightings or LIGHTINGS)
    masks = tuple(masks)
    base = split_seed(split, seed)
    specs = scene_specs(msgs, dists, lights, base)
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    started = time.perf_counter()
    clocks = {"mbc": _Clock(), "lbc": _Clock(), **{f"hybrid_{m}": _Clock() for m in masks}}
    stages = {m: {"lbc": 0.0, "mask": 0.0, "mbc": 0.0, "frames": 0} for m in masks}
    done: dict[int, dict[str, Any]] = {}
    try:
        pbar = bar(len(specs), progress, desc=f"bench hybrid {split}", unit="scene")
        for k, rec, clk, stg in _map_scenes(specs, masks, jobs):
            done[k] = rec
            for name, c in clk.items():
                clocks[name].add(c)
            for m, st in stg.items():
                for key, v in st.items():
                    stages[m][key] += v
            flags = " ".join(
                f"{m}:{'M' if rec[f'hybrid_{m}']['mbc']['ok'] else 'm'}"
                f"{'L' if rec[f'hybrid_{m}']['lbc']['ok'] else 'l'}"
                f"{'F' if rec[f'hybrid_{m}']['hybrid']['ok'] else 'f'}"
                for m in masks)
            log.info("[%d/%d] %s %g m %s: mbc alone %s, lbc alone %s, hybrid %s", len(done),
                     len(specs), rec["message"], rec["distance"], rec["lighting"],
                     "ok" if rec["mbc_alone"]["ok"] else "WRONG",
                     "ok" if rec["lbc_alone"]["ok"] else "WRONG", flags)
            pbar.set_postfix_str(f"{rec['message']} {rec['distance']:g} m {rec['lighting']}",
                                 refresh=False)
            pbar.update(1)
        pbar.close()
        clips = [done[k] for k in sorted(done)]
        result = summarise(clips, masks, dists, lights)
        result["speed"] = {name: c.fps() for name, c in clocks.items()}
        result["speed"]["hybrid_stage_ms_per_frame"] = {
            m: {key: round(1000.0 * v / max(st["frames"], 1), 3)
                for key, v in st.items() if key != "frames"} for m, st in stages.items()}
        result["split"] = split
        result["protocol"] = {"split": split, "seed_base": base, "distances_m": list(dists),
                              "lightings": list(lights),
                              "messages": {n: lv for n, lv, _ in msgs}, "fps": 30.0,
                              "size": [640, 480], "opencv_threads": 1, "jobs": jobs,
                              "lbc_by_lighting": LBC_BY_LIGHTING, "quick": quick}
        result["clips"] = clips
        result["wall_seconds"] = round(time.perf_counter() - started, 1)
    finally:
        cv2.setNumThreads(threads)
    if out:
        Path(out).write_text(json.dumps(result, indent=2) + "\n")
    return result


def scene_specs(msgs: Sequence[tuple[str, list[int], str]], dists: Sequence[float],
                lights: Sequence[str], base: int) -> list[dict[str, Any]]:
    """The benchmark's scenes: every message x distance x lighting, each with its seed
    (``base + 100 x message index + scene number``) and the LVUs it must read."""
    specs: list[dict[str, Any]] = []
    for mi, (name, lvus, _text) in enumerate(msgs):
        for dist in dists:
            for light in lights:
                specs.append({"message": name, "distance": dist, "lighting": light,
                              "seed": base + 100 * mi + len(specs) + 1, "expected": lvus})
    return specs


def _one_scene(k: int, spec: dict[str, Any], masks: Sequence[str]
               ) -> tuple[int, dict[str, Any], dict[str, _Clock], dict[str, dict[str, float]]]:
    """One message at one distance and lighting: motion alone, light alone, hybrid per mask."""
    lvus, dist, light, s = spec["expected"], spec["distance"], spec["lighting"], spec["seed"]
    look = led_look(s)
    session = encode(lvus, led={"color": look["color"]})
    # the receiver is told the LED's colour, nothing else (its levels come from the session)
    lbc_opts = {**LBC_BY_LIGHTING.get(light, {}), "color": look["color"]}
    led_opts = {k: v for k, v in look.items() if k != "color"}
    clocks = {"mbc": _Clock(), "lbc": _Clock(), **{f"hybrid_{m}": _Clock() for m in masks}}
    stages: dict[str, dict[str, float]] = {}
    rec: dict[str, Any] = {**spec, "led": look}
    # motion alone: the arm, no LED
    dec = channel_factory("mbc")(decoder=MOTION_DECODER)  # the hybrid's motion channel's
    evs: list[Any] = []
    for i, t, f in iter_frames(session.trajectory, distance=dist, lighting=light, seed=s):
        clocks["mbc"].run(dec, f, t, i, evs)
    evs += dec.finish()
    rec["mbc_alone"] = {"ok": channel_ok(evs, "mbc", lvus), "decoded": _decoded(evs, "mbc")}
    # light alone: the LED on a still arm
    ldec = channel_factory("lbc")(**lbc_opts)
    evs = []
    for i, t, f in iter_hybrid_frames(encode_led(lvus, LedParams(color=look["color"])),
                                      distance=dist, lighting=light, seed=s, **led_opts):
        clocks["lbc"].run(ldec, f, t, i, evs)
    evs += ldec.finish()
    rec["lbc_alone"] = {"ok": channel_ok(evs, "lbc", lvus), "decoded": _decoded(evs, "lbc")}
    # hybrid: one pass over the frames, one decoder per mask method
    decs = {m: HybridDecoder(fps=30.0, mask=m, mode="redundant", lbc=lbc_opts) for m in masks}
    hev: dict[str, list[Any]] = {m: [] for m in masks}
    for i, t, f in iter_hybrid_frames(session, distance=dist, lighting=light, seed=s,
                                      **led_opts):
        for m, d in decs.items():
            clocks[f"hybrid_{m}"].run(d, f, t, i, hev[m])
    for m, d in decs.items():
        hev[m] += d.finish()
        stages[m] = {key: d.timing[key] for key in ("lbc", "mask", "mbc", "frames")}
        rec[f"hybrid_{m}"] = {ch: {"ok": channel_ok(hev[m], ch, lvus),
                                   "decoded": _decoded(hev[m], ch)}
                              for ch in ("mbc", "lbc", "hybrid")}
        rec[f"hybrid_{m}"]["disagreed"] = any(not c.get("agree") for c in d.fuser.checks)
    return k, rec, clocks, stages


def _worker_init() -> None:
    cv2.setNumThreads(1)


def _worker_scene(args: tuple) -> tuple:
    return _one_scene(*args)


def _map_scenes(specs: list[dict[str, Any]], masks: Sequence[str], jobs: int) -> Any:
    """Every scene's results as they finish: in order here, or from ``jobs`` workers."""
    if jobs <= 1:
        for k, spec in enumerate(specs):
            yield _one_scene(k, spec, masks)
        return
    import multiprocessing as mp

    with mp.get_context("spawn").Pool(jobs, initializer=_worker_init) as pool:
        yield from pool.imap_unordered(_worker_scene,
                                       [(k, sp, masks) for k, sp in enumerate(specs)])


def summarise(clips: list[dict[str, Any]], masks: Sequence[str], dists: Sequence[float],
              lights: Sequence[str]) -> dict[str, Any]:
    """Message accuracy per configuration and channel, overall, per distance and lighting."""

    def acc(sel: list[dict[str, Any]], get: Any) -> float | None:
        return _pct(sum(1 for c in sel if get(c)), len(sel))

    getters: dict[str, Any] = {
        "mbc_alone": lambda c: c["mbc_alone"]["ok"],
        "lbc_alone": lambda c: c["lbc_alone"]["ok"],
    }
    for m in masks:
        for ch in ("mbc", "lbc", "hybrid"):
            getters[f"hybrid_{m}.{ch}"] = (lambda c, m=m, ch=ch: c[f"hybrid_{m}"][ch]["ok"])
    out: dict[str, Any] = {"clips_run": len(clips), "message_accuracy_pct": {}}
    for key, get in getters.items():
        row: dict[str, Any] = {"all": acc(clips, get)}
        for light in lights:
            row[light] = acc([c for c in clips if c["lighting"] == light], get)
        for d in dists:
            row[f"{d:g}m"] = acc([c for c in clips if c["distance"] == d], get)
        out["message_accuracy_pct"][key] = row
    out["disagreements"] = {m: sum(1 for c in clips if c[f"hybrid_{m}"]["disagreed"])
                            for m in masks}
    return out
