"""Entry point of the ``sandpic`` command: parse arguments, dispatch, turn bad input into exit 2.

Every subcommand module has ``add_parser(subparsers)`` and ``run(args) -> int``. Bad input
is a :class:`~sandpic.scene.SceneError`: it prints one line ``sandpic: error: ...`` and exits
with status 2, no traceback. Only that class: a subcommand turns what it knows to be bad
input into one (``render`` does so with a stage's ``ValueError`` about the scene it is
given, naming the scene file), and any other exception, a bare ``ValueError`` from deep in
the code included, is a bug and keeps its traceback (exit status 1). Ctrl-C exits with 130;
output cut short by its reader (``sandpic browse DIR --json | head``) ends quietly, exit
status 141 as a shell's pipeline gives.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from sandpic import __version__
from sandpic.cli import browse, catalog, compare, render, show, sweep
from sandpic.scene import SceneError

SUBCOMMANDS = (render, sweep, browse, show, compare, catalog)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of all subcommands."""
    parser = argparse.ArgumentParser(
        prog="sandpic", description="Generate moving sand pictures and sweep their parameters."
    )
    parser.add_argument("--version", action="version", version=f"sandpic {__version__}")
    subparsers = parser.add_subparsers(dest="command", required=True)
    for module in SUBCOMMANDS:
        module.add_parser(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        status: int = args.run(args)
        sys.stdout.flush()  # here, where a reader gone is caught, not at exit
    except SceneError as exc:
        print(f"sandpic: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("sandpic: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went: stop writing, and say nothing more
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    return status
