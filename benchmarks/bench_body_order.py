"""Microbenchmark: does the order pymunk bodies were made in change what a step costs?

A body-step of the solver costs more in larger scenes in every model (README, "Physics:
measured"), more than its contacts explain. This builds the pile of
``bench_spatial_hash.py`` (50 grains deep, the world's hash) with its bodies made row by
row, column by column and in a random order, and the random one again after making every
body anew row by row (positions kept); then the spaces take turns, ``STEPS`` steps each,
``ROUNDS`` times, so the shared machine's noise falls on all alike. Writes
``benchmarks/results/body_order.json``::

    PYTHONPATH=. python benchmarks/bench_body_order.py --grains 20000 60000
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
import pymunk

from benchmarks.bench_spatial_hash import ROWS, pile, run_sizes
from sandpic.physics.engines.pymunk import DT, HASH_CELLS

STEPS, ROUNDS = 20, 4


def made_anew(space: pymunk.Space) -> pymunk.Space:
    """``space`` with every grain's body made again, row by row from the floor up."""
    grains = [(b, s) for b in space.bodies for s in b.shapes]
    for body, shape in grains:
        space.remove(body, shape)
    for body, shape in sorted(grains, key=lambda g: (-round(g[0].position.y), g[0].position.x)):
        new = pymunk.Body(body.mass, math.inf)
        new.position, new.velocity = body.position, body.velocity
        circle = pymunk.Circle(new, shape.radius)
        circle.friction = shape.friction
        space.add(new, circle)
    return space


def compare(grains: int) -> list[dict[str, Any]]:
    """Microseconds per body-step of each making order on a pile of ``grains``."""
    width = grains // ROWS
    k = np.arange(grains)
    orders = {
        "row by row": None,
        "column by column": np.lexsort((k // width, k % width)),
        "random": np.random.default_rng(2).permutation(grains),
    }
    spaces = {name: pile(grains, 2.0, HASH_CELLS, order) for name, order in orders.items()}
    spaces["random, then made anew row by row"] = made_anew(
        pile(grains, 2.0, HASH_CELLS, orders["random"])
    )
    times: dict[str, list[float]] = {name: [] for name in spaces}
    for _ in range(ROUNDS):
        for name, space in spaces.items():
            start = time.perf_counter()
            for _ in range(STEPS):
                space.step(DT)
            times[name].append((time.perf_counter() - start) / STEPS)
    first = float(np.median(times["row by row"]))
    return [
        {
            "grains": grains,
            "made": name,
            "us_per_body_step": float(np.median(t)) / grains * 1e6,
            "ratio_to_row_by_row": float(np.median(t)) / first,
        }
        for name, t in times.items()
    ]


def main() -> None:
    run_sizes(
        compare,
        "body_order",
        lambda row: (
            f"{row['grains']:>7,} {row['made']:<34} {row['us_per_body_step']:6.2f} us "
            f"{row['ratio_to_row_by_row']:.2f}"
        ),
        __doc__.splitlines()[0],
    )


if __name__ == "__main__":
    main()
