"""``sandpic compare A B -o DIR``: two stored runs side by side, and what differs: a table
of the parameters that differ and the metrics (or ``--json``, the report), warnings on
standard error when A and B are one run or of different windows. Runs of several flips
compare their last flips' pictures and surfaces, or with ``--flip K`` their K-th."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from sandpic.cli.show import add_results_option
from sandpic.cli.table import metric_text, print_table


def add_parser(subparsers: Any) -> None:
    """Register the ``compare`` subcommand."""
    p = subparsers.add_parser("compare", help="compare two stored runs")
    p.add_argument("a", metavar="A", help="run id or prefix")
    p.add_argument("b", metavar="B", help="run id or prefix")
    p.add_argument("-o", "--output", type=Path, required=True, help="folder to write into")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument(
        "--flip", type=int, metavar="K", help="compare flip K of each run (default: the last)"
    )
    add_results_option(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from sandpic.api.results import compare_runs
    from sandpic.sweep.spec import value_text

    report = compare_runs(args.a, args.b, args.output, results=args.results, flip=args.flip)
    for warning in report["warnings"]:
        print(f"sandpic: warning: {warning}", file=sys.stderr)
    names = "side-by-side.png, difference.png, profiles.png, report.json"
    print(f"{args.output}: {names}", file=sys.stderr)
    if args.json:
        print(json.dumps(report, indent=1))
        return 0
    rows = [["run", report["a"], report["b"], ""]]
    for key, pair in report["parameters"].items():
        rows.append([key, value_text(pair["a"]), value_text(pair["b"]), ""])
    for name, m in report["metrics"].items():
        ratio = f"{m['b_over_a']:.3g}" if m["b_over_a"] is not None else ""
        rows.append([name, metric_text(name, m["a"]), metric_text(name, m["b"]), ratio])
    print_table(["", "A", "B", "B/A"], rows)
    p = report["profiles"]
    print(f"height profiles: relative L1 {p['relative_l1']:.4f}, max {p['max_abs_px']:.2f} px")
    print(f"pixels differing: {report['pixels']['differing_fraction']:.1%}")
    return 0
