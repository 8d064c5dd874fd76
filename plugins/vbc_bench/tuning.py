"""What ``vbc tune`` may vary in the staged MBC decoder (the default), and how one
configuration is scored.

The search space is thirteen fields of the staged decoder's stage tables
(:class:`~vbc_mbc.stages.config.StagedConfig`), named by their dotted path
(``search.gate_k``, ``reader.calibration.max_residual``): the fields that decide what a
stroke, a cross and an arc are (the change gates and the motion threshold of the search and
the window, their stop speeds, the window's shortest stroke, the cross's acceptance in the
search, the look-back and the calibration, the reader's lead-out radius, its clock penalty
and its tip tolerance), each over a range around its default and inside its declared range;
fields that only trade speed (DIS presets, scales, strides) or switch a mechanism off are
left out. A trial's configuration is the nested tables (:func:`nested`), and the best one is
written as ``[decoder]`` with dotted keys (``search.gate_k = 4.2``), which TOML reads as the
same tables: ``vbc decode --config`` reads it as it is.

A configuration is scored on clips of the benchmark's ``dev`` split (``vbc_bench.mbc``): the
same scenes the benchmark renders, ``clips`` of them drawn deterministically (stratified by
condition, see :func:`subset`; the first clips of a trial are as mixed as the rest).
Rendering a clip costs several times its decoding (docs/tuning.md) and every trial decodes
the same clips, so each clip is rendered once into ``cache`` as grey
frames (the decoder's first step turns a colour frame grey; the reading is the same) and
read back memory-mapped by every trial and every worker process.
"""

from __future__ import annotations

import hashlib
import json
import logging
import multiprocessing as mp
import os
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from vbc_mbc.params import MotionParams
from vbc_mbc.stages.config import StagedConfig

from vbc_core.bench_messages import bench_messages, split_seed
from vbc_core.interfaces import ClipScore, TunableParameter, TuningSpec
from vbc_core.lvu import Symbol

from .mbc import (
    DISTANCES,
    _clip,
    _sent_texts,
    clip_label,
    clip_specs,
    decode_clip,
    match_symbols,
    score_clip,
)
from .mbc import score_parsed as _score_parsed

log = logging.getLogger(__name__)

#: Clips per trial when the caller gives no number: two per condition (see ``subset``), so
#: that 20 trials finish on a shared two-core machine (docs/tuning.md, "Measured").
DEFAULT_CLIPS = 8
#: The permutation that draws the subset (fixed: every call sees the same clips, in order).
SUBSET_SEED = 0x7E5E
FPS = 30.0

PARAMETERS: tuple[TunableParameter, ...] = (
    TunableParameter("search.gate_k", 2.5, 6.0),
    TunableParameter("search.threshold", 0.02, 0.15, log=True),
    TunableParameter("search.v_stop", 0.06, 0.25, log=True),
    TunableParameter("search.cross_length_tolerance", 0.4, 0.8),
    TunableParameter("window.gate_k", 2.5, 6.0),
    TunableParameter("window.threshold", 0.02, 0.15, log=True),
    TunableParameter("window.v_stop", 0.06, 0.25, log=True),
    TunableParameter("window.min_stroke", 0.4, 0.8),
    TunableParameter("lookback.max_residual", 0.2, 0.45),
    TunableParameter("reader.lead_out_r", 0.45, 0.7),
    TunableParameter("reader.clock_penalty", 0.4, 0.95),
    TunableParameter("reader.tip_tolerance", 0.25, 0.6),
    TunableParameter("reader.calibration.max_residual", 0.15, 0.4),
)


def flat(config: StagedConfig) -> dict[str, Any]:
    """Every field of ``config`` under its dotted path (``{"search.gate_k": 4.0, ...}``)."""
    out: dict[str, Any] = {}

    def walk(prefix: str, table: dict[str, Any]) -> None:
        for k, v in table.items():
            if isinstance(v, dict):
                walk(f"{prefix}{k}.", v)
            else:
                out[prefix + k] = v

    walk("", config.to_dict())
    return out


