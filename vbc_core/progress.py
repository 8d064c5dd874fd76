"""A small progress bar on stderr, shown only on a terminal (no dependency)."""

from __future__ import annotations

import sys
import time


class Progress:
    def __init__(self, total: int | None, enabled: bool = True, label: str = ""):
        self.total = total if total and total > 0 else None
        self.enabled = enabled
        self.label = label
        self.count = 0
        self._last = 0.0
        self._start = time.monotonic()

    def update(self, n: int = 1) -> None:
        self.count += n
        if not self.enabled:
            return
        now = time.monotonic()
        if now - self._last < 0.2:
            return
        self._last = now
        rate = self.count / max(now - self._start, 1e-9)
        if self.total:
            frac = min(1.0, self.count / self.total)
            bar = "#" * int(frac * 30)
            text = f"\r{self.label}[{bar:<30}] {self.count}/{self.total} ({rate:.0f}/s)"
        else:
            text = f"\r{self.label}{self.count} ({rate:.0f}/s)"
        sys.stderr.write(text)
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled and self.count:
            sys.stderr.write("\r" + " " * 60 + "\r")
            sys.stderr.flush()
