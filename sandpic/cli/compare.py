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

from sandpic.cli.show import add_results_option, open_run
from sandpic.cli.table import metric_text, print_table
from sandpic.scene import SceneError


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
    from sandpic.sweep.browse import results_folders
    from sandpic.sweep.compare import at_flip, compare
    from sandpic.sweep.spec import value_text

    if args.output.exists() and not args.output.is_dir():
        raise SceneError(f"{args.output}: -o: is not a folder")
    for root in results_folders(args.results):  # reading never writes into a results folder
        if args.output.resolve().is_relative_to(root.resolve()):
            raise SceneError(f"{args.output}: -o: must be outside the results folder {root}")
    a, b = open_run(args.a, args.results), open_run(args.b, args.results)
    if args.flip is not None:
        for ds in (a, b):
            count = ds.sizes.get("flip", 1)
            if not 1 <= args.flip <= count:
                raise SceneError(
                    f"--flip {args.flip}: run {ds.attrs['run_id']} has "
                    f"{count} flip{'s' if count > 1 else ''}"
                )
        a, b = at_flip(a, args.flip), at_flip(b, args.flip)
    try:
        report = compare(a, b, args.output)
    except OSError as exc:
        raise SceneError(f"cannot write output: {exc}") from None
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
