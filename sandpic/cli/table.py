"""Plain text tables for the subcommands that list runs, and metrics as they show them."""

from __future__ import annotations

from sandpic.sweep.store import VARIABLES


def print_table(header: list[str], rows: list[list[str]]) -> None:
    """Columns padded to their widest cell, two spaces apart."""
    widths = [max(len(x) for x in column) for column in zip(header, *rows, strict=True)]
    for row in [header, *rows]:
        print("  ".join(x.ljust(w) for x, w in zip(row, widths, strict=True)).rstrip())


def metric_text(name: str, v: float) -> str:
    """A metric of :data:`~sandpic.sweep.store.METRICS` with its units:
    ``metric_text("wall_time", 0.0683) == "0.07 s"``, ``"1,200"`` grains, ``"212 MiB"``."""
    units = VARIABLES[name]["units"]
    if units == "1":
        return f"{round(v):,}"
    if units == "s":
        digits = 2 if abs(v) < 10 else 1 if abs(v) < 100 else 0
        return f"{v:,.{digits}f} s"
    return f"{v:,.{1 if abs(v) < 10 else 0}f} {units}"
