"""The guide encoder: shows a person what to trace, so a human can send to a robot.

``render_guide(lvus, out)`` writes an animated video (or, for a folder, one image per step)
of the session's path: the circle and cross in grey, the current step highlighted (the
symbol's arc in orange with its direction, or the cross stroke), a dot where the marker
should be now, a "starting in 3, 2, 1" lead and a countdown of the current step. The pace is
the ideal path's (``HUMAN_MOTION``; change it with ``motion={"speed": ...}``).
Console script: ``vbc-human-guide MESSAGE --out guide.mp4`` (or ``--lvus 3,1,2``).
"""

from __future__ import annotations

import argparse
import logging
import math
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from vbc_mbc.encoder import Segment, Trajectory, encode

from .errors import HumanError
from .params import human_motion

log = logging.getLogger(__name__)

_BG = (250, 250, 250)
_GUIDE = (205, 205, 205)
_DONE = (120, 120, 120)
_HIGHLIGHT = (30, 140, 240)
_DOT = (40, 40, 200)
_TEXT = (30, 30, 30)
_FONT = cv2.FONT_HERSHEY_SIMPLEX
_STROKE_NAMES = ("down", "left", "right", "down", "up", "right", "left")


class _Canvas:
    """Metres -> guide pixels, and the static picture (circle, cross) drawn once."""

    def __init__(self, traj: Trajectory, size: tuple[int, int]):
        if traj.params is None:
            raise HumanError("the guide needs an encoder path (with its MotionParams)")
        self.w, self.h = size
        self.r_c, self.d = traj.params.r_c, traj.params.d
        self.scale = 0.33 * self.h / self.r_c
        self.centre = np.array([self.w / 2, self.h / 2 + 0.06 * self.h])
        base = np.full((self.h, self.w, 3), _BG, np.uint8)
        c = self.px((0.0, 0.0))
        cv2.circle(base, c, int(round(self.r_c * self.scale)), _GUIDE, 2, cv2.LINE_AA)
        for tip in ((0, 1), (-1, 0), (0, -1), (1, 0)):
            cv2.line(base, c, self.px((tip[0] * self.d, tip[1] * self.d)), _GUIDE, 2,
                     cv2.LINE_AA)
        self.base = base

    def px(self, xy: Sequence[float]) -> tuple[int, int]:
        return (int(round(self.centre[0] + xy[0] * self.scale)),
                int(round(self.centre[1] - xy[1] * self.scale)))


def _step_text(seg: Segment, nsym: int) -> str:
    if seg.kind == "symbol":
        way = "counter-clockwise" if seg.direction == "ccw" else "clockwise"
        return f"symbol {(seg.symbol or 0) + 1}/{nsym}: {seg.lvu} LVU {way}"
    if seg.kind in ("tc_open", "tc_close"):
        which = "open" if seg.kind == "tc_open" else "close"
        return f"cross ({which}): stroke {(seg.stroke or 0) + 1}/7 {_STROKE_NAMES[seg.stroke or 0]}"
    if seg.kind == "lead_in":
        return "lead-in: straight out to the circle (right)"
    if seg.kind == "lead_out":
        return "lead-out: straight to the top of the cross"
    return "hold still"


def _highlight(img: np.ndarray, cv: _Canvas, seg: Segment, done: float) -> None:
    """Draw the current step: its whole shape in orange, the part already done in grey."""
    if seg.kind == "symbol":
        a0 = math.atan2(seg.start[1], seg.start[0])
        sweep = seg.length / cv.r_c if seg.direction == "ccw" else -seg.length / cv.r_c
        pts = [cv.px((cv.r_c * math.cos(a0 + sweep * u), cv.r_c * math.sin(a0 + sweep * u)))
               for u in np.linspace(0.0, 1.0, 64)]
        arr = np.array(pts, np.int32)
        cv2.polylines(img, [arr], False, _HIGHLIGHT, 6, cv2.LINE_AA)
        cut = max(1, int(round(done * (len(pts) - 1))) + 1)
        cv2.polylines(img, [arr[:cut]], False, _DONE, 6, cv2.LINE_AA)
        cv2.arrowedLine(img, pts[-4], pts[-1], _HIGHLIGHT, 6, cv2.LINE_AA, tipLength=1.0)
    else:
        a, b = cv.px(seg.start), cv.px(seg.end)
        cv2.arrowedLine(img, a, b, _HIGHLIGHT, 5, cv2.LINE_AA, tipLength=0.3)


