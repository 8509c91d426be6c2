"""The progress printer: sparse lines off a terminal, one clock per stage name."""

from __future__ import annotations

import io
import time

from sandpic.cli.progress import ProgressPrinter


def test_counts_after_the_colon_keep_the_stage_clock() -> None:
    out = io.StringIO()
    progress = ProgressPrinter(out)
    progress("simulate: 0 fixed", 1, 100)
    time.sleep(0.05)
    progress("simulate: 5 fixed", 100, 100)  # finished: always printed
    last = out.getvalue().splitlines()[-1]
    elapsed = float(last.split("]")[1].split()[1].rstrip("s,"))
    assert elapsed >= 0.05, last
    assert "simulate: 5 fixed" in last


def test_a_new_stage_restarts_the_clock() -> None:
    out = io.StringIO()
    progress = ProgressPrinter(out)
    progress("segment", 1, 2)
    time.sleep(0.05)
    progress("order", 2, 2)
    elapsed = float(out.getvalue().splitlines()[-1].split("]")[1].split()[1].rstrip("s,"))
    assert elapsed < 0.05
