"""The LBC benchmark: closed-loop encode -> render -> decode over random sessions and scenes.

A session counts as correct only if the decoder emits exactly ``Toggle, Symbol(k1), ...,
Toggle`` with the sent LVUs (no grammar correction), so the figure is the raw message accuracy
the grammar parser starts from. Scenes cover the conditions the decoder must survive: noise,
dim light, dim LED, jittered / variable / dropped frames, 15 and 60 FPS, full-period exposure,
and other lights (steady white and same-colour lamps, same-colour lights blinking at other
rhythms). Decoder time is measured apart from rendering time.
"""

from __future__ import annotations

import json
import logging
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


def bench(
    quick: bool = True,
    out: str | Path | None = None,
    grammar: Any = None,
    messages: list[tuple[str, list[int], str]] | None = None,
    progress: Callable[[str], None] | bool | None = None,
    sessions: int | None = None,
    seed: int = 2026,
    split: str = "dev",
) -> dict:
    """Run the benchmark and return a report (written as JSON to ``out`` if given).

    With ``messages`` (``(name, lvus, text)``, e.g. the CLI's benchmark set) every message is
    sent in every scene (quick: each message once, scenes in turn); without, ``sessions``
    random LVU sessions per scene (default 3 quick, 20 full). With ``grammar`` the decoded
    events also go through the grammar parser and the parsed-message accuracy is reported.
    ``split`` ("dev" or "validation"; the caller passes the split's messages) draws the
    scene seeds from another stream, and the validation split's from [2^30, 2^31), so no
    scene is shared with dev's [0, 2^30).
    """
    say: Callable[[str], None]
    if callable(progress):
        say = progress
    elif progress and enabled():
        say = lambda s: write(s)  # noqa: E731 - a line above the CLI's bar, on a terminal
    else:
        say = log.info
    params = LedParams()
    rng = np.random.default_rng(split_seed(split, seed))
    seed_offset = 1 << 30 if split == "validation" else 0
    names = list(SCENES)
    plan: list[tuple[str, str, list[int], str | None]] = []  # scene, name, lvus, text
    if messages:
        for i, (name, lvus, text) in enumerate(messages):
            for scene in [names[i % len(names)]] if quick else names:
                plan.append((scene, name, list(lvus), text))
    else:
        per_scene = sessions if sessions is not None else (3 if quick else 20)
        for scene in names:
            plan.extend((scene, f"random{i}", random_session(rng), None) for i in range(per_scene))
    report: dict[str, Any] = {
        "modality": "lbc",
        "split": split,
        "params": params.to_dict(),
        "lvu_per_s_mean3": round(params.lvu_per_second(3.0), 3),
        "scenes": {},
    }
    per_scene: dict[str, list[int]] = {name: [0, 0, 0] for name in names}  # ok, total, lost
    correct = parsed_ok = corrections = symbols = symbols_ok = frames_all = 0
    spent_all = video_s = 0.0
    conf_ok: list[float] = []
    conf_bad: list[float] = []
    for scene, name, lvus, text in plan:
        events, spent, frames = decode_clip(lvus, SCENES[scene], params,
                                             seed_offset + int(rng.integers(1 << 30)))
        good = session_correct(events, lvus)
        correct += good
        stats = per_scene[scene]
        stats[0] += good
        stats[1] += 1
        stats[2] += any(isinstance(e, SignalLost) for e in events)
        decoded = [e for e in events if isinstance(e, Symbol)]
        symbols += len(lvus)
        if len(decoded) == len(lvus):
            for e, k in zip(decoded, lvus, strict=True):
                (conf_ok if e.lvu == k else conf_bad).append(e.confidence)
                symbols_ok += e.lvu == k
        spent_all += spent
        frames_all += frames
        video_s += encode(lvus, params).duration
        if grammar is not None and text is not None:
            got, fixed = _parsed_text(grammar, events)
            parsed_ok += got == text
            corrections += fixed
        if not good:
            log.warning("LBC bench %s %s: sent %s, decoded %s", scene, name, lvus, events)
        say(f"lbc {scene} {name}: {'ok' if good else 'WRONG'}")
    for scene, (ok, total, lost) in per_scene.items():
        if total:
            report["scenes"][scene] = {"accuracy": round(ok / total, 4), "sessions": total,
                                       "signal_lost": lost}
    total = len(plan)
    report["sessions"] = total
    report["message_accuracy"] = round(correct / total, 4) if total else 0.0
    if grammar is not None and messages:
        report["parsed_message_accuracy"] = round(parsed_ok / total, 4) if total else 0.0
        report["parser_corrections"] = corrections
    report["symbol_accuracy"] = round(symbols_ok / symbols, 4) if symbols else 0.0
    report["mean_confidence_correct"] = round(float(np.mean(conf_ok)), 4) if conf_ok else None
    report["mean_confidence_wrong"] = round(float(np.mean(conf_bad)), 4) if conf_bad else None
    report["video_seconds"] = round(video_s, 1)
    report["decoder_fps_320x240"] = round(frames_all / spent_all, 1) if spent_all else None
    if out is not None:
        path = Path(out)
        if path.is_dir():
            path = path / "lbc_bench.json"
        path.write_text(json.dumps(report, indent=2))
        report["out"] = str(path)
    return report
