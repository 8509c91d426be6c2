"""``sandpic render SCENE.toml -o PICTURE.png``: one scene, one picture; with ``flips`` > 1
(or ``--flips N``), also every flip's picture as ``PICTURE-1.png`` ... ``PICTURE-N.png``, the
last of them as ``PICTURE.png`` too."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from sandpic.scene import SceneError
from sandpic.scene_file import load_scene


def add_parser(subparsers: Any) -> None:
    """Register the ``render`` subcommand."""
    p = subparsers.add_parser("render", help="render a scene file to a PNG picture")
    p.add_argument("scene", type=Path, help="scene file (TOML)")
    p.add_argument("-o", "--output", type=Path, required=True, help="picture to write (PNG)")
    p.add_argument("--model", help="deposit model (overrides physics.model)")
    p.add_argument("--seed", type=int, help="random seed (overrides seed)")
    p.add_argument(
        "--flips", type=int, help="turn the frame over N times, a picture each (overrides flips)"
    )
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scene value by its dotted key, e.g. physics.friction=0.9 (repeatable)",
    )
    p.add_argument("--debug-dir", type=Path, help="also write debug pictures into this folder")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress output")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Validate everything first, then compute, then write: bad input writes nothing."""
    from sandpic.cli.progress import ProgressPrinter
    from sandpic.debug import write_debug_pictures
    from sandpic.flip import flip_path
    from sandpic.pipeline import run_scene
    from sandpic.render import save_png

    overrides = list(args.overrides)
    if args.model is not None:
        overrides.append(f"physics.model={args.model}")
    if args.seed is not None:
        overrides.append(f"seed={args.seed}")
    if args.flips is not None:
        overrides.append(f"flips={args.flips}")
    scene = load_scene(args.scene, overrides)
    if args.output.suffix.lower() != ".png":
        raise SceneError(f"{args.output}: output must be a .png file")
    progress = None if args.quiet else ProgressPrinter()
    try:
        result = run_scene(scene, progress=progress)
    except ValueError as exc:
        raise SceneError(f"{args.scene}: {exc}") from None
    try:
        save_png(result.picture, args.output)
        if len(result.flips) > 1:
            for k, flip in enumerate(result.flips, start=1):
                save_png(flip.picture, flip_path(args.output, k))
        if args.debug_dir is not None:
            write_debug_pictures(scene, result.grains, result.cells, args.debug_dir)
    except OSError as exc:
        raise SceneError(f"cannot write output: {exc}") from None
    d = result.deposit
    if not args.quiet:
        flips = f", {len(result.flips)} flips" if len(result.flips) > 1 else ""
        seconds = sum(f.deposit.wall_time for f in result.flips)
        print(
            f"{args.output}: {len(d):,} grains, model {d.model}{flips}, {seconds:.2f} s deposit",
            file=sys.stderr,
        )
    return 0
