"""What ``full`` does that the layer models do not, grain by grain: how far grains run on
the pile before they rest, and after it deep creep, avalanches after impacts, compaction.

Runs the study's runs (``sweeps/speed-vs-error-converged.toml``: its kinds and seeds, at
the variants named, by index on its ``variant`` axis) with every grain's position recorded
every ``--every`` cycles, and follows each grain from the frame it first came to rest in
the pile (it has left its start and moved less than :data:`QUIET` of its diameter over two
frames running) to the end. Per model and band of final depth below the local surface,
in the typical (median) grain's diameters:

- **run-out**: how far across a grain moved from landing (the first frame after its
  fastest fall in which it fell less than :data:`LANDED` of that) to rest, median and 90th
  percentile;
- **woken**: the share of grains that moved more than :data:`JUMP` of a diameter between
  two frames after they had come to rest (an avalanche, an impact, a collapse);
- **moved after rest**: the median distance from where a grain came to rest to where it
  ended, of the grains never woken (creep), and the mean downward part of it (settling);
- **packing**: the area fraction of discs in the band (compaction).

Writes ``benchmarks/results/what_full_does.json`` and ``.md``::

    PYTHONPATH=. python benchmarks/what_full_does.py --variants 0 5 --kinds 0 1 2 --seeds 1
"""

from __future__ import annotations

import argparse
import itertools
import json
import shlex
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sandpic.physics import simulate
from sandpic.pipeline import prepare
from sandpic.scene import Scene
from sandpic.sweep.plan import plan_sweep
from sandpic.sweep.spec import load_sweep

ROOT = Path(__file__).parents[1]
RESULTS = Path(__file__).parent / "results"
STUDY = ROOT / "sweeps" / "speed-vs-error-converged.toml"
#: A grain is at rest when it moves less than this fraction of its diameter a frame.
QUIET = 0.05
#: A grain at rest is woken by a move of more than this fraction of its diameter a frame.
JUMP = 0.5
#: A grain has landed when it falls less than this fraction of its fastest fall a frame.
LANDED = 0.3
#: Bands of final depth below the local surface, in grain diameters.
BANDS = (0.0, 2.0, 5.0, 10.0, 20.0, np.inf)
#: Columns this many px from a wall are left out (the walls' own packing).
WALL_MARGIN = 5


class Positions:
    """A recorder: every grain's position at each frame, as float32."""

    def __init__(self) -> None:
        self.x: list[NDArray[np.float32]] = []
        self.y: list[NDArray[np.float32]] = []

    def __call__(self, x: NDArray[np.float64], y: NDArray[np.float64]) -> None:
        self.x.append(x.astype(np.float32))
        self.y.append(y.astype(np.float32))


def follow(scene: Scene, every: int) -> tuple[Positions, NDArray[np.float32], float]:
    """The run of ``scene`` with a frame every ``every`` cycles: the frames, every grain's
    diameter in px and the deposit's seconds."""
    scene = replace(scene, rendering=replace(scene.rendering, frame_cycles=every))
    p = prepare(scene)
    film = Positions()
    start = time.perf_counter()
    simulate(scene, p.grains, p.cells, p.schedule, rng=p.rng, record=film)
    seconds = time.perf_counter() - start
    return film, np.asarray(scene.diameter_px())[p.grains.cls].astype(np.float32), seconds


