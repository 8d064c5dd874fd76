"""Progress bars for long commands (bench, tune, simulate, decode of files), on tqdm.

A bar is drawn on stderr only when stderr is a terminal and the caller did not turn it off
(``--no-progress``): in a pipe or a log file nothing is written, so machine output (``--json``)
and logs stay clean. tqdm is used rather than a home-made bar because it already gets right
what a small one did not: the rate and the time left, terminal width, redraw throttling,
writing a log line above a live bar (:func:`write`), and nested bars from worker loops.
"""

from __future__ import annotations

import sys
from typing import Any

from tqdm import tqdm


def enabled(requested: bool = True, stream: Any = None) -> bool:
    """Whether a bar would be drawn: asked for, and ``stream`` (stderr) is a terminal."""
    stream = sys.stderr if stream is None else stream
    isatty = getattr(stream, "isatty", None)
    return bool(requested and isatty is not None and isatty())


def bar(total: int | None, requested: bool = True, desc: str = "", unit: str = "it",
        **options: Any) -> tqdm:
    """A tqdm bar on stderr for ``total`` steps (None: unknown), disabled off a terminal.

    A disabled bar accepts every call (``update``, ``set_postfix_str``, ``close``) and draws
    nothing, so callers need no branches.
    """
    total = total if total and total > 0 else None
    return tqdm(total=total, desc=desc or None, unit=unit, file=sys.stderr,
                disable=not enabled(requested), leave=False, dynamic_ncols=True, **options)


def write(line: str, requested: bool = True) -> None:
    """A status line on stderr above any live bar; nothing off a terminal (use logging there)."""
    if enabled(requested):
        tqdm.write(line, file=sys.stderr)
