"""Soak run: live decoding of a looping synthetic stream for minutes, watching memory.

A clip of the paper's M13 session is simulated once, then replayed through the ``replay``
frame source in real time (like a camera) and decoded as ``vbc decode --camera`` does
(:func:`vbc_core.cli.decode_stream`). The result says whether every session sent was found
and read cleanly, and the process's resident memory at the start and the end, and its
highest in the first and the last tenth of the run (memory is flat when these two agree).
``vbc bench --soak MINUTES`` runs it.
"""

from __future__ import annotations

import logging
import math
import os
import resource
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from .grammar import Grammar, MessageDecoded, ParseError, SessionEnded, SessionStarted

log = logging.getLogger(__name__)


def rss_mb() -> float:
    """The process's resident memory now (MB): /proc where there is one, else its peak."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6
    except (OSError, ValueError, IndexError):
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        return peak / 1e6 if sys.platform == "darwin" else peak / 1e3


class _Sampler(threading.Thread):
    """RSS every ``period`` seconds while the run goes on."""

    def __init__(self, period: float) -> None:
        super().__init__(daemon=True)
        self.period = period
        self.samples: list[tuple[float, float]] = []
        self._done = threading.Event()
        self._t0 = time.monotonic()

    def run(self) -> None:
        while not self._done.wait(self.period):
            self.samples.append((time.monotonic() - self._t0, rss_mb()))

    def stop(self) -> None:
        self._done.set()
        self.join()


class _Tally:
    """Counts the events of the run as they come (the run keeps none: memory stays flat)."""

    def __init__(self, expected: list[Any]) -> None:
        self.expected = expected
        self.started = self.clean = self.messages = self.wrong = self.errors = 0

    def write(self, ev: Any) -> None:
        if isinstance(ev, SessionStarted):
            self.started += 1
        elif isinstance(ev, SessionEnded):
            self.clean += bool(ev.clean)
        elif isinstance(ev, MessageDecoded):
            self.messages += 1
            self.wrong += ev.message not in self.expected
        elif isinstance(ev, ParseError):
            self.errors += 1


def run_soak(g: Grammar, minutes: float, *, modality: str | None = None,
             text: str | None = None,
             clip: str | Path | None = None, speed: float = 1.0,
             sample_period: float = 10.0) -> dict[str, Any]:
    """Replay one simulated session (``text``, default M13) for ``minutes`` of stream time
    (whole loops, at least one) at ``speed`` x real time and decode it live.

    ``modality``: the modality that sends and decodes it (None: the default one).

    ``clip``: an existing video of that session to replay instead of simulating one.
    """
    from .cli import M13, _session, _simulate, decode_stream
    from .plugins import get_plugin_manager
    from .sources import open_frames

    pm = get_plugin_manager()
    modality = pm.modality(modality).name

    text = text or M13
    messages, _ = _session(g, text)
    expected = list(messages)
    with tempfile.TemporaryDirectory(prefix="vbc-soak-") as tmp:
        if clip is None:
            clip = Path(tmp) / "soak.mkv"
            truth = _simulate(g, text, str(clip), modality, {})
            clip = Path(getattr(truth, "video", None) or clip)
        with open_frames(str(clip), pm) as probe:
            fps = probe.fps
            clip_frames = sum(1 for _ in probe)
        clip_seconds = clip_frames / fps
        loops = max(1, math.ceil(minutes * 60.0 / clip_seconds))
        url = f"replay://{clip}?loops={loops}&speed={speed:g}"
        sampler = _Sampler(sample_period)
        rss_start = rss_mb()
        sampler.start()
        t0 = time.monotonic()
        tally = _Tally(expected)
        try:
            decode_stream(g, modality, url, config={}, writer=tally, progress=False,
                          keep_events=False)
        finally:
            sampler.stop()
        wall = time.monotonic() - t0
    rss_end = rss_mb()
    samples = sampler.samples
    tenth = [r for t, r in samples if t <= wall / 10] or [rss_start]
    last_tenth = [r for t, r in samples if t >= wall * 0.9] or [rss_end]
    return {
        "modality": modality, "session": text, "minutes_asked": minutes,
        "stream_minutes": round(loops * clip_seconds / 60.0, 2), "loops": loops,
        "speed": speed, "wall_seconds": round(wall, 1),
        "sessions_sent": loops, "sessions_found": tally.started,
        "sessions_clean": tally.clean,
        "messages_sent": loops * len(expected), "messages_decoded": tally.messages,
        "messages_wrong": tally.wrong, "errors": tally.errors,
        "rss_start_mb": round(rss_start, 1),
        "rss_end_mb": round(rss_end, 1),
        "rss_max_first_tenth_mb": round(max(tenth), 1),
        "rss_max_last_tenth_mb": round(max(last_tenth), 1),
        "rss_max_mb": round(max([rss_end, *(r for _, r in samples)]), 1),
        "rss_samples": [[round(t, 1), round(r, 1)] for t, r in samples],
    }