def nested(config: dict[str, Any]) -> dict[str, Any]:
    """Dotted paths back to the stage tables :meth:`StagedConfig.from_mapping` takes (a key
    without a dot stays where it is, so the staged decoder names it if it is unknown)."""
    out: dict[str, Any] = {}
    for key, value in config.items():
        *tables, name = key.split(".")
        here = out
        for t in tables:
            here = here.setdefault(t, {})
        here[name] = value
    return out


def subset(split: str, clips: int | None, grammar: Any) -> tuple[list[dict], list[tuple]]:
    """The clip specs a trial decodes (in order) and the split's messages.

    Stratified: the clips of each condition (lighting x distractor level, equally many in
    the benchmark) in a fixed random order, the conditions taken in turn, so that any first
    ``clips`` of them hold every condition equally (a plain draw of 8 held 2 clips with
    passers-by, where the benchmark's failures are) over random messages and distances.
    """
    msgs = bench_messages(grammar, split)
    specs = clip_specs(msgs, DISTANCES, split_seed(split))
    rng = np.random.default_rng(SUBSET_SEED)
    cells: dict[tuple, list[dict]] = {}
    for sp in specs:
        cells.setdefault((sp["distractors"], sp["lighting"]), []).append(sp)
    shuffled = [[cell[i] for i in rng.permutation(len(cell))] for _, cell in sorted(cells.items())]
    order = [c[i] for i in range(max(map(len, shuffled))) for c in shuffled if i < len(c)]
    n = DEFAULT_CLIPS if clips is None else int(clips)
    n = len(order) if n <= 0 else min(n, len(order))
    return order[:n], msgs


def _source_digest() -> str:
    """A digest of the code a rendered clip depends on (the simulator, the encoder and the
    sender timing)."""
    import vbc_mbc.encoder
    import vbc_mbc.params
    import vbc_mbc.timing
    import vbc_sim

    h = hashlib.sha256()
    files = sorted(Path(vbc_sim.__file__).parent.glob("*.py"))
    files += [Path(m.__file__) for m in (vbc_mbc.encoder, vbc_mbc.params, vbc_mbc.timing)]
    for f in files:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _key(spec: dict, digest: str) -> str:
    what = {k: spec[k] for k in ("lvus", "distance", "lighting", "distractors", "seed")}
    what["scene"] = spec.get("scene") or {}
    what.update(fps=FPS, motion=MotionParams().to_dict(), code=digest)
    return hashlib.sha256(json.dumps(what, sort_keys=True).encode()).hexdigest()[:24]


def default_cache() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "vbc" / "clips"


def _render(spec: dict, folder: Path, key: str) -> None:
    """Render one clip's grey frames and truth into ``folder`` (atomically: a worker that
    renders the same clip at the same time leaves the same files)."""
    cv2.setNumThreads(1)
    frames, truth = _clip(spec["lvus"], spec["distance"], spec["lighting"],
                          spec["distractors"], spec["seed"], FPS, MotionParams(),
                          scene=spec.get("scene"))
    grey, times = [], []
    for _index, t, frame in frames:
        grey.append(cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY))
        times.append(t)
    store_frames(folder, key, np.stack(grey), {"t": times, "truth": truth})


def store_frames(folder: Path, key: str, frames: np.ndarray, meta: dict[str, Any]) -> None:
    """Keep rendered ``frames`` (one array, frame first) as ``key.npy`` and ``meta`` (JSON)
    as ``key.json`` in ``folder``, each written whole and then renamed: a worker that
    stores the same clip at the same time leaves the same files, and a stopped render
    leaves none that :func:`load_frames` would read."""
    folder.mkdir(parents=True, exist_ok=True)
    for name, write in ((f"{key}.npy", lambda fh: np.save(fh, frames)),
                        (f"{key}.json", lambda fh: fh.write(json.dumps(meta).encode()))):
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".part")
        with os.fdopen(fd, "wb") as fh:
            write(fh)
        os.replace(tmp, folder / name)


