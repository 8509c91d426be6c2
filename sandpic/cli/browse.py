"""``sandpic browse DIR``: a sweep's runs as a table (or JSON), filtered and sorted."""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

from sandpic.api.results import browse
from sandpic.cli.table import metric_text, print_table
from sandpic.sweep.browse import open_results
from sandpic.sweep.spec import value_text
from sandpic.sweep.store import METRICS


def add_parser(subparsers: Any) -> None:
    """Register the ``browse`` subcommand."""
    p = subparsers.add_parser("browse", help="list a sweep's runs with their values and metrics")
    p.add_argument("results", help="a sweep's results folder (or URL) or its sweep.h5")
    p.add_argument(
        "--where",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="keep runs with this value, or in this range: key=lo..hi (repeatable)",
    )
    p.add_argument("--sort", metavar="KEY", help="sort by this key")
    p.add_argument("--reverse", action="store_true", help="sort in descending order")
    p.add_argument("--json", action="store_true", help="print the runs as JSON")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    store = open_results(args.results)
    rows, columns = browse(store, args.where, args.sort, reverse=args.reverse)
    if args.json:
        print(json.dumps(rows, indent=1))
        return 0
    print_table(columns, [[_cell(k, row.get(k)) for k in columns] for row in rows])
    print(f"{len(rows)} run{'' if len(rows) == 1 else 's'}")
    return 0


def _cell(key: str, v: Any) -> str:
    """A value as the table shows it: metrics with their units (times rounded to what
    matters, counts with thousands separators), palettes by their short name."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return ""
    if key in METRICS and isinstance(v, int | float):
        return metric_text(key, v)
    if isinstance(v, float):
        return f"{v:.3g}"
    return value_text(v)