def _frames(traj: Trajectory, size: tuple[int, int], fps: float, lead_s: float):
    """Yield ``(frame, segment_index_or_None)`` for the whole guide."""
    cv = _Canvas(traj, size)
    moving = [s for s in traj.segments if s.kind != "dwell"]
    nsym = len(traj.symbol_segments())
    total = lead_s + traj.duration + 1.0
    t_path0 = float(traj.t[0])
    for i in range(int(math.ceil(total * fps)) + 1):
        tau = i / fps - lead_s
        img = cv.base.copy()
        current = next((k for k, s in enumerate(moving) if tau < s.t1 - t_path0), None)
        if tau < 0:
            text, sub = "get ready: hold the marker at the top of the cross", \
                f"starting in {math.ceil(-tau)}"
            seg = moving[0]
            _highlight(img, cv, seg, 0.0)
        elif current is None:
            text, sub = "done: hold still", ""
        else:
            seg = moving[current]
            start = seg.t0 - t_path0
            done = float(np.clip((tau - start) / max(seg.duration, 1e-6), 0.0, 1.0))
            _highlight(img, cv, seg, done)
            text = _step_text(seg, nsym)
            sub = (f"{max(0.0, seg.t1 - t_path0 - tau):.1f} s" if tau >= start
                   else f"pause, next in {start - tau:.1f} s")
        dot = traj.position(max(0.0, tau) + t_path0)
        cv2.circle(img, cv.px(dot), 9, _DOT, -1, cv2.LINE_AA)
        cv2.putText(img, text, (16, 30), _FONT, 0.6, _TEXT, 2, cv2.LINE_AA)
        if sub:
            cv2.putText(img, sub, (16, 58), _FONT, 0.6, _HIGHLIGHT, 2, cv2.LINE_AA)
        yield img, (None if tau < 0 else current)


def render_guide(lvus: Sequence[Any], out: str | Path, *, motion: Mapping[str, Any] | None = None,
                 fps: float = 30.0, size: tuple[int, int] = (640, 480),
                 lead_s: float = 3.0) -> Path:
    """Write the guide for ``lvus`` to ``out``: a video (.mp4/.avi) or a folder of PNGs.

    A folder (a path without a suffix) gets one image per step, ``NNN.png``, taken as the
    step starts. Returns what was written (the video path, or the folder).
    """
    try:
        traj = encode(list(lvus), human_motion(motion))
    except ValueError as exc:
        raise HumanError(f"cannot guide this session: {exc}") from exc
    if fps <= 0 or lead_s < 0 or min(size) < 64:
        raise HumanError("fps must be > 0, lead_s >= 0 and the size at least 64x64")
    out = Path(out)
    if not out.suffix:
        out.mkdir(parents=True, exist_ok=True)
        last = -1
        for img, step in _frames(traj, size, fps, lead_s):
            if step is not None and step != last:
                cv2.imwrite(str(out / f"{step:03d}.png"), img)
                last = step
        return out
    if not out.parent.exists():
        raise HumanError(f"output folder {out.parent} does not exist")
    codec = "mp4v" if out.suffix.lower() in (".mp4", ".m4v", ".mov") else "MJPG"
    writer = cv2.VideoWriter(str(out), cv2.VideoWriter_fourcc(*codec), fps, size)
    if not writer.isOpened():
        raise HumanError(f"cannot open a video writer for {out}")
    try:
        for img, _ in _frames(traj, size, fps, lead_s):
            writer.write(img)
    finally:
        writer.release()
    log.info("wrote the guide for %s to %s", list(lvus), out)
    return out


def _lvus_from_args(args: argparse.Namespace) -> list[int]:
    if args.lvus:
        try:
            return [int(v) for v in args.lvus.replace(" ", ",").split(",") if v]
        except ValueError as exc:
            raise HumanError(f"--lvus must be whole numbers like 3,1,2: {exc}") from exc
    if not args.message:
        raise HumanError("give a MESSAGE or --lvus")
    from vbc_core.grammar import encode_session, lvus_of, parse_session
    from vbc_core.grammar_files import resolve_grammar

    g = resolve_grammar(args.grammar)
    return lvus_of(encode_session(g, parse_session(g, args.message)))


def main(argv: Sequence[str] | None = None) -> int:
    """``vbc-human-guide``: write the guide video of a message (or of an LVU list)."""
    ap = argparse.ArgumentParser(prog="vbc-human-guide",
                                 description="show a person what to trace to send a message")
    ap.add_argument("message", nargs="?", help="the message, in the grammar's notation")
    ap.add_argument("--lvus", help="the LVU list instead of a message, e.g. 3,1,2")
    ap.add_argument("--grammar", help="grammar name or file (default: the default grammar)")
    ap.add_argument("--out", required=True, help="video (.mp4/.avi) or a folder for images")
    ap.add_argument("--speed", type=float, help="guide pace: marker speed in m/s")
    ap.add_argument("--fps", type=float, default=30.0)
    args = ap.parse_args(argv)
    try:
        lvus = _lvus_from_args(args)
        motion = {"speed": args.speed} if args.speed else None
        path = render_guide(lvus, args.out, motion=motion, fps=args.fps)
    except (ValueError, RuntimeError) as exc:
        print(f"vbc-human-guide: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote the guide for {len(lvus)} symbols to {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
