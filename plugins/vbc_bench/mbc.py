"""The MBC benchmark: the paper's Table 1 protocol on simulated clips.

13 messages x distances 1-5 m x nominal / dim light x without / with distractors, each clip
rendered by ``vbc_sim`` and decoded by the staged MBC decoder
(:class:`~vbc_mbc.stages.pipeline.StagedDecoder`). Per message:
shifts, shift accuracy at 1-3 m and 1-5 m, message accuracy (opened, every symbol right,
closed) and, given the grammar, parsed message accuracy (the messages the receiver's parser
reads, its corrections included, are exactly those sent) with a count of wrong messages (read
but not sent: what a robot would have acted on wrongly). Overall figures, decoder speed
(full-frame search vs ROI, one OpenCV thread; the whole process beside full-frame
Farneback) and a distractor-only run that must open no session. ``quick`` runs a small subset.
Truth comes from the simulator's ground truth: a decoded symbol is matched to the true shift
it overlaps most in time.

Every clip's scene is drawn from a seeded distribution over the simulator's scene factors
(:func:`draw_scene`: the arm's make, the room, walking people right behind the sender, the
camera's azimuth / elevation / roll, lens distortion, rolling shutter, auto exposure, and the
sender's timing: a speed scale and a re-timing controller, :func:`draw_timing`), so the
benchmark covers what real cells show rather than the one scene it was tuned on; the draw
comes from the clip's seed, so the dev and validation splits share no scene. The report
breaks the accuracy down per factor (``overall.by_factor``) and gives the clips off the
protocol's timing their own row (``overall.timing``). ``scenes="narrow"`` renders the first
model's scenes (no factor, the protocol's timing) for comparison.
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
from vbc_mbc.config import DECODERS, DEFAULT_DECODER, REMOVED
from vbc_mbc.encoder import encode
from vbc_mbc.params import MotionParams
from vbc_mbc.senders import SENDER_OPTIONS, sender_options
from vbc_mbc.stages.config import StagedConfig

from vbc_core.bench_messages import split_seed
from vbc_core.lvu import SignalLost, Symbol, Toggle
from vbc_core.progress import bar, write

log = logging.getLogger(__name__)

#: Shift counts of the paper's 13 messages (Table 1).
TABLE1_SHIFTS = (25, 36, 4, 22, 6, 18, 4, 10, 17, 5, 4, 2, 14)
DISTANCES = (1.0, 2.0, 3.0, 4.0, 5.0)
QUICK_DISTANCES = (1.0, 3.0, 5.0)
LIGHTINGS = ("nominal", "dim")
#: Passers-by in a benchmark clip: none, or two lanes.
DISTRACTOR_LEVELS = (0, 2)
#: Distractor lanes of the distractor-only clip (a crowded view: 12 crossing at a time).
DISTRACTOR_ONLY_LANES = 12
#: Scene distributions a benchmark draws from: the widened one, or the first model's.
SCENES = ("wide", "narrow")
#: Azimuth buckets of the per-factor breakdown (|azimuth|, deg).
AZIMUTH_BUCKETS = (10.0, 20.0, 30.0, 40.0)
#: The sender speed scales a clip draws from (issue 28: a speed slider or reduced mode at
#: 0.6x-1.25x the protocol's speed), log-uniform so slowing and speeding weigh alike.
SPEED_SCALE_RANGE = (0.6, 1.25)
#: Share of clips whose sender keeps the protocol's speed (1.0x): the baseline the timed
#: clips are compared with, and a scale a real sender mostly runs at.
PROTOCOL_SPEED_SHARE = 0.5
#: Share of clips whose controller re-times every move (``vbc_mbc.timing.SenderTiming``:
#: its own cruise speed and profile, 0.1-0.3 s extra rest after every move, 0.1-0.2 s servo
#: lag), drawn independently of the speed: so a third of the clips keep the protocol's
#: timing and the rest are speed scaled, re-timed or both.
RETIME_SHARE = 1 / 3
#: The timing keys of a drawn scene (the rest are ``vbc_sim`` options).
TIMING_KEYS = ("speed_scale", "retime")
#: The target on clips off the protocol's timing (issue 28): messages exact, none wrong.
TIMING_TARGET_PCT = 97.0


def draw_timing(seed: int) -> dict[str, Any]:
    """The sender timing of the clip with scene seed ``seed``: ``speed_scale`` (1.0, or
    log-uniform in :data:`SPEED_SCALE_RANGE`) and ``retime`` (whether its controller
    re-times its moves; the controller itself is drawn from the same seed by
    ``vbc_mbc.timing``). A stream of its own, so the other factors of a seed are the ones
    :func:`draw_scene` drew before timing was a factor."""
    rng = np.random.default_rng([int(seed), 0x71BE])
    lo, hi = np.log(SPEED_SCALE_RANGE[0]), np.log(SPEED_SCALE_RANGE[1])
    scale = 1.0 if rng.random() < PROTOCOL_SPEED_SHARE else float(np.exp(rng.uniform(lo, hi)))
    return {"speed_scale": round(min(max(scale, SPEED_SCALE_RANGE[0]), SPEED_SCALE_RANGE[1]), 3),
            "retime": bool(rng.random() < RETIME_SHARE)}


def draw_scene(seed: int, distractors: int = 0) -> dict[str, Any]:
    """The scene factors of the clip with scene seed ``seed`` (``vbc_sim`` options).

    The ranges are what a receiver meets in a cell (issue 28): any of three arm makes, a
    room or a cluttered collage behind, articulated passers-by (in half of the clips with
    passers-by, most of them walk right behind the sender; in a fifth, some briefly in front),
    another arm at work in a third of the clips, the camera up to 40 deg to the side and 20
    deg above or below, rolled by up to 3 deg, a webcam lens (mild barrel), a rolling shutter
    of up to 33 ms, an auto exposure that hunts, and the sender's timing
    (:func:`draw_timing`: ``speed_scale``, ``retime``). Validation draws from the same
    distribution with its own seeds.
    """
    rng = np.random.default_rng([int(seed), 0x5CE2E])
    arm = ("ur", "industrial", "cobot")[int(rng.integers(3))]
    background = "room" if rng.random() < 0.6 else "texture"
    near = float(rng.uniform(0.5, 0.9)) if distractors and rng.random() < 0.5 else 0.0
    front = 0.2 if distractors and rng.random() < 0.2 else 0.0
    robots = 1 if rng.random() < 1 / 3 else 0
    return {
        "arm": arm, "background": background, "people": "articulated",
        "distractor_near_fraction": round(near, 3), "distractor_front_fraction": front,
        "robots": robots, "robot_arms": "random",
        "azimuth_deg": round(float(rng.uniform(-40.0, 40.0)), 2),
        "elevation_deg": round(float(rng.uniform(-20.0, 20.0)), 2),
        "roll_deg": round(float(rng.uniform(-3.0, 3.0)), 2),
        "lens_k1": round(float(rng.uniform(-0.15, 0.05)), 4),
        "lens_k2": round(float(rng.uniform(-0.03, 0.03)), 4),
        "rolling_shutter_s": round(float(rng.uniform(0.0, 0.033)), 4),
        "auto_exposure": round(float(rng.uniform(0.3, 0.9)), 3),
        "exposure_drift": round(float(rng.uniform(0.0, 0.06)), 4),
        **draw_timing(seed),
    }


class BenchError(ValueError):
    """Bad benchmark input (an empty message list, a symbol that is not an LVU count)."""


def default_messages(seed: int = 7) -> list[tuple[str, list[int], str]]:
    """Stand-in messages with Table 1's shift counts and LVU values 1-5 (seeded).

    The lead replaces these with the grammar's 13 messages; any LVU lists work.
    """
    rng = np.random.default_rng(seed)
    return [(f"M{i + 1:02d}", [int(k) for k in rng.integers(1, 6, n)], "")
            for i, n in enumerate(TABLE1_SHIFTS)]


def _match(truth: list[dict], symbols: list[Symbol]) -> list[int | None]:
    """For each true shift, the decoded LVU that overlaps it most in frames (or None)."""
    return [None if s is None else s.lvu for s in match_symbols(truth, symbols)]


def match_symbols(truth: list[dict], symbols: list[Symbol]) -> list[Symbol | None]:
    """For each true shift, the decoded symbol that overlaps it most in frames (or None);
    each symbol is matched once, the largest overlaps first."""
    pairs = []
    for i, s in enumerate(truth):
        for j, d in enumerate(symbols):
            if d.frame_start is None or d.frame_end is None:
                continue
            ov = min(s["frame_end"], d.frame_end) - max(s["frame_start"], d.frame_start)
            if ov > 0:
                pairs.append((ov, i, j))
    pairs.sort(reverse=True)
    got: list[Symbol | None] = [None] * len(truth)
    used: set[int] = set()
    for _, i, j in pairs:
        if got[i] is None and j not in used:
            got[i] = symbols[j]
            used.add(j)
    return got


def check_decoder(decoder: str) -> None:
    """Refuse a decoder the benchmark cannot run (a removed one: the line that says so)."""
    if isinstance(decoder, str) and decoder in REMOVED:
        raise BenchError(REMOVED[decoder])
    if not isinstance(decoder, str) or decoder not in DECODERS:
        raise BenchError(f"unknown mbc decoder {str(decoder)[:30]!r} ({' or '.join(DECODERS)})")


def new_decoder(config: StagedConfig | None = None, decoder: str = DEFAULT_DECODER) -> Any:
    """The benchmark's decoder: the staged one on ``config`` (None: its defaults)."""
    from vbc_mbc.stages.pipeline import StagedDecoder

    check_decoder(decoder)
    return StagedDecoder(config)


