"""The hybrid quick bench's light channel, on cached frames, for more scene seeds.

``vbc_hybrid.bench`` renders every hybrid scene again on each run, and its seeds are fixed.
This renders the hybrid clips of the quick DEV bench (the 2 shortest messages at 1, 3, 5 m,
nominal and dim; the bench's specs, seeds and LED looks, ``seed`` = the bench's ``seed``
argument) once into ``CACHE`` (``.npy``, ~370 MB a clip), then decodes the light channel as
``HybridDecoder`` builds it (``LBC_ON_ARM`` plus the LED's colour; the light decoder gets the
untouched frames, so its events are the bench's ``hybrid_*.lbc`` channel). A clip is OK as
the bench counts it (``channel_ok``: exactly one clean session with the sent LVUs). Usage::

    PYTHONPATH=$PWD:$PWD/plugins python examples/hybrid_light_cached.py CACHE render SEED [k ...]
    PYTHONPATH=$PWD:$PWD/plugins python examples/hybrid_light_cached.py CACHE decode SEED [k ...]
    PYTHONPATH=$PWD:$PWD/plugins python examples/hybrid_light_cached.py - run SEED [k ...]

``run`` renders each clip in memory and decodes it as it comes (no cache: 36 clips do not fit
on a nearly full disk; ``CACHE`` is ignored).

(session 32: seeds 0, 10000, 20000, 36 clips, rendered in ~2.5 min a seed.)
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from vbc_bench.tuning import load_frames, store_frames
from vbc_hybrid.bench import LIGHTINGS, QUICK_DISTANCES, channel_ok, led_look, scene_specs
from vbc_hybrid.decoder import LBC_ON_ARM
from vbc_hybrid.encoder import encode
from vbc_hybrid.simulate import iter_hybrid_frames
from vbc_lbc.decoder import make_decoder

from vbc_core.bench_messages import bench_messages, split_seed
from vbc_core.grammar_files import resolve_grammar
from vbc_core.lvu import Symbol, Toggle


def specs(seed: int, split: str = "dev") -> list[dict[str, Any]]:
    """The quick hybrid bench's scenes for ``seed`` (as ``vbc_hybrid.bench.bench``)."""
    msgs = [(n, [int(getattr(k, "lvu", k)) for k in lv], t)
            for n, lv, t in bench_messages(resolve_grammar(), split)]
    msgs = sorted(msgs, key=lambda m: sum(m[1]))[:2]
    return scene_specs(msgs, QUICK_DISTANCES, LIGHTINGS, split_seed(split, seed))


def _cached(cache: Path, seed: int, k: int) -> tuple[np.ndarray, dict[str, Any]] | None:
    """Clip ``k``'s frames and meta (its spec, LED look and frame times), if rendered
    (``vbc_bench.tuning``'s frame cache; a clip cached before the times moved into its meta
    is rendered again)."""
    cached = load_frames(cache, f"s{seed}_k{k}")
    return cached if cached is not None and "t" in cached[1] else None


def render(cache: Path, seed: int, ks: list[int]) -> None:
    for k, sp in enumerate(specs(seed)):
        if (ks and k not in ks) or _cached(cache, seed, k) is not None:
            continue
        look = led_look(sp["seed"])
        frames, ts = [], []
        for t, frame in _frames(sp, look):
            frames.append(frame.copy())
            ts.append(t)
        store_frames(cache, f"s{seed}_k{k}", np.stack(frames),
                     {**sp, "led": look, "t": [float(t) for t in ts]})
        print("rendered", seed, k, sp["message"], sp["distance"], sp["lighting"], look,
              flush=True)


def _frames(sp: dict[str, Any], look: dict[str, Any]) -> Any:
    """Clip ``sp``'s frames as ``(t, frame)``, rendered now (the frame buffer is reused)."""
    session = encode(sp["expected"], led={"color": look["color"]})
    opts = {a: b for a, b in look.items() if a != "color"}
    for _i, t, frame in iter_hybrid_frames(session, distance=sp["distance"],
                                           lighting=sp["lighting"], seed=sp["seed"], **opts):
        yield float(t), frame


def _decode_clip(seed: int, k: int, sp: dict[str, Any], look: dict[str, Any],
                 frames: Any) -> bool:
    """Decode one clip's ``(t, frame)`` as the hybrid's light channel; print its line."""
    dec = make_decoder(fps=30.0, width=640, height=480,
                       **{**LBC_ON_ARM, "color": look["color"]})
    events: list[Any] = []
    cpu, n = 0.0, 0
    for i, (t, frame) in enumerate(frames):
        c0 = time.process_time()
        events += dec.process(np.ascontiguousarray(frame), t, i)
        cpu += time.process_time() - c0
        n += 1
    events += dec.finish()
    events = [dataclasses.replace(e, channel="lbc") if not e.channel else e for e in events]
    good = channel_ok(events, "lbc", sp["expected"])
    read = " ".join(f"T@{e.frame}" if isinstance(e, Toggle)
                    else f"{e.lvu}({e.confidence:.2f})" if isinstance(e, Symbol)
                    else f"{type(e).__name__}@{e.frame}" for e in events)
    print(f"s{seed} k{k} {sp['message']} {sp['distance']:g} m {sp['lighting']} "
          f"{look['color']}: {'OK' if good else 'FAIL'} sent {sp['expected']} read {read}"
          f" ({1000 * cpu / max(n, 1):.2f} ms/frame CPU)", flush=True)
    return good


def decode(cache: Path | None, seed: int, ks: list[int]) -> int:
    """Decode the cached clips of ``seed`` (``cache`` None: render each one now, in
    memory, and decode it as it comes: no disk needed)."""
    n = ok = 0
    for k, sp in enumerate(specs(seed)):
        if ks and k not in ks:
            continue
        if cache is None:
            look = led_look(sp["seed"])
            frames: Any = _frames(sp, look)
        else:
            cached = _cached(cache, seed, k)
            if cached is None:
                continue
            stack, meta = cached
            look = meta["led"]
            frames = zip((float(t) for t in meta["t"]), stack, strict=True)
        n += 1
        ok += _decode_clip(seed, k, sp, look, frames)
    print(f"seed {seed}: {ok}/{n} light channel exact")
    return 0


def main(argv: list[str]) -> int:
    if len(argv) < 3 or argv[1] not in ("render", "decode", "run"):
        print("usage: hybrid_light_cached.py CACHE render|decode|run SEED [k ...]",
              file=sys.stderr)
        return 2
    cv2.setNumThreads(1)
    seed, ks = int(argv[2]), [int(k) for k in argv[3:]]
    if argv[1] == "run":
        return decode(None, seed, ks)
    cache = Path(argv[0])
    cache.mkdir(parents=True, exist_ok=True)
    if argv[1] == "render":
        render(cache, seed, ks)
        return 0
    return decode(cache, seed, ks)


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