def load_frames(folder: Path, key: str) -> tuple[np.ndarray, dict[str, Any]] | None:
    """The frames (memory-mapped) and meta that :func:`store_frames` kept, or None."""
    npy, meta = folder / f"{key}.npy", folder / f"{key}.json"
    if not (npy.exists() and meta.exists()):
        return None
    return np.load(npy, mmap_mode="r"), json.loads(meta.read_text())


def _load(spec: dict, folder: Path, digest: str) -> tuple[Iterator, list[dict]]:
    key = _key(spec, digest)
    cached = load_frames(folder, key)
    if cached is None:
        _render(spec, folder, key)
        cached = load_frames(folder, key)
    if cached is None:
        raise OSError(f"clip {key} is not in {folder} after rendering it")
    grey, meta = cached
    frames = ((i, t, np.asarray(grey[i])) for i, t in enumerate(meta["t"]))
    return frames, meta["truth"]


def _render_args(args: tuple) -> None:
    _render(*args)


def prepare(split: str = "dev", clips: int | None = None, grammar: Any = None,
            cache: str | Path | None = None, jobs: int = 1, **_: Any) -> None:
    """Render every clip the trials will decode that is not in ``cache`` yet."""
    folder = Path(cache) if cache else default_cache()
    digest = _source_digest()
    specs, _ = subset(split, clips, grammar)
    todo = [(sp, folder, _key(sp, digest)) for sp in specs
            if not (folder / f"{_key(sp, digest)}.json").exists()]
    if not todo:
        return
    log.info("rendering %d clips into %s", len(todo), folder)
    if jobs <= 1:
        for args in todo:
            _render(*args)
        return
    with mp.get_context("spawn").Pool(min(jobs, len(todo))) as pool:
        for _ in pool.imap_unordered(_render_args, todo):
            pass


def evaluate(config: dict[str, Any] | None = None, split: str = "dev",
             clips: int | None = None, grammar: Any = None, cache: str | Path | None = None,
             **_: Any) -> Iterator[ClipScore]:
    """Decode the split's clips with ``config``; one score per clip, in a fixed order.

    A clip is ``ok`` when the grammar parser reads exactly the messages sent; ``wrong``
    counts the messages it read that were not sent (without parseable message texts: the
    session's symbols must all be right, and a whole session read wrong counts as one).
    """
    cfg = StagedConfig.from_mapping(nested(dict(config or {})))
    folder = Path(cache) if cache else default_cache()
    digest = _source_digest()
    specs, msgs = subset(split, clips, grammar)
    sent = _sent_texts(grammar, msgs)
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        for spec in specs:
            frames, truth = _load(spec, folder, digest)
            events = decode_clip(frames, cfg)["events"]
            label = clip_label(spec)
            prec = precision(truth, events)
            if sent is not None:
                parsed = _score_parsed(grammar, sent[spec["name"]], events)
                yield ClipScore(label, bool(parsed["parsed_ok"]), len(parsed["wrong_messages"]),
                                len(specs), prec)
            else:
                sc = score_clip(truth, events)
                whole = sc["opened"] == 1 and sc["closed"] == 1
                yield ClipScore(label, bool(sc["message_ok"]),
                                int(whole and not sc["message_ok"]), len(specs), prec)
    finally:
        cv2.setNumThreads(threads)


def precision(truth: list[dict], events: list[Any]) -> float:
    """Mean margin of the readings of a clip's true shifts (see :func:`evaluate`), in [0, 1]."""
    if not truth:
        return 0.0
    got = match_symbols(truth, [e for e in events if isinstance(e, Symbol)])
    margins = [0.0 if s is None or s.raw is None
               else max(0.0, 1.0 - 2.0 * abs(float(s.raw) - float(t["lvu"])))
               for t, s in zip(truth, got, strict=True)]
    return sum(margins) / len(margins)


def tuning_spec(parameters: Sequence[TunableParameter] = PARAMETERS) -> TuningSpec:
    return TuningSpec("mbc", tuple(parameters), evaluate=evaluate, prepare=prepare,
                      description=f"{len(parameters)} stroke, cross and arc fields of the "
                      f"staged decoder's tables, scored on {DEFAULT_CLIPS} dev clips by "
                      "default (rendered once, cached)",
                      decoder_defaults=flat(StagedConfig()))
