"""The hole clip of the faults tests, over keys from fixed seeds, through the MBC decoder.

The clip of ``tests/faults/test_video_files.py::test_a_hole_in_an_authenticated_session_is_
refused_and_decoding_goes_on``: ``vbc simulate --key K --counter 1 "Atomic -> Halt" --distance
2``, two copies, 30 kB of random bytes over the first copy's middle; the key from
``random.Random(seed).randbytes(32)`` (the link tag's bits, hence the clip, depend on it). A
seed is OK when the damaged copy is ``unauthenticated`` and the next copy authenticated
(counter 1). Clips are kept in ``--dir`` and reused. One JSON line per seed, then the totals:

    python examples/hole_keys.py staged [--seeds 1-10] [--dir /tmp/hole]

(the legacy decoder, once a second choice, was removed: docs/decoder.md)
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import random
from pathlib import Path

import cv2
from vbc_video.sources import FileSource

from vbc_core.cli import main
from vbc_core.link import LinkKey
from vbc_core.link_files import KEY_BYTES, write_key

D = Path("/tmp/hole")

def _write(path: Path, frames: list) -> Path:
    h, w = frames[0].shape[:2]
    wr = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 30.0, (w, h))
    for f in frames:
        wr.write(f)
    wr.release()
    return path


def clip(seed: int) -> tuple[Path, Path]:
    """The key file and the damaged two-copy clip of ``seed`` (made once)."""
    key, two = D / f"k{seed}.key", D / f"two{seed}.mkv"
    if two.exists():
        return key, two
    write_key(key, LinkKey(random.Random(seed).randbytes(KEY_BYTES), "arm1"))
    one = D / f"one{seed}.mkv"
    assert main(["simulate", "--key", str(key), "--counter", "1", "Atomic -> Halt",
                 "--out", str(one), "--distance", "2", "--no-progress"]) == 0
    frames = [f for _, _, f in FileSource(one)]
    _write(D / f"tmp{seed}.mkv", frames * 2)
    _write(D / f"before{seed}.mkv", frames[:len(frames) // 2])
    at = (D / f"before{seed}.mkv").stat().st_size
    data = bytearray((D / f"tmp{seed}.mkv").read_bytes())
    data[at:at + 30_000] = random.Random(7).randbytes(30_000)
    two.write_bytes(bytes(data))
    return key, two


def run(seed: int, decoder: str) -> tuple[bool, dict]:
    """Decode the clip of ``seed``; whether it is OK, and what was seen."""
    key, two = clip(seed)
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(io.StringIO()):
        code = main(["decode", "--key", str(key), str(two), "--json", "--no-progress",
                     "--decoder", decoder])
    ev = [json.loads(line) for line in buf.getvalue().splitlines()]
    auth = [e["counter"] for e in ev if e["event"] == "authenticated"]
    errs = [e["kind"] for e in ev if e["event"] == "error"]
    starts = [e["frame"] for e in ev if e["event"] == "session_start"]
    ends = [(e["frame"], e.get("clean")) for e in ev if e["event"] == "session_end"]
    msgs = [e.get("text") for e in ev if e["event"] == "message"]
    ok = auth == [1] and "unauthenticated" in errs
    return ok, dict(code=code, auth=auth, errs=errs, starts=starts, ends=ends, msgs=msgs)


def main_() -> int:
    global D
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("decoder", choices=("staged",))
    ap.add_argument("--seeds", default="1-10", help="first-last")
    ap.add_argument("--dir", default=str(D))
    a = ap.parse_args()
    D = Path(a.dir)
    D.mkdir(parents=True, exist_ok=True)
    lo, hi = (int(v) for v in a.seeds.split("-"))
    seeds = range(lo, hi + 1)
    for dec in (a.decoder,):
        n = 0
        for s in seeds:
            ok, info = run(s, dec)
            n += ok
            print(json.dumps({"decoder": dec, "seed": s, "ok": ok, **info}), flush=True)
        print(json.dumps({"decoder": dec, "ok": f"{n}/{len(seeds)}"}), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main_())
