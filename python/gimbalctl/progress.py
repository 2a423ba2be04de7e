"""A one-line progress bar on stderr, drawn only when stderr is a terminal (a log file or a pipe
gets no carriage-return clutter)."""

from __future__ import annotations

import sys
import time as clock


class Progress:
    """Counts ``total`` steps; :meth:`advance` redraws at most ten times a second."""

    def __init__(self, total: int, enabled: bool = True) -> None:
        self.total = max(total, 1)
        self.done = 0
        self.enabled = enabled and sys.stderr.isatty()
        self.start = clock.perf_counter()
        self.drawn = 0.0

    def advance(self, label: str, steps: int = 1) -> None:
        """``steps`` more done, the current one described by ``label``."""
        self.done = min(self.done + steps, self.total)
        now = clock.perf_counter()
        if not self.enabled or (now - self.drawn < 0.1 and self.done < self.total):
            return
        self.drawn = now
        width = 30
        filled = int(width * self.done / self.total)
        elapsed = now - self.start
        bar = "#" * filled + "." * (width - filled)
        sys.stderr.write(f"\r[{bar}] {self.done:4d}/{self.total} {elapsed:5.1f}s {label:<40.40}")
        if self.done >= self.total:
            sys.stderr.write("\n")
        sys.stderr.flush()