def measure(width: int, height: int, film: Positions, d: NDArray[np.float32]) -> dict[str, Any]:
    """The module docstring's measures of one run's frames, in a window ``width`` by
    ``height`` px, of grains of diameters ``d`` px."""
    x, y = np.stack(film.x), np.stack(film.y)
    step = np.hypot(np.diff(x, axis=0), np.diff(y, axis=0)) / d  # (frame - 1, grain)
    left = np.hypot(x - x[0], y - y[0]) > d  # has left its start
    quiet = step < QUIET
    still = quiet[1:] & quiet[:-1] & left[2:]  # frame f + 2 ends two quiet frames
    rested = still.any(axis=0)
    rest = np.where(rested, still.argmax(axis=0) + 2, x.shape[0] - 1)
    frames = np.arange(step.shape[0])[:, None]
    after = frames >= rest[None, :]  # steps from frame rest on
    woken = rested & ((step > JUMP) & after).any(axis=0)
    g = np.arange(x.shape[1])
    moved = np.hypot(x[-1] - x[rest, g], y[-1] - y[rest, g]) / d
    down = (y[-1] - y[rest, g]) / d  # y grows downwards
    fall = np.diff(y, axis=0)  # px a frame, downwards
    fastest = fall.argmax(axis=0)  # the frame of its fastest fall, then slowed by the pile
    slowed = (fall < LANDED * fall.max(axis=0)) & (frames > fastest[None, :])
    land = np.where(slowed.any(axis=0), slowed.argmax(axis=0) + 1, rest)
    runout = np.abs(x[rest, g] - x[np.minimum(land, rest), g]) / d

    col = np.clip(np.floor(x[-1]), 0, width - 1).astype(np.intp)
    top = np.full(width, np.inf)
    np.minimum.at(top, col, y[-1] - d / 2)
    unit = float(np.median(d))  # depths in the typical grain's diameters
    depth = (y[-1] - top[col]) / unit
    inner = (col >= WALL_MARGIN) & (col < width - WALL_MARGIN)
    columns = np.arange(WALL_MARGIN, width - WALL_MARGIN)
    floor = (height - top[columns]) / unit  # each inner column's pile, in diameters
    area = np.pi * (d / 2) ** 2
    bands = []
    for lo, hi in itertools.pairwise(BANDS):
        band = inner & rested & (depth >= lo) & (depth < hi)
        calm = band & ~woken
        covered = np.clip(np.minimum(hi, floor) - lo, 0, None).sum() * unit  # px², 1 px wide
        bands.append(
            {
                "depth": [lo, None if np.isinf(hi) else hi],
                "grains": int(band.sum()),
                "woken": float(woken[band].mean()) if band.any() else None,
                "moved_median": float(np.median(moved[calm])) if calm.any() else None,
                "moved_p90": float(np.quantile(moved[calm], 0.9)) if calm.any() else None,
                "settled_mean": float(down[calm].mean()) if calm.any() else None,
                "runout_median": float(np.median(runout[band])) if band.any() else None,
                "runout_p90": float(np.quantile(runout[band], 0.9)) if band.any() else None,
                "packing": float(area[band].sum() / covered) if covered > 0 else None,
            }
        )
    return {"rested": float(rested.mean()), "frames": int(x.shape[0]), "bands": bands}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--variants", type=int, nargs="+", default=[0, 5])
    parser.add_argument("--kinds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1])
    parser.add_argument("--every", type=int, default=1, help="cycles between frames")
    parser.add_argument("--sleep", action="store_true", help="also three_layer with sleep")
    parser.add_argument("--name", default="what_full_does")
    args = parser.parse_args(argv)
    plan = plan_sweep(load_sweep(STUDY))
    names = [a.name for a in plan.sweep.axes]
    seeds = plan.sweep.axes[names.index("seed")].values
    rows = []
    for run in plan.runs:
        at = dict(zip(names, run.index, strict=True))
        (seed,) = seeds[at["seed"]]
        if at["variant"] not in args.variants or at["kind"] not in args.kinds:
            continue
        if seed not in args.seeds:
            continue
        scenes = [("", run.scene)]
        if args.sleep and run.scene.physics.model == "three_layer":
            sleeping = replace(run.scene, physics=replace(run.scene.physics, sleep=True))
            scenes.append((" sleep", sleeping))
        for extra, scene in scenes:
            film, d, seconds = follow(scene, args.every)
            row = {
                "variant": at["variant"],
                "model": scene.physics.model + extra,
                "kind": at["kind"],
                "seed": seed,
                "deposit_s": round(seconds, 2),
                **measure(scene.window.width, scene.window.height, film, d),
            }
            rows.append(row)
            print(json.dumps({k: v for k, v in row.items() if k != "bands"}), flush=True)
    command = "PYTHONPATH=. python benchmarks/what_full_does.py " + shlex.join(argv or sys.argv[1:])
    (RESULTS / f"{args.name}.json").write_text(
        json.dumps({"command": command, "rows": rows}, indent=1)
    )
    (RESULTS / f"{args.name}.md").write_text(table(command, rows))
    print(table(command, rows))
    return 0


def table(command: str, rows: list[dict[str, Any]]) -> str:
    """The rows as a markdown table: a line per run and band of depth."""
    lines = [
        f"`{command}`",
        "",
        "| model | kind | seed | depth (d) | grains | woken | moved after rest, median (p90) d "
        "| settled d | run-out, median (p90) d | packing |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]

    def f(v: float | None, digits: int = 3) -> str:
        return "-" if v is None else f"{v:.{digits}f}"

    for row in rows:
        for band in row["bands"]:
            lo, hi = band["depth"]
            depth = f"{lo:g}-" if hi is None else f"{lo:g}-{hi:g}"
            lines.append(
                f"| {row['model']} | {row['kind']} | {row['seed']} | {depth} "
                f"| {band['grains']} | {f(band['woken'])} | {f(band['moved_median'])} "
                f"({f(band['moved_p90'])}) | {f(band['settled_mean'])} "
                f"| {f(band['runout_median'], 2)} ({f(band['runout_p90'], 2)}) "
                f"| {f(band['packing'])} |"
            )
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
