"""``sandpic browse DIR``: a sweep's runs as a table (or JSON), filtered and sorted."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from sandpic.cli.table import print_table
from sandpic.scene import SceneError
from sandpic.sweep.browse import open_results, parse_filter, records, select

#: Columns after the axis keys, in the table (``--json`` gives every field).
COLUMNS = ("status", "model", "wall_time", "grains", "error")


def add_parser(subparsers: Any) -> None:
    """Register the ``browse`` subcommand."""
    p = subparsers.add_parser("browse", help="list a sweep's runs with their values and metrics")
    p.add_argument("results", type=Path, help="a sweep's results folder or its sweep.h5")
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
    rows = records(store)
    axes = [k for axis in store.read_plan()["axes"] for k in axis["keys"]]
    known = list(rows[0]) if rows else ["id", *axes, *COLUMNS]  # the same keys in every record
    filters = [parse_filter(text, known) for text in args.where]
    if args.sort is not None and args.sort not in known:
        raise SceneError(f"--sort {args.sort}: unknown key (known: {', '.join(known)})")
    rows = select(rows, filters, args.sort, reverse=args.reverse)
    if args.json:
        print(json.dumps(rows, indent=1))
        return 0
    print_table(
        ["id", *axes, *COLUMNS],
        [[_cell(row.get(k)) for k in ("id", *axes, *COLUMNS)] for row in rows],
    )
    print(f"{len(rows)} runs")
    return 0


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.3g}" if math.isfinite(v) else ""
    if isinstance(v, str):
        return v
    return json.dumps(v)
