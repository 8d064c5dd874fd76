"""Whole-process speed of ``vbc decode`` on a busy scene with no sender (issue 28, item 6).

A receiver spends most of its life in the search: nobody is sending, people walk about.
What it costs there is the whole process -- the video file decoded, the frames converted,
the decoder's search, the parser and the JSON lines written -- not the decoder's flow alone.
:func:`whole_process` renders such a scene with the simulator (640x480, a room behind,
articulated people walking in ``lanes`` lanes at once, another arm at work, no sender), writes
it to a video file as ``vbc simulate`` does, decodes that file through
:func:`vbc_core.cli.decode_stream` (the code ``vbc decode FILE --json`` runs) in this
process, and measures the process's CPU seconds over it: one core's worth of work, whatever
else runs on the machine (the caller sets OpenCV to one thread; CPU time also counts any
thread the video library starts). Beside it, in the same run and on the same frames read
back from the same file, full-frame Farneback flow alone (OpenCV's, the seeds' method, the
parameters of :class:`vbc_mbc.flow.FlowEngine`), the reference the target is stated
against: the whole process should take at most 0.15 of Farneback's time.

Interpreter start-up and imports are not counted (a receiver starts once).
"""

from __future__ import annotations

import io
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import cv2
from vbc_mbc.config import DECODERS, DEFAULT_DECODER
from vbc_mbc.flow import FlowEngine
from vbc_mbc.params import MotionParams

from vbc_core.progress import write

from .mbc import _fps, bench_scene, draw_scene

#: The busy scene's people and machines in view at once (the distractor-only run's crowd).
BUSY_LANES = 12
#: Farneback frames timed at most (its cost per frame hardly depends on the scene, and a
#: 640x480 frame takes it about 80 ms of one core).
FARNEBACK_FRAMES = 150


def busy_scene(seconds: float, seed: int, fps: float = 30.0, lanes: int = BUSY_LANES) -> Any:
    """The ``vbc_sim.Scene`` of a busy view with no sender: the factors :func:`draw_scene`
    draws from ``seed``, with a room behind and ``lanes`` lanes of people and machines."""
    factors = {**draw_scene(seed, lanes), "background": "room"}
    scene, _timing = bench_scene(None, 3.0, "nominal", lanes, seed, fps, MotionParams(),
                                 duration=seconds, scene=factors)
    return scene


def write_video(scene: Any, path: Path, fps: float) -> tuple[int, int, int]:
    """Render ``scene`` into a video file at ``path`` (the ``file`` frame sink: what
    ``vbc simulate --out`` writes); returns the frames written, their width and height."""
    from vbc_core.sources import open_frame_sink

    sink = None
    n = w = h = 0
    try:
        for _index, t, frame in scene.frames():
            if sink is None:
                h, w = frame.shape[:2]
                sink = open_frame_sink(str(path), fps=fps, size=(w, h))
            sink.write(frame, t)
            n += 1
    finally:
        if sink is not None:
            sink.close()
    return n, w, h


def decode_whole(path: Path, decoder: str, config: dict[str, Any] | None = None,
                 grammar: Any = None) -> dict[str, Any]:
    """``vbc decode --modality mbc PATH --json --decoder DECODER`` in this process: CPU and
    wall seconds of the whole decode (file opened, read, decoded, parsed, JSON lines
    written to a discarded stream), frames, sessions and the JSON lines written."""
    from vbc_core.cli import decode_stream
    from vbc_core.grammar_files import resolve_grammar
    from vbc_core.report import EventWriter

    g = grammar if grammar is not None else resolve_grammar(None)
    out = io.StringIO()
    stats: dict[str, Any] = {}
    c0, t0 = time.process_time(), time.perf_counter()
    decode_stream(g, "mbc", str(path), config={**(config or {}), "decoder": decoder},
                  writer=EventWriter(out, as_json=True), progress=False, stats=stats,
                  keep_events=False)
    cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    return {"frames": stats["frames"], "cpu_s": round(cpu, 3), "wall_s": round(wall, 3),
            "sessions": stats["sessions"], "json_lines": len(out.getvalue().splitlines())}


def farneback_full_frame(path: Path, max_frames: int = FARNEBACK_FRAMES) -> dict[str, Any]:
    """Full-frame Farneback flow between consecutive grey frames of the file at ``path``
    (the first ``max_frames`` + 1): the CPU seconds of the flow alone (reading and
    converting the frames is not counted)."""
    engine = FlowEngine("farneback")
    cap = cv2.VideoCapture(str(path))
    prev = None
    cpu = 0.0
    n = 0
    try:
        while n < max_frames:
            ok, frame = cap.read()
            if not ok:
                break
            grey = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
            if prev is not None:
                c0 = time.process_time()
                engine.compute(prev, grey)
                cpu += time.process_time() - c0
                n += 1
            prev = grey
    finally:
        cap.release()
    return {"frames": n, "cpu_s": round(cpu, 3), "fps_cpu": _fps(n, cpu)}


def video_read(path: Path, threads: int = 1) -> dict[str, Any]:
    """The file at ``path`` read as ``vbc decode`` reads it (``FileSource`` with
    ``threads`` video-decoder threads) and each frame converted to grey, nothing else: the
    process's CPU seconds of the video alone."""
    from vbc_video.sources import FileSource

    c0 = time.process_time()
    n = 0
    for _index, _t, frame in FileSource(path, threads=threads):
        cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
        n += 1
    cpu = time.process_time() - c0
    return {"frames": n, "threads": threads, "cpu_s": round(cpu, 3), "fps_cpu": _fps(n, cpu)}


