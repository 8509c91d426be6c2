"""``sandpic compare A B -o DIR``: two stored runs side by side, and what differs."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from sandpic.cli.show import add_results_option, open_run
from sandpic.scene import SceneError


def add_parser(subparsers: Any) -> None:
    """Register the ``compare`` subcommand."""
    p = subparsers.add_parser("compare", help="compare two stored runs")
    p.add_argument("a", metavar="A", help="run id or prefix")
    p.add_argument("b", metavar="B", help="run id or prefix")
    p.add_argument("-o", "--output", type=Path, required=True, help="folder to write into")
    add_results_option(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from sandpic.sweep.browse import results_folders
    from sandpic.sweep.compare import compare

    if args.output.exists() and not args.output.is_dir():
        raise SceneError(f"{args.output}: -o: is not a folder")
    for root in results_folders(args.results):  # reading never writes into a results folder
        if args.output.resolve().is_relative_to(root.resolve()):
            raise SceneError(f"{args.output}: -o: must be outside the results folder {root}")
    a, b = open_run(args.a, args.results), open_run(args.b, args.results)
    try:
        report = compare(a, b, args.output)
    except OSError as exc:
        raise SceneError(f"cannot write output: {exc}") from None
    print(f"a {report['a']}  b {report['b']}")
    for key, pair in report["parameters"].items():
        print(f"  {key}: {pair['a']} -> {pair['b']}")
    for name, m in report["metrics"].items():
        ratio = f" (x{m['b_over_a']:.3g})" if m["b_over_a"] is not None else ""
        print(f"  {name}: {m['a']:.6g} -> {m['b']:.6g}{ratio}")
    p = report["profiles"]
    print(f"  height profiles: relative L1 {p['relative_l1']:.4f}, max {p['max_abs_px']:.2f} px")
    print(f"  pixels differing: {report['pixels']['differing_fraction']:.1%}")
    names = "side-by-side.png, difference.png, profiles.png, report.json"
    print(f"{args.output}: {names}", file=sys.stderr)
    return 0