def decode_clip(frames: Any, config: StagedConfig | None = None, decoder: str = DEFAULT_DECODER
                ) -> dict[str, Any]:
    """Decode frames; events plus time spent per mode (search / ROI).

    Wall seconds (``t_*``) and this process's CPU seconds (``c_*``): CPU seconds are what
    one core spends decoding; on a shared machine the wall clock also counts the time other
    jobs hold the core (measured: three busy processes on this 2-core machine halved the
    wall-clock rate of a decode and cut its CPU-time rate by 16 %).

    A session that opens on a cross found in the buffered frames measures the buffered
    frames after it in its window within that one call (its catch-up): those frames and
    their seconds count as the window's, not the search's (before session 24 they were
    billed to the one search frame).
    """
    dec = new_decoder(config, decoder)
    events: list[Any] = []
    t_search = t_roi = c_search = c_roi = 0.0
    n_search = n_roi = 0
    for index, t, frame in frames:
        locked = dec.locked
        t0, c0 = time.perf_counter(), time.process_time()
        k0, kt0, kc0 = dec.catch_up_frames, dec.catch_up_seconds, dec.catch_up_cpu
        events.extend(dec.process(frame, t, index))
        dt, dc = time.perf_counter() - t0, time.process_time() - c0
        if locked:
            t_roi += dt
            c_roi += dc
            n_roi += 1
        else:
            # A session opened on a cross in the buffer measures the buffered frames after
            # it in its window within this call: window frames, counted as such.
            kt, kc = dec.catch_up_seconds - kt0, dec.catch_up_cpu - kc0
            t_roi += kt
            c_roi += kc
            n_roi += dec.catch_up_frames - k0
            t_search += dt - kt
            c_search += dc - kc
            n_search += 1
    events.extend(dec.finish())
    return {"events": events, "trace": dec.trace(), "t_search": t_search, "n_search": n_search,
            "t_roi": t_roi, "n_roi": n_roi, "c_search": c_search, "c_roi": c_roi,
            "catch_up_frames": dec.catch_up_frames, "catch_up_cpu": dec.catch_up_cpu}