def whole_process(decoder: str = DEFAULT_DECODER, config: dict[str, Any] | None = None,
                  seconds: float = 20.0, seed: int = 0, fps: float = 30.0,
                  lanes: int = BUSY_LANES, farneback_frames: int = FARNEBACK_FRAMES,
                  grammar: Any = None, progress: bool = False) -> dict[str, Any]:
    """The busy no-sender scene's whole-process figure (see the module's docstring).

    ``fps_cpu``: frames per CPU second of the whole decode; ``x_farneback``: its CPU time
    per frame over full-frame Farneback's (the target is <= 0.15 and >= 150 FPS).
    ``config``: the decoder's parameters (``--config``'s table: the staged decoder's nested
    tables).
    """
    scene = busy_scene(seconds, seed, fps, lanes)
    with tempfile.TemporaryDirectory(prefix="vbc-bench-") as tmp:
        path = Path(tmp) / "busy.mkv"
        n, w, h = write_video(scene, path, fps)
        res = decode_whole(path, decoder, config, grammar)
        farn = farneback_full_frame(path, farneback_frames)
    fps_cpu = _fps(res["frames"], res["cpu_s"])
    per_frame = res["cpu_s"] / res["frames"] if res["frames"] else None
    farn_frame = farn["cpu_s"] / farn["frames"] if farn["frames"] else None
    ratio = (round(per_frame / farn_frame, 3) if per_frame is not None and farn_frame
             else None)
    write(f"whole process, {decoder} decoder, {n} busy frames {w}x{h} with no sender: "
          f"{fps_cpu} FPS (CPU), {ratio}x full-frame Farneback ({farn['fps_cpu']} FPS)",
          progress)
    return {"decoder": decoder, "clip": f"{seconds:g} s busy room, {lanes} lanes of people "
            f"and machines, no sender, {w}x{h}, seed {seed}",
            "frames": res["frames"], "fps_cpu": fps_cpu,
            "fps_wall": _fps(res["frames"], res["wall_s"]), "cpu_s": res["cpu_s"],
            "sessions_opened": res["sessions"], "json_lines": res["json_lines"],
            "farneback_full_frame_fps_cpu": farn["fps_cpu"],
            "farneback_frames": farn["frames"], "x_farneback": ratio,
            "opencv_threads": cv2.getNumThreads()}


def main(argv: list[str] | None = None) -> int:
    """``python -m vbc_bench.whole [--decoder staged] [--seconds 20] [--seed 888]
    [--config JSON] [--video FILE [--profile N | --read-threads N ...]] [--render FILE]``:
    one whole-process figure as a JSON line (one OpenCV thread); ``--profile``: where its
    CPU time goes, by function; ``--read-threads``: the video read alone."""
    import argparse
    import json

    ap = argparse.ArgumentParser(prog="python -m vbc_bench.whole", description=__doc__)
    ap.add_argument("--decoder", default=DEFAULT_DECODER, choices=DECODERS)
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--seed", type=int, default=888, help="scene seed (dev: below 1000000)")
    ap.add_argument("--farneback-frames", type=int, default=FARNEBACK_FRAMES)
    ap.add_argument("--config", default="{}", help="decoder parameters as a JSON object")
    ap.add_argument("--video", help="time this video file instead of rendering a scene")
    ap.add_argument("--profile", type=int, default=0, metavar="N",
                    help="with --video: also print the N functions of most CPU time "
                    "(cProfile on CPU time, cumulative; its overhead inflates the figure)")
    ap.add_argument("--read-threads", type=int, nargs="+", metavar="N",
                    help="with --video: only read the file (and convert it to grey) with N "
                    "video-decoder threads (0: the library's choice), one line per N")
    ap.add_argument("--render", metavar="FILE",
                    help="only write the busy scene (--seconds, --seed) to this video file, "
                    "to time it again with --video")
    args = ap.parse_args(argv)
    cv2.setNumThreads(1)
    config = json.loads(args.config)
    if args.render:
        n, w, h = write_video(busy_scene(args.seconds, args.seed), Path(args.render), 30.0)
        print(json.dumps({"video": args.render, "frames": n, "size": [w, h],
                          "seconds": args.seconds, "seed": args.seed}))
        return 0
    if args.video and args.read_threads:
        for threads in args.read_threads:
            print(json.dumps({"video": args.video, **video_read(Path(args.video), threads)}))
        return 0
    if args.video and args.profile:
        import cProfile
        import pstats

        prof = cProfile.Profile(time.process_time)
        res = prof.runcall(decode_whole, Path(args.video), args.decoder, config)
        res["fps_cpu"] = _fps(res["frames"], res["cpu_s"])
        print(json.dumps({"decoder": args.decoder, "video": args.video, "profiled": True,
                          **res}))
        pstats.Stats(prof, stream=sys.stdout).sort_stats("cumulative").print_stats(
            args.profile)
        return 0
    if args.video:
        res = decode_whole(Path(args.video), args.decoder, config)
        farn = farneback_full_frame(Path(args.video), args.farneback_frames)
        res["fps_cpu"] = _fps(res["frames"], res["cpu_s"])
        res["farneback_full_frame_fps_cpu"] = farn["fps_cpu"]
        print(json.dumps({"decoder": args.decoder, "video": args.video, **res}))
        return 0
    print(json.dumps(whole_process(args.decoder, config, args.seconds, args.seed,
                                   farneback_frames=args.farneback_frames)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
