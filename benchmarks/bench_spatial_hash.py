"""Microbenchmark: what a step of a dense pile costs with each spatial index pymunk offers.

A mixed pile like the three_layer solver's (grains of 1 and 0.5 px in a window as wide as
the benchmark scenes of ``bench_physics.py``, the default scene's gravity per step) settles
for 60 steps in each index; then the indexes take
turns, 30 steps each, ``ROUNDS`` times, so the noise of a shared machine falls on all of
them alike. Reports seconds per step and the ratio to the index the world uses
(``sandpic.physics.engines.pymunk``: a hash with cells of two large grains and 200,000 buckets).
Writes ``benchmarks/results/spatial_hash.json``::

    PYTHONPATH=. python benchmarks/bench_spatial_hash.py --grains 20000 60000
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pymunk
from numpy.typing import NDArray

from sandpic.physics.engines.pymunk import DT, HASH_CELLS
from sandpic.physics.units import stepping
from sandpic.scene import Scene

SETTLE, STEPS, ROUNDS = 60, 30, 4
ROWS = 50  # the pile is this many grains deep, its width grains / ROWS
GRAVITY = stepping(Scene()).gravity  # px per step^2, the default scene's
#: (name, cell size px or None for pymunk's bounding-box tree, buckets)
INDEXES = [
    ("hash 2 px, 200k buckets (used)", 2.0, HASH_CELLS),
    ("hash 1 px, 200k buckets", 1.0, 200_000),
    ("hash 1.5 px, 400k buckets", 1.5, 400_000),
    ("hash 2 px, 1M buckets", 2.0, 1_000_000),
    ("hash 2 px, 50k buckets", 2.0, 50_000),
    ("hash 3 px, 200k buckets", 3.0, 200_000),
    ("bounding-box tree", None, 0),
]


def pile(
    grains: int, cell: float | None, buckets: int, order: NDArray[np.int64] | None = None
) -> pymunk.Space:
    """The same pile in a space with the given index (positions from one seeded rng),
    its bodies made row by row from the floor up, or grain by grain in ``order``."""
    rng = np.random.default_rng(1)
    space = pymunk.Space(threaded=False)
    space.gravity, space.iterations = (0.0, GRAVITY / DT**2), 10
    if cell is not None:
        space.use_spatial_hash(cell, buckets)
    width = grains // ROWS
    space.add(pymunk.Segment(space.static_body, (-20, 520), (width + 20, 520), 20))
    for wall in (-20.0, width + 20.0):
        space.add(pymunk.Segment(space.static_body, (wall, 0), (wall, 520), 20))
    radius = np.where(rng.random(grains) < 0.5, 0.5, 0.25)
    jitter = rng.random(grains)
    for i in range(grains) if order is None else order.tolist():
        body = pymunk.Body(1.0, math.inf)
        body.position = (i % width + 0.5 + 0.1 * jitter[i], 499.5 - (i // width) * 0.9)
        shape = pymunk.Circle(body, float(radius[i]))
        shape.friction = 0.6
        space.add(body, shape)
    for _ in range(SETTLE):
        space.step(DT)
    return space


def compare(grains: int) -> list[dict[str, Any]]:
    """Seconds per step of each index on a pile of ``grains``, taking turns."""
    spaces = [pile(grains, cell, buckets) for _, cell, buckets in INDEXES]
    times: list[list[float]] = [[] for _ in INDEXES]
    for _ in range(ROUNDS):
        for k, space in enumerate(spaces):
            start = time.perf_counter()
            for _ in range(STEPS):
                space.step(DT)
            times[k].append((time.perf_counter() - start) / STEPS)
    used = float(np.median(times[0]))
    return [
        {
            "grains": grains,
            "index": name,
            "s_per_step": float(np.median(t)),
            "ratio_to_used": float(np.median(t)) / used,
        }
        for (name, _, _), t in zip(INDEXES, times, strict=True)
    ]


def run_sizes(
    compare: Callable[[int], list[dict[str, Any]]],
    name: str,
    line: Callable[[dict[str, Any]], str],
    description: str,
) -> None:
    """Run ``compare`` at each ``--grains``, print ``line`` of every row and write the rows
    with the command to ``benchmarks/results/<name>.json``."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--grains", type=int, nargs="+", default=[20_000, 60_000])
    rows = [row for grains in parser.parse_args().grains for row in compare(grains)]
    for row in rows:
        print(line(row))
    out = Path(__file__).parent / "results" / f"{name}.json"
    report = {"rows": rows, "command": "PYTHONPATH=. " + shlex.join(sys.orig_argv)}
    out.write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {out}")


def main() -> None:
    run_sizes(
        compare,
        "spatial_hash",
        lambda row: (
            f"{row['grains']:>7,} {row['index']:<32} {row['s_per_step'] * 1e3:7.1f} ms/step "
            f"{row['ratio_to_used']:.2f}"
        ),
        __doc__.splitlines()[0],
    )


if __name__ == "__main__":
    main()
