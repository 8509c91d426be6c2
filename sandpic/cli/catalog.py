"""``sandpic catalog DIR -o OUT [--pdf]``: a contact sheet, an offline HTML catalog, pattern
tiles, formation animations, and a printable pattern book."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any


def add_parser(subparsers: Any) -> None:
    """Register the ``catalog`` subcommand."""
    p = subparsers.add_parser("catalog", help="make a catalog of a sweep's pictures")
    p.add_argument("results", help="a sweep's results folder (or URL) or its sweep.h5")
    p.add_argument("-o", "--output", type=Path, required=True, help="folder to write into")
    p.add_argument("--rows", metavar="AXIS", help="axis along the contact sheet's rows")
    p.add_argument("--cols", metavar="AXIS", help="axis along its columns (default: the last)")
    p.add_argument(
        "--where",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="only runs with this value, or in this range: key=lo..hi (repeatable)",
    )
    p.add_argument(
        "--pdf",
        action="store_true",
        help="also write pattern-book.pdf: the contact sheets, then a page per pictured run",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from sandpic.api.results import make_catalog
    from sandpic.sweep.catalog import BOOK

    made, grid = make_catalog(
        args.results, args.output, rows=args.rows, cols=args.cols, where=args.where, pdf=args.pdf
    )
    sheets = "contact-sheet.png" if made["sheets"] == 1 else f"{made['sheets']} contact sheets"
    book = f", {BOOK} ({made['pages']} pages)" if args.pdf else ""
    print(
        f"{args.output}: index.html, {sheets} ({len(grid.row_labels)} x "
        f"{len(grid.col_labels)}){book}; {made['pictures']} of {made['runs']} runs pictured, "
        f"{made['tiles']} pattern tiles, {made['animations']} animations",
        file=sys.stderr,
    )
    return 0
