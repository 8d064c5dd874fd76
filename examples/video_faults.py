"""Reproduce the video-file measurements of docs/video-io.md.

    python examples/video_faults.py containers CLIP          # what survives truncation
    python examples/video_faults.py concat OUT CLIP [CLIP...] # one video of several clips
    python examples/video_faults.py damage SRC DST [--at 0.5] [--bytes 100000] [--seed 1]

``containers`` writes the first 300 frames of CLIP with each container/codec pair this
OpenCV can write, cuts each file at half its size and counts the frames OpenCV reads back.
``concat`` writes the clips' frames one after the other with mp4v (the container follows
OUT's suffix). ``damage`` copies SRC to DST with random bytes written over it at a fraction
of its size.
"""

from __future__ import annotations

import argparse
import os
import random
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

PAIRS = [(".mp4", "mp4v"), (".mkv", "mp4v"), (".avi", "mp4v"), (".avi", "MJPG"),
         (".mkv", "MJPG"), (".mkv", "FFV1"), (".mkv", "VP80"), (".mkv", "avc1"),
         (".mkv", "H264")]


def _frames(path: str, limit: int | None = None) -> list[np.ndarray]:
    cap = cv2.VideoCapture(path)
    out = []
    while limit is None or len(out) < limit:
        ok, frame = cap.read()
        if not ok:
            break
        out.append(frame)
    cap.release()
    return out


def _count(path: str) -> int | None:
    cap = cv2.VideoCapture(path)
    if not cap.isOpened():
        return None
    n = 0
    while cap.read()[0]:
        n += 1
    cap.release()
    return n


def containers(clip: str) -> None:
    frames = _frames(clip, 300)
    h, w = frames[0].shape[:2]
    print(f"{len(frames)} frames of {clip} ({w}x{h}); each file cut at half its size")
    with tempfile.TemporaryDirectory() as tmp:
        for suffix, codec in PAIRS:
            path = os.path.join(tmp, f"x_{codec}{suffix}")
            t0 = time.monotonic()
            writer = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*codec), 30.0, (w, h))
            if not writer.isOpened():
                print(f"{suffix} {codec}: this OpenCV cannot write it")
                continue
            for f in frames:
                writer.write(f)
            writer.release()
            seconds = time.monotonic() - t0
            data = Path(path).read_bytes()
            cut = path + ".cut" + suffix
            Path(cut).write_bytes(data[: len(data) // 2])
            back = _count(cut)
            print(f"{suffix} {codec}: {len(data) / 1e3:.0f} kB, written in {seconds:.1f} s; "
                  f"whole {_count(path)} frames; cut: "
                  + ("cannot be opened" if back is None else f"{back} frames"))


def concat(out: str, clips: list[str]) -> None:
    writer = None
    n = 0
    for clip in clips:
        for f in _frames(clip):
            if writer is None:
                writer = cv2.VideoWriter(out, cv2.VideoWriter_fourcc(*"mp4v"), 30.0,
                                         (f.shape[1], f.shape[0]))
            writer.write(f)
            n += 1
    if writer is not None:
        writer.release()
    print(f"wrote {out}: {n} frames of {len(clips)} clips")


def damage(src: str, dst: str, at: float, size: int, seed: int) -> None:
    data = bytearray(Path(src).read_bytes())
    start = int(len(data) * at)
    data[start:start + size] = random.Random(seed).randbytes(size)
    Path(dst).write_bytes(bytes(data[: len(Path(src).read_bytes())]))
    print(f"wrote {dst}: {size} random bytes at byte {start} of {len(data)}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    sub.add_parser("containers").add_argument("clip")
    c = sub.add_parser("concat")
    c.add_argument("out")
    c.add_argument("clips", nargs="+")
    d = sub.add_parser("damage")
    d.add_argument("src")
    d.add_argument("dst")
    d.add_argument("--at", type=float, default=0.5)
    d.add_argument("--bytes", type=int, default=100_000)
    d.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    if a.cmd == "containers":
        containers(a.clip)
    elif a.cmd == "concat":
        concat(a.out, a.clips)
    else:
        damage(a.src, a.dst, a.at, a.bytes, a.seed)


if __name__ == "__main__":
    main()
