"""Plain text tables for the subcommands that list runs, and metrics as they show them."""

from __future__ import annotations

from sandpic.sweep.store import metric_text

__all__ = ["metric_text", "print_table"]


def print_table(header: list[str], rows: list[list[str]]) -> None:
    """Columns padded to their widest cell, two spaces apart."""
    widths = [max(len(x) for x in column) for column in zip(header, *rows, strict=True)]
    for row in [header, *rows]:
        print("  ".join(x.ljust(w) for x, w in zip(row, widths, strict=True)).rstrip())
