"""Solver iterations against squeezed grains and time: a scene file in ``three_layer`` at
each iteration count, one run after the other in this process, recording the deposit's
time, steps and body-steps and how many pairs of grains end overlapping by
:data:`~sandpic.physics.stability.MAX_OVERLAP` of the smaller diameter or more (the
hard cases' limit) and the worst overlap, on the engine ``--engine`` names. Writes
``benchmarks/results/iterations.json`` (``--output``)::

    PYTHONPATH=. python benchmarks/bench_iterations.py benchmarks/scenes/fig17-near-mountains.toml \
        --engine pymunk
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path
from typing import Any

from sandpic.physics import simulate
from sandpic.physics.stability import MAX_OVERLAP, overlaps
from sandpic.pipeline import prepare
from sandpic.scene_file import resolve_scene

RESULTS = Path(__file__).parent / "results"


def run(scene_file: Path, iterations: int, engine: str) -> dict[str, Any]:
    """One ``three_layer`` deposit of the scene with ``iterations`` solver iterations."""
    values = {
        "physics.model": "three_layer",
        "physics.iterations": iterations,
        "physics.engine": engine,
    }
    scene = resolve_scene(scene_file, values)
    p = prepare(scene)
    start = time.perf_counter()
    deposit = simulate(scene, p.grains, p.cells, p.schedule, rng=p.rng)
    wall = time.perf_counter() - start
    overlap = overlaps(scene, p.grains, deposit)
    return {
        "iterations": iterations,
        "engine": engine,
        "grains": len(p.grains),
        "deposit_s": round(wall, 1),
        "steps": deposit.steps,
        "body_steps": deposit.body_steps,
        "squeezed_pairs": int((overlap >= MAX_OVERLAP).sum()),
        "worst_overlap": round(float(overlap.max()), 3),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene", type=Path)
    parser.add_argument("--iterations", type=int, nargs="+", default=[10, 20, 30, 40])
    parser.add_argument("--engine", default="pymunk")
    parser.add_argument("--output", type=Path, default=RESULTS / "iterations.json")
    args = parser.parse_args()
    rows = []
    for iterations in args.iterations:
        rows.append(run(args.scene, iterations, args.engine))
        print(json.dumps(rows[-1]), flush=True)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    doc = {"command": "PYTHONPATH=. python " + shlex.join(sys.argv), "runs": rows}
    args.output.write_text(json.dumps(doc, indent=1) + "\n")


if __name__ == "__main__":
    main()