def score_clip(truth: list[dict], events: list[Any]) -> dict[str, Any]:
    """Shift and message correctness of one decoded clip."""
    symbols = [e for e in events if isinstance(e, Symbol)]
    opens = [e for e in events if isinstance(e, Toggle) and e.info.get("opens")]
    closes = [e for e in events if isinstance(e, Toggle) and not e.info.get("opens")]
    lost = [e for e in events if isinstance(e, SignalLost)]
    want = [s["lvu"] for s in truth]
    got = _match(truth, symbols)
    correct = sum(1 for a, b in zip(want, got, strict=True) if a == b)
    message_ok = (len(opens) == 1 and len(closes) == 1 and not lost
                  and [s.lvu for s in symbols] == want)
    return {"shifts": len(want), "correct": correct, "message_ok": message_ok,
            "decoded": [s.lvu for s in symbols], "expected": want,
            "raw": [round(float(s.raw or 0.0), 3) for s in symbols],
            "opened": len(opens), "closed": len(closes),
            "lost": [e.reason for e in lost]}


def bench_scene(lvus: list[int] | None, distance: float, lighting: str, distractors: int,
           seed: int, fps: float, motion: MotionParams, duration: float | None = None,
           scene: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
    """The ``vbc_sim.Scene`` of a clip and its sender's timing record; ``scene``: its factors
    (:func:`draw_scene`). Its ``speed_scale`` / ``retime`` time the encoded path
    (``vbc_mbc.timing.execute``, the controller drawn from ``seed``) before it is rendered,
    so the ground truth (shifts, frames) is the executed path's; the LVUs are the message's.
    The record: the scale, whether re-timed, and the controller's ``lag``, ``cruise``,
    ``profile`` (the protocol's timing: scale 1, not re-timed, no lag)."""
    from vbc_mbc.timing import SenderTiming, execute
    from vbc_sim import Scene, SimParams

    options = dict(scene or {})
    timing = SenderTiming(speed_scale=float(options.pop("speed_scale", 1.0)),
                          retime=bool(options.pop("retime", False)), seed=int(seed))
    traj = encode(lvus, motion) if lvus is not None else None
    record: dict[str, Any] = {"speed_scale": timing.speed_scale, "retime": timing.retime,
                              "lag": 0.0, "cruise": 1.0, "profile": None}
    if traj is not None and not timing.nominal:
        traj, ctl = execute(traj, timing)
        record.update(lag=round(ctl.lag, 4), cruise=round(ctl.cruise, 4),
                      profile=ctl.profile if timing.retime else None)
    background = options.pop("background", "texture")
    if duration:
        options["duration_s"] = duration
    return (Scene(traj, distance=distance, lighting=lighting, fps=fps, distractors=distractors,
                  seed=seed, background=background, params=SimParams(**options)), record)


def _clip(lvus: list[int] | None, distance: float, lighting: str, distractors: int,
          seed: int, fps: float, motion: MotionParams, duration: float | None = None,
          scene: dict[str, Any] | None = None) -> tuple[Any, list[dict]]:
    sc, _timing = bench_scene(lvus, distance, lighting, distractors, seed, fps, motion,
                              duration, scene)
    truth = sc.ground_truth().shifts if lvus is not None else []
    return sc.frames(), truth


def scene_facts(gt: Any, timing: dict[str, Any] | None = None) -> dict[str, Any]:
    """What the per-factor breakdown groups a clip by, from its ground truth and its
    sender's timing record (:func:`bench_scene`)."""
    opts = gt.options
    behind = any(d["kind"] == "person" and d["crosses_window"] and not d["in_front"]
                 for d in gt.distractors)
    return {"arm": gt.scene.get("arm"), "background": gt.scene.get("background"),
            "azimuth_deg": opts.get("azimuth_deg", 0.0),
            "elevation_deg": opts.get("elevation_deg", 0.0),
            "people_behind": behind,
            "people_in_front": any(d["in_front"] for d in gt.distractors),
            "robots": len(gt.robots),
            **(timing or {"speed_scale": 1.0, "retime": False})}


def clip_specs(msgs: Sequence[tuple[str, Sequence[int], str]], dists: Sequence[float],
               base: int = 0, scenes: str = "wide") -> list[dict]:
    """The benchmark's clips: every message x distance x lighting x distractor level.

    ``k`` numbers them from 1; each clip's scene seed is ``base + 1000 * message index + k``
    (``base``: the split's seed, :func:`vbc_core.bench_messages.split_seed`); its ``scene``
    holds the factors :func:`draw_scene` draws from that seed (``scenes="narrow"``: none).
    """
    if scenes not in SCENES:
        raise BenchError(f"unknown scenes {scenes!r} (known: {', '.join(SCENES)})")
    specs: list[dict] = []
    for mi, (name, lvus, _text) in enumerate(msgs):
        for dist in dists:
            for light in LIGHTINGS:
                for nd in DISTRACTOR_LEVELS:
                    seed = base + 1000 * mi + len(specs) + 1
                    specs.append({"k": len(specs) + 1, "name": name, "lvus": list(lvus),
                                  "distance": dist, "lighting": light, "distractors": nd,
                                  "seed": seed,
                                  "scene": draw_scene(seed, nd) if scenes == "wide" else {}})
    return specs


def clip_label(clip: dict) -> str:
    """``M04 3 m dim distractors=2``: a clip (spec or result) for people."""
    return (f"{clip.get('message', clip.get('name'))} {clip['distance']:g} m {clip['lighting']} "
            f"distractors={clip['distractors']}")


def _fps(n: int, t: float) -> float | None:
    return round(n / t, 1) if t > 0 and n > 0 else None


def _pct(num: int, den: int) -> float | None:
    return round(100.0 * num / den, 2) if den else None


def run_bench(quick: bool = False, out: str | None = None,
              messages: Sequence[tuple[str, Sequence[int], str]] | None = None,
              progress: bool = False, config: StagedConfig | dict | None = None,
              distances: Sequence[float] | None = None, fps: float = 30.0, seed: int = 0,
              distractor_seconds: float | None = None, jobs: int = 1, grammar: Any = None,
              split: str = "dev", decoder: str = DEFAULT_DECODER, scenes: str = "wide",
              whole_process_seconds: float | None = None, **_: Any) -> dict:
    """Run the benchmark; returns (and writes to ``out`` as JSON) the results.

    ``split`` ("dev" or "validation", see ``vbc_core.bench_messages``) picks the scene seeds:
    the validation split's lie above ``VALIDATION_SEED_BASE``, so no scene layout (window
    position, background, passers-by) is shared with dev. The caller passes the split's
    messages (``bench_messages(grammar, split)``); the result names the split.
    ``scenes``: "wide" draws each clip's scene factors (:func:`draw_scene`, also the
    distractor-only clip's), "narrow" renders the first model's scenes.

    With ``grammar`` (and ``messages`` whose texts it reads) every clip's events also go
    through the grammar parser, as ``vbc decode`` does, and are scored as messages.

    ``decoder`` names the MBC decoder (``vbc bench --decoder``: "staged", the only one; the
    removed legacy one is refused in one line); ``config`` is its configuration (a
    :class:`~vbc_mbc.stages.config.StagedConfig` or its nested tables, ``--config``). The
    tables may also hold ``vbc decode``'s sender options (``max_senders``, as in a decode
    config): they are checked and not used, said in a warning (the benchmark reads every
    one-sender clip with one decoder and its two-sender scenes with a coordinator of up to
    four senders).

    ``jobs`` > 1 renders and decodes that many clips at once in worker processes (each
    decoder still single-threaded, so its frames per second stay comparable as long as
    ``jobs`` does not exceed the machine's idle cores).

    ``speed.whole_process`` is ``vbc decode``'s whole process on a busy scene with no
    sender (``whole_process_seconds`` of it: 20 s quick, 60 s else; 0: not run), beside
    full-frame Farneback on the same frames (:func:`vbc_bench.whole.whole_process`);
    ``speed.table`` puts it next to the window's rate and Farneback's.
    """
    check_decoder(decoder)
    if not isinstance(config, StagedConfig):
        config = dict(config or {})
        given = sorted(k for k in config if k in SENDER_OPTIONS)
        senders = sender_options(config)  # popped from config; a bad value: one line
        if given:
            log.warning("the benchmark does not use %s from its config (each one-sender clip "
                        "is read by one decoder, the two-sender scenes by a coordinator of up "
                        "to four senders)", ", ".join(f"{k} = {senders[k]}" for k in given))
    cfg = config if isinstance(config, StagedConfig) else StagedConfig.from_mapping(config)
    msgs = [(str(n), [int(getattr(k, "lvu", k)) for k in lv], str(tx))
            for n, lv, tx in (messages if messages is not None else default_messages())]
    if not msgs:
        raise BenchError("the benchmark needs at least one message")
    if quick:
        msgs = sorted(msgs, key=lambda m: len(m[1]))[:3]
    dists = tuple(distances) if distances else (QUICK_DISTANCES if quick else DISTANCES)
    distractor_levels = DISTRACTOR_LEVELS
    motion = MotionParams()
    base = split_seed(split, seed)
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    started = time.perf_counter()
    try:
        specs = clip_specs(msgs, dists, base, scenes)
        speed = {"search": [0.0, 0, 0.0], "roi": [0.0, 0, 0.0]}
        done: dict[int, dict] = {}
        sent = _sent_texts(grammar, msgs)
        with bar(len(specs), progress, desc=f"bench mbc {split}", unit="clip") as pbar:
            for k, clip, timing, events in _map_clips(specs, cfg, fps, motion, jobs, decoder):
                if sent is not None:
                    clip.update(score_parsed(grammar, sent[clip["message"]], events))
                done[k] = clip
                for mode in ("search", "roi"):
                    for j in range(3):
                        speed[mode][j] += timing[mode][j]
                # one line per clip with what the summary counts, so that a run cut short
                # can still be read (its timing facts included)
                sc = clip["scene"]
                parsed = ("" if "parsed_ok" not in clip else
                          f", parsed {'ok' if clip['parsed_ok'] else 'no'}, "
                          f"{len(clip['wrong_messages'])} wrong")
                log.info("[%d/%d] %s %s", len(done), len(specs), clip_label(clip),
                         f"{clip['correct']}/{clip['shifts']} shifts, message "
                         f"{'ok' if clip['message_ok'] else 'WRONG'}{parsed}; speed "
                         f"{sc.get('speed_scale', 1.0):g}x, retime "
                         f"{'yes' if sc.get('retime') else 'no'}")
                pbar.set_postfix_str(clip_label(clip), refresh=False)
                pbar.update(1)
        clips = [done[k] for k in sorted(done)]
        result = _summarise(msgs, clips, dists)
        result["speed"] = {
            "dis": {"full_frame_fps": _fps(speed["search"][1], speed["search"][0]),
                    "roi_fps": _fps(speed["roi"][1], speed["roi"][0]),
                    "full_frame_fps_cpu": _fps(speed["search"][1], speed["search"][2]),
                    "roi_fps_cpu": _fps(speed["roi"][1], speed["roi"][2]),
                    "source": "every benchmark clip"},
        }
        result["speed"]["side_by_side"] = _speed_side_by_side(msgs, cfg, fps, motion, base,
                                                              decoder)
        wp_secs = (whole_process_seconds if whole_process_seconds is not None
                   else 20.0 if quick else 60.0)
        if wp_secs > 0:
            from .whole import whole_process

            wp = whole_process(decoder, cfg.to_dict(), wp_secs, base + 888, fps,
                               grammar=grammar, progress=progress)
            result["speed"]["whole_process"] = wp
            result["speed"]["table"] = speed_table(result["speed"], decoder)
        secs = distractor_seconds or (60.0 if quick else 600.0)
        result["distractor_only"] = _distractor_only(cfg, secs, fps, motion, base, progress,
                                                     decoder, scenes)
        result["two_senders"] = two_senders(msgs, cfg, dists, fps, motion, base, grammar,
                                            progress, decoder)
        result["config"] = cfg.to_dict()
        result["split"] = split
        result["decoder"] = decoder
        result["protocol"] = {"split": split, "scenes": scenes, "seed_base": base,
                              "distances_m": list(dists),
                              "lightings": list(LIGHTINGS),
                              "distractors": list(distractor_levels), "fps": fps,
                              "sender_timing": ({"speed_scale": list(SPEED_SCALE_RANGE),
                                                 "protocol_speed_share": PROTOCOL_SPEED_SHARE,
                                                 "retime_share": round(RETIME_SHARE, 4)}
                                                if scenes == "wide" else "protocol"),
                              "quick": quick, "opencv_threads": 1, "jobs": jobs,
                              "messages": {n: lv for n, lv, _ in msgs}}
        result["clips"] = clips
        result["wall_seconds"] = round(time.perf_counter() - started, 1)
    finally:
        cv2.setNumThreads(threads)
    if out:
        Path(out).write_text(json.dumps(result, indent=2) + "\n")
    return result


def speed_table(speed: dict[str, Any], decoder: str) -> list[dict[str, Any]]:
    """The bench's speed figures side by side (frames per CPU second, one OpenCV thread):
    the whole ``vbc decode`` process on the busy no-sender scene, the decoder inside a
    locked window (every clip) and full-frame Farneback on the busy scene's frames."""
    wp = speed["whole_process"]
    rows = [{"what": f"whole process ({decoder}), busy scene, no sender",
             "fps_cpu": wp["fps_cpu"], "x_farneback": wp["x_farneback"],
             "target": ">= 150 FPS, <= 0.15x"},
            {"what": f"locked window ({decoder} decoder, every clip)",
             "fps_cpu": speed["dis"]["roi_fps_cpu"], "x_farneback": None,
             "target": ">= 1000 FPS"},
            {"what": "full-frame Farneback alone, same busy frames",
             "fps_cpu": wp["farneback_full_frame_fps_cpu"], "x_farneback": 1.0,
             "target": ""}]
    farn = wp["farneback_full_frame_fps_cpu"]
    if farn and rows[1]["fps_cpu"]:
        rows[1]["x_farneback"] = round(farn / rows[1]["fps_cpu"], 4)
    return rows


def _sent_texts(grammar: Any, msgs: list[tuple[str, list[int], str]]
                ) -> dict[str, list[str]] | None:
    """Each message name's texts as the parser writes them (None: no grammar, or stand-in
    messages that are not sentences of it)."""
    if grammar is None or not all(tx.strip() for _n, _lv, tx in msgs):
        return None
    from vbc_core.grammar import parse_session
    from vbc_core.grammar.notation import NotationError

    try:
        return {n: [m.text() for m in parse_session(grammar, tx)] for n, _lv, tx in msgs}
    except NotationError:
        log.info("benchmark messages are not sentences of grammar %s: no parsed scores",
                 getattr(grammar, "name", "?"))
        return None


def score_parsed(grammar: Any, sent: list[str], events: list[Any]) -> dict[str, Any]:
    """What the receiver's grammar parser reads from a clip's events, against ``sent``."""
    from vbc_core.grammar.parser import read_messages

    read = read_messages(grammar, events, channel="mbc")
    texts = [m.text for m in read]
    return {"parsed_ok": texts == sent, "parsed": texts,
            "corrections": sum(len(m.corrections) for m in read),
            "wrong_messages": [t for t in texts if t not in sent]}


def _one_clip(spec: dict, cfg: StagedConfig, fps: float, motion: MotionParams,
              decoder: str = DEFAULT_DECODER) -> tuple[int, dict, dict, list]:
    """Render, decode and score one benchmark clip (in this process or a worker)."""
    scene, sender_timing = bench_scene(spec["lvus"], spec["distance"], spec["lighting"],
                                  spec["distractors"], spec["seed"], fps, motion,
                                  scene=spec.get("scene"))
    gt = scene.ground_truth()
    res = decode_clip(scene.frames(), cfg, decoder)
    sc = score_clip(gt.shifts, res["events"])
    clip = {"message": spec["name"], "distance": spec["distance"],
            "lighting": spec["lighting"], "distractors": spec["distractors"], **sc,
            "scene": scene_facts(gt, sender_timing)}
    timing = {"search": (res["t_search"], res["n_search"], res["c_search"]),
              "roi": (res["t_roi"], res["n_roi"], res["c_roi"])}
    return spec["k"], clip, timing, res["events"]


def _worker_init() -> None:
    cv2.setNumThreads(1)


def _worker_clip(args: tuple) -> tuple[int, dict, dict, list]:
    return _one_clip(*args)


def _map_clips(specs: list[dict], cfg: StagedConfig, fps: float, motion: MotionParams,
               jobs: int, decoder: str = DEFAULT_DECODER) -> Any:
    """Results of every clip as they finish: in order here, or from ``jobs`` workers."""
    if jobs <= 1:
        for spec in specs:
            yield _one_clip(spec, cfg, fps, motion, decoder)
        return
    import multiprocessing as mp

    with mp.get_context("spawn").Pool(jobs, initializer=_worker_init) as pool:
        yield from pool.imap_unordered(_worker_clip, [(sp, cfg, fps, motion, decoder)
                                                        for sp in specs])


def _summarise(msgs: list[tuple[str, list[int], str]], clips: list[dict],
               dists: Sequence[float]) -> dict:
    def acc(rows: list[dict]) -> float | None:
        return _pct(sum(r["correct"] for r in rows), sum(r["shifts"] for r in rows))

    def macc(rows: list[dict]) -> float | None:
        return _pct(sum(1 for r in rows if r["message_ok"]), len(rows))

    def pacc(rows: list[dict]) -> float | None:
        return _pct(sum(1 for r in rows if r["parsed_ok"]), len(rows))

    parsed = bool(clips) and all("parsed_ok" in c for c in clips)

    near = [d for d in dists if d <= 3.0]
    per_message = []
    for name, lvus, text in msgs:
        rows = [c for c in clips if c["message"] == name]
        nom = [c for c in rows if c["lighting"] == "nominal"]
        per_message.append({
            "message": name, "text": text, "shifts": len(lvus),
            "shift_accuracy_1_3m": acc([c for c in nom if c["distance"] in near]),
            "shift_accuracy_1_5m": acc(nom),
            "shift_accuracy_dim_1_5m": acc([c for c in rows if c["lighting"] == "dim"]),
            "message_accuracy": macc(rows),
            **({"message_accuracy_parsed": pacc(rows),
                "wrong_messages": sum(len(c["wrong_messages"]) for c in rows)}
               if parsed else {}),
        })
    nominal = [c for c in clips if c["lighting"] == "nominal"]
    dim = [c for c in clips if c["lighting"] == "dim"]
    overall = {
        "shift_accuracy_nominal_1_3m": acc([c for c in nominal if c["distance"] in near]),
        "shift_accuracy_nominal_1_5m": acc(nominal),
        "shift_accuracy_dim_1_5m": acc(dim),
        "shift_accuracy_all": acc(clips),
        "message_accuracy": macc(clips),
        "message_accuracy_nominal": macc(nominal),
        "message_accuracy_dim": macc(dim),
        **({"message_accuracy_parsed": pacc(clips),
            "message_accuracy_parsed_without_distractors":
                pacc([c for c in clips if c["distractors"] == 0]),
            "message_accuracy_parsed_with_distractors":
                pacc([c for c in clips if c["distractors"] > 0]),
            "corrections": sum(c["corrections"] for c in clips),
            "wrong_messages": sum(len(c["wrong_messages"]) for c in clips),
            "clips_with_wrong_messages": sum(1 for c in clips if c["wrong_messages"])}
           if parsed else {}),
        "by_distance": {f"{d:g}": {"nominal": acc([c for c in nominal if c["distance"] == d]),
                                   "dim": acc([c for c in dim if c["distance"] == d])}
                        for d in dists},
        "with_distractors": acc([c for c in clips if c["distractors"] > 0]),
        "without_distractors": acc([c for c in clips if c["distractors"] == 0]),
        "clips": len(clips),
        "by_factor": by_factor(clips),
        "timing": timing_row(clips),
    }
    return {"overall": overall, "messages": per_message}


def _azimuth_bucket(az: float) -> str:
    lo = 0.0
    for hi in AZIMUTH_BUCKETS:
        if abs(az) <= hi:
            return f"{lo:g}-{hi:g}"
        lo = hi
    return f">{AZIMUTH_BUCKETS[-1]:g}"


def _speed_bucket(scale: float) -> str:
    """A speed scale's bucket: "1" (the protocol's speed), "0.6-0.8", "0.8-1", "1-1.25"."""
    if scale == 1.0:
        return "1"
    lo, hi = SPEED_SCALE_RANGE
    return f"{lo:g}-0.8" if scale < 0.8 else "0.8-1" if scale < 1.0 else f"1-{hi:g}"


def off_protocol_timing(clip: dict) -> bool:
    """Whether a clip's sender is off the protocol's timing (speed scaled or re-timed)."""
    sc = clip.get("scene") or {}
    return float(sc.get("speed_scale", 1.0)) != 1.0 or bool(sc.get("retime", False))


def timing_row(clips: list[dict]) -> dict[str, Any]:
    """Messages exact / parsed / wrong of the clips whose sender is speed scaled or re-timed
    (``timed``) and of those at the protocol's timing (``protocol``), and whether the timed
    ones meet issue 28's target (:data:`TIMING_TARGET_PCT` % exact, no wrong message)."""
    def row(rs: list[dict]) -> dict[str, Any]:
        out: dict[str, Any] = {"clips": len(rs), "exact": sum(1 for r in rs if r["message_ok"]),
                               "exact_pct": _pct(sum(1 for r in rs if r["message_ok"]), len(rs))}
        if rs and all("parsed_ok" in r for r in rs):
            out.update(parsed=sum(1 for r in rs if r["parsed_ok"]),
                       parsed_pct=_pct(sum(1 for r in rs if r["parsed_ok"]), len(rs)),
                       wrong=sum(len(r["wrong_messages"]) for r in rs))
        return out

    timed = [c for c in clips if off_protocol_timing(c)]
    res = {"timed": row(timed), "protocol": row([c for c in clips if not off_protocol_timing(c)]),
           "target_exact_pct": TIMING_TARGET_PCT}
    t = res["timed"]
    res["timed_meets_target"] = (bool(timed) and t["exact_pct"] >= TIMING_TARGET_PCT
                                 and t.get("wrong", 0) == 0)
    return res


def by_factor(clips: list[dict]) -> dict[str, dict[str, dict]]:
    """Message and shift accuracy per scene factor: arm make, |azimuth| bucket, background,
    people right behind the sender or not, another arm in view or not, the sender's speed
    scale bucket and whether its controller re-times its moves (clips without scene facts
    are left out)."""
    keys = {
        "arm": lambda f: str(f["arm"]),
        "azimuth_deg": lambda f: _azimuth_bucket(float(f["azimuth_deg"])),
        "elevation_deg": lambda f: "0-10" if abs(float(f["elevation_deg"])) <= 10 else "10-20",
        "background": lambda f: str(f["background"]),
        "people_behind": lambda f: "yes" if f["people_behind"] else "no",
        "people_in_front": lambda f: "yes" if f["people_in_front"] else "no",
        "robots": lambda f: "yes" if f["robots"] else "no",
        "speed_scale": lambda f: _speed_bucket(float(f.get("speed_scale", 1.0))),
        "retime": lambda f: "yes" if f.get("retime") else "no",
    }
    out: dict[str, dict[str, dict]] = {}
    rows = [c for c in clips if c.get("scene")]
    for name, key in keys.items():
        groups: dict[str, list[dict]] = {}
        for c in rows:
            groups.setdefault(key(c["scene"]), []).append(c)
        out[name] = {
            g: {"clips": len(rs), "messages_ok": sum(1 for r in rs if r["message_ok"]),
                "message_accuracy": _pct(sum(1 for r in rs if r["message_ok"]), len(rs)),
                "shift_accuracy": _pct(sum(r["correct"] for r in rs),
                                       sum(r["shifts"] for r in rs))}
            for g, rs in sorted(groups.items())}
        for g, rs in groups.items():
            if all("parsed_ok" in r for r in rs):
                out[name][g].update(
                    messages_parsed=sum(1 for r in rs if r["parsed_ok"]),
                    wrong_messages=sum(len(r["wrong_messages"]) for r in rs))
    return out


def _speed_side_by_side(msgs: list[tuple[str, list[int], str]], cfg: StagedConfig,
                        fps: float, motion: MotionParams, seed: int, decoder: str = DEFAULT_DECODER
                        ) -> dict:
    """The decoder (DIS flow) on one fixed clip, the longest message at 3 m, nominal. (Its
    Farneback twin ran the legacy decoder, the only one with Farneback flow, since removed
    (docs/decoder.md); ``speed.whole_process`` keeps full-frame Farneback as the reference.)"""
    name, lvus, _ = max(msgs, key=lambda m: len(m[1]))
    out: dict[str, Any] = {"clip": f"{name} 3 m nominal"}
    frames, truth = _clip(lvus, 3.0, "nominal", 0, seed + 77, fps, motion)
    res = decode_clip(frames, cfg, decoder)
    sc = score_clip(truth, res["events"])
    out["dis"] = {"full_frame_fps": _fps(res["n_search"], res["t_search"]),
                  "roi_fps": _fps(res["n_roi"], res["t_roi"]),
                  "full_frame_fps_cpu": _fps(res["n_search"], res["c_search"]),
                  "roi_fps_cpu": _fps(res["n_roi"], res["c_roi"]),
                  "correct": sc["correct"], "shifts": sc["shifts"],
                  "message_ok": sc["message_ok"]}
    return out


def _distractor_only(cfg: StagedConfig, seconds: float, fps: float, motion: MotionParams,
                     seed: int, progress: bool, decoder: str = DEFAULT_DECODER,
                     scenes: str = "narrow") -> dict:
    """People and machines crossing an empty view: no session may open."""
    # A fixed crowd (12 lanes: a dozen people and machines in view at once), however long
    # the clip: the lane count is density, and a 10-minute clip must not draw 120 at once.
    n_dis = DISTRACTOR_ONLY_LANES
    factors = draw_scene(seed + 999, n_dis) if scenes == "wide" else None
    frames, _ = _clip(None, 3.0, "nominal", n_dis, seed + 999, fps, motion, duration=seconds,
                      scene=factors)
    res = decode_clip(frames, cfg, decoder)
    ev = res["events"]
    opened = sum(1 for e in ev if isinstance(e, Toggle) and e.info.get("opens"))
    symbols = sum(1 for e in ev if isinstance(e, Symbol))
    log.info("distractor-only %g s: %d sessions opened, %d symbols", seconds, opened, symbols)
    write(f"distractor-only {seconds:g} s: {opened} sessions opened, {symbols} symbols",
          progress)
    return {"seconds": seconds, "distractors": n_dis, "sessions_opened": opened,
            "symbols": symbols, "full_frame_fps": _fps(res["n_search"], res["t_search"]),
            "full_frame_fps_cpu": _fps(res["n_search"], res["c_search"]),
            "passed": opened == 0 and symbols == 0, "scene": factors or {}}


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m vbc_bench.mbc [--quick] [--out F] [--config F.toml] [--distances 1,3]``."""
    import argparse
    import tomllib

    ap = argparse.ArgumentParser(prog="python -m vbc_bench.mbc", description=__doc__)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out")
    ap.add_argument("--decoder", default=DEFAULT_DECODER, choices=DECODERS)
    ap.add_argument("--config", help="TOML file of the staged decoder's tables")
    ap.add_argument("--distances", help="comma-separated metres, e.g. 1,3,5")
    ap.add_argument("--messages", type=int, help="only the first N messages")
    ap.add_argument("--distractor-seconds", type=float)
    args = ap.parse_args(argv)
    config = None
    if args.config:
        with open(args.config, "rb") as fh:
            config = tomllib.load(fh)
    msgs = default_messages()[: args.messages] if args.messages else None
    dists = [float(x) for x in args.distances.split(",")] if args.distances else None
    res = run_bench(quick=args.quick, out=args.out, messages=msgs, progress=True, config=config,
                    distances=dists, distractor_seconds=args.distractor_seconds,
                    decoder=args.decoder)
    print(json.dumps({k: res[k] for k in ("overall", "speed", "distractor_only")}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())


def two_sender_specs(msgs: Sequence[tuple[str, Sequence[int], str]], dists: Sequence[float],
                     base: int) -> list[dict]:
    """The two-sender scenes: each message with the next one's as the second sender, the
    first sender's distance cycling through ``dists``, nominal/dim and no/two passers-by
    alternating; the second sender's window, distance and start drawn from the scene seed
    (``base + 500000 + k``) by ``vbc_sim``."""
    out = []
    for k, (name, lvus, _text) in enumerate(msgs):
        other = msgs[(k + 1) % len(msgs)]
        out.append({"k": k, "names": [name, other[0]], "lvus": [list(lvus), list(other[1])],
                    "distance": dists[k % len(dists)], "lighting": LIGHTINGS[k % 2],
                    "distractors": DISTRACTOR_LEVELS[(k // 2) % 2], "seed": base + 500000 + k})
    return out


#: How far (m, in the sender's plane) a session's window centre may lie from a true sender's
#: window centre to be that sender's (the senders' bodies stand >= 0.4 m apart).
MATCH_M = 0.25


def score_senders(truth: list[dict], events: list[Any], grammar: Any = None,
                  sent: dict[int, list[str]] | None = None) -> dict[str, Any]:
    """Each true sender's session against the events of the sender id whose window holds
    its centre: exact when one session opened and closed there with its LVUs; ``wrong``
    counts messages the grammar reads from a sender id that its sender did not send (and,
    without a grammar, sessions read cleanly with other LVUs)."""
    by_id: dict[str, list[Any]] = {}
    for e in events:
        by_id.setdefault(getattr(e, "sender", ""), []).append(e)
    where: dict[str, tuple[float, float]] = {}
    for sid, evs in by_id.items():
        for e in evs:
            if isinstance(e, Toggle) and e.info.get("opens") and "roi_centre_px" in e.info:
                where.setdefault(sid, tuple(e.info["roi_centre_px"]))
    rows, wrong, owner = [], 0, {}
    for i, tr in enumerate(truth):
        # the nearest sender id not taken, within MATCH_M of the true window centre (the
        # decoder may centre its window off the circle's centre: 0.17 m at 1 m seen)
        ppm = tr["px_per_m"]
        dist = {sid: float(np.hypot(c[0] - tr["window_px"][0], c[1] - tr["window_px"][1]))
                for sid, c in where.items() if sid not in owner}
        sid = min(dist, key=dist.get) if dist else None  # type: ignore[arg-type]
        if sid is not None and dist[sid] > MATCH_M * ppm:
            sid = None
        if sid is not None:
            owner[sid] = i
        sc = score_clip(tr["shifts"], by_id.get(sid, []) if sid else [])
        rows.append({"sender": sid, "message_ok": sc["message_ok"], "decoded": sc["decoded"],
                     "expected": sc["expected"], "distance": tr["distance"]})
    from vbc_core.grammar.parser import read_messages

    for sid, evs in by_id.items():
        i = owner.get(sid)
        if grammar is not None and sent is not None:
            texts = [m.text for m in read_messages(grammar, evs, channel="mbc")]
            wrong += sum(1 for t in texts if i is None or t not in sent.get(i, []))
        elif i is None:
            wrong += sum(1 for e in evs if isinstance(e, Symbol)) > 0
    return {"senders": rows, "both_ok": all(r["message_ok"] for r in rows),
            "wrong_messages": wrong, "sender_ids": sorted(k for k in by_id if k)}


def two_senders(msgs: list[tuple[str, list[int], str]], cfg: StagedConfig,
                dists: Sequence[float], fps: float, motion: MotionParams, base: int,
                grammar: Any = None, progress: bool = False, decoder: str = DEFAULT_DECODER
                ) -> dict[str, Any]:
    """Two senders in view (``vbc simulate --also``), decoded by ``vbc decode``'s
    coordinator of staged decoders on ``cfg``: the share of scenes in which both sessions
    were decoded exact, and the wrong messages (target: >= 95 %, 0 wrong; issue 28)."""
    from vbc_mbc.senders import coordinated_staged
    from vbc_sim import Scene, SenderSpec

    sent_texts = _sent_texts(grammar, msgs)
    rows = []
    cpu = 0.0
    frames_n = 0
    for sp in two_sender_specs(msgs, dists, base):
        first, second = (encode(lv, motion) for lv in sp["lvus"])
        scene = Scene(first, distance=sp["distance"], lighting=sp["lighting"], fps=fps,
                      distractors=sp["distractors"], seed=sp["seed"],
                      also=[SenderSpec(second)])
        truth = scene.ground_truth().senders
        check_decoder(decoder)
        dec = coordinated_staged(cfg, max_senders=4)
        events: list[Any] = []
        for index, t, frame in scene.frames():
            c1 = time.process_time()
            events += dec.process(frame, t, index)
            cpu += time.process_time() - c1
            frames_n += 1
        events += dec.finish()
        sent = ({i: sent_texts[n] for i, n in enumerate(sp["names"])} if sent_texts
                else None)
        sc = score_senders(truth, events, grammar if sent else None, sent)
        rows.append({"messages": sp["names"], "distance": sp["distance"],
                     "lighting": sp["lighting"], "distractors": sp["distractors"], **sc})
        write(f"two senders {sp['names']} {sp['distance']:g} m {sp['lighting']}: "
              f"{'both ok' if sc['both_ok'] else 'NOT both'}, {sc['wrong_messages']} wrong",
              progress)
    return {"scenes": len(rows),
            "both_exact": _pct(sum(1 for r in rows if r["both_ok"]), len(rows)),
            "wrong_messages": sum(r["wrong_messages"] for r in rows),
            "decode_fps_cpu": _fps(frames_n, cpu), "rows": rows}
