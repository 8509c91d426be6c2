"""``sandpic show RUN -o PICTURE.png``: one stored run's picture, grain summary, provenance;
a run of several flips also every flip's picture (``PICTURE-1.png`` ...), and its animation
goes through the flips."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from sandpic.scene import SceneError


def add_parser(subparsers: Any) -> None:
    """Register the ``show`` subcommand."""
    p = subparsers.add_parser("show", help="export a stored run's picture and what it holds")
    p.add_argument("run_id", metavar="RUN", help="run id or an unambiguous prefix of one")
    p.add_argument("-o", "--output", type=Path, required=True, help="picture to write (PNG)")
    p.add_argument(
        "--animation",
        type=Path,
        metavar="FILE",
        help="also write the run's formation as an animation (.gif or .webp), ending on its "
        "picture",
    )
    p.add_argument("--frame-ms", type=int, default=100, help="milliseconds a frame (default 100)")
    add_results_option(p)
    p.set_defaults(run=run)


def add_results_option(p: argparse.ArgumentParser) -> None:
    """``--results DIR`` (repeatable): where to look for runs."""
    p.add_argument(
        "--results",
        action="append",
        default=[],
        metavar="DIR",
        help="results folder or URL to look in (repeatable; default: every one under ./results)",
    )


def run(args: argparse.Namespace) -> int:
    from sandpic.api.results import open_run
    from sandpic.flip import flip_path
    from sandpic.frames import HOLD_MS, write_animation
    from sandpic.render import save_png
    from sandpic.sweep.compare import formations, summary
    from sandpic.sweep.spec import value_text

    if args.output.suffix.lower() != ".png":
        raise SceneError(f"{args.output}: output must be a .png file")
    if args.animation is not None and args.animation.suffix.lower() not in (".gif", ".webp"):
        raise SceneError(f"{args.animation}: --animation must be a .gif or .webp file")
    if args.frame_ms < 1:
        raise SceneError(f"--frame-ms: must be >= 1, got {args.frame_ms}")
    ds = open_run(args.run_id, args.results)
    flips = ds.sizes.get("flip", 0)
    if args.animation is not None and "frames" not in ds and not flips:
        raise SceneError(
            f"run {ds.attrs['run_id']}: no frames recorded (set rendering.frame_cycles, e.g. 5)"
        )
    info = summary(ds)
    sidecar = args.output.with_suffix(".json")
    try:
        save_png(ds.image.values, args.output)
        for k in range(flips):
            save_png(ds.flip_image.values[k], flip_path(args.output, k + 1))
        sidecar.write_text(json.dumps(info, indent=1) + "\n")
        if args.animation is not None:
            shots = write_animation(formations(ds), args.animation, frame_ms=args.frame_ms)
    except OSError as exc:
        raise SceneError(f"cannot write output: {exc}") from None
    g = info["grains"]
    values = ", ".join(f"{k}={value_text(v)}" for k, v in info["values"].items())
    print(f"run {info['id']}: {values}")
    if "by_layer" in g:
        print(f"  grains {g['count']:,}: {g['by_layer']}, by class {g['by_class']}")
    else:
        print(f"  grains {g['count']:,} (states not kept: keep = {json.dumps(g['kept'])})")
    m = info["metrics"]
    wall, peak = m["wall_time"], m["peak_memory_mib"]
    print(f"  wall time {wall:.2f} s, steps {m['steps']:,}, peak memory {peak:.0f} MiB")
    print(f"  {args.output}, {sidecar} (grain summary, metrics, provenance)", file=sys.stderr)
    if flips:
        print(
            f"  {flips} flips: {flip_path(args.output, 1)} ... {flip_path(args.output, flips)}",
            file=sys.stderr,
        )
    if args.animation is not None:
        ends = (
            f"each flip's picture held {max(args.frame_ms, HOLD_MS) / 1000:g} s"
            if flips
            else (f"ending on the picture (held {max(args.frame_ms, HOLD_MS) / 1000:g} s)")
        )
        print(
            f"  {args.animation}: animation of {shots} frames, {args.frame_ms} ms each, {ends}",
            file=sys.stderr,
        )
    return 0
