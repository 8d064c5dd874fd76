"""CPU seconds of ``vbc decode --modality mbc``'s decoder on a clip, at a given max_senders.

    python examples/senders_cost.py CLIP.mkv [MAX_SENDERS ...]

Decodes the clip (frames read first, one OpenCV thread) once per ``MAX_SENDERS`` (default
1 and 4) and prints the CPU seconds, frames per CPU second, and the sessions each sender
id opened (the staged decoder's coordinator). The figures in docs/senders.md come from it
(those before session 34 from the legacy decoder's).
"""

from __future__ import annotations

import sys
import time

import cv2
from vbc_mbc.senders import coordinated_staged
from vbc_video import open_source

from vbc_core.lvu import Symbol, Toggle


def main(argv: list[str]) -> int:
    make = coordinated_staged
    if not argv:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    cv2.setNumThreads(1)
    with open_source(argv[0]) as src:
        frames = list(src)
    for n in [int(x) for x in argv[1:]] or [1, 4]:
        dec = make(max_senders=n)
        events = []
        c0 = time.process_time()
        for index, t, frame in frames:
            events += dec.process(frame, t, index)
        events += dec.finish()
        cpu = time.process_time() - c0
        opened = [(e.sender, e.frame) for e in events
                  if isinstance(e, Toggle) and e.info.get("opens")]
        lvus: dict[str, list[int]] = {}
        for e in events:
            if isinstance(e, Symbol):
                lvus.setdefault(e.sender, []).append(e.lvu)
        print(f"max_senders={n}: {cpu:.2f} CPU s, {len(frames) / cpu:.0f} frames/CPU s, "
              f"sessions opened {opened}, symbols {lvus}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
