"""Progress on long work, printed to standard error: a bar on a terminal, sparse lines otherwise."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class ProgressPrinter:
    """Callable ``progress(stage, done, total)`` that redraws at most a few times a second."""

    def __init__(self, stream: TextIO | None = None, *, interval: float = 0.25) -> None:
        self.stream = stream or sys.stderr
        self.interval = interval
        self.tty = self.stream.isatty()
        self.last = 0.0
        self.start = time.perf_counter()
        self.stage = ""

    def __call__(self, stage: str, done: int, total: int) -> None:
        """Report ``done`` of ``total``; the clock restarts when the stage's name (the text
        before any ``:``, which may go on with counts) changes."""
        now = time.perf_counter()
        finished = done >= total
        name = stage.split(":", 1)[0]
        if name != self.stage:
            self.stage, self.start = name, now
        elif not finished and now - self.last < (self.interval if self.tty else 5.0):
            return
        self.last = now
        fraction = done / total if total else 1.0
        elapsed = now - self.start
        left = elapsed / fraction - elapsed if fraction > 0 else float("nan")
        bar = "#" * int(30 * fraction)
        line = f"{stage:>10} [{bar:<30}] {done:>9,}/{total:,} {elapsed:6.1f}s, ~{left:5.1f}s left"
        if self.tty:
            self.stream.write("\r" + line + ("\n" if finished else ""))
        else:
            self.stream.write(line + "\n")
        self.stream.flush()
