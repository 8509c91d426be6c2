"""Which time steps and solver iterations stay stable on the hard cases (issue 7).

Runs every hard case of :mod:`sandpic.physics.stability` in every pymunk model at each
``physics.step_fraction`` (the largest move a step, as a fraction of the smallest
diameter: the time step) and ``physics.iterations``, settings outside what scene files
accept included, and records what went wrong (:func:`~sandpic.physics.stability.failures`:
NaN, escape, lost grain, overlap of 0.3 diameter or more, not at rest). Writes
``benchmarks/results/stability.json`` and ``stability.md``::

    PYTHONPATH=. python benchmarks/bench_stability.py
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from sandpic.physics import MODELS, simulate
from sandpic.physics.stability import CASES, failures
from sandpic.pipeline import prepare
from sandpic.scene import parse_scene
from sandpic.scene_file import with_values

RESULTS = Path(__file__).parent / "results"
#: The body models, in registry order.
NAMES = [name for name, m in MODELS.items() if m.engine]


def run(case: str, model: str, step_fraction: float, iterations: int) -> dict[str, Any]:
    """One hard case with the given settings; what failed and how long it took."""
    scene = parse_scene(with_values(CASES[case], {"physics.model": model}, label=case))
    physics = replace(scene.physics, step_fraction=step_fraction, iterations=iterations)
    scene = replace(scene, physics=physics)
    p = prepare(scene)
    grains = p.grains
    start = time.perf_counter()
    deposit = simulate(scene, grains, p.cells, p.schedule, rng=p.rng)
    return {
        "case": case,
        "model": model,
        "step_fraction": step_fraction,
        "iterations": iterations,
        "failures": failures(scene, grains, deposit),
        "wall_s": round(time.perf_counter() - start, 2),
        "steps": deposit.steps,
    }


def table(rows: list[dict[str, Any]]) -> str:
    """Markdown: a row per setting, a column per model, the cases that failed in each."""
    models = sorted({r["model"] for r in rows}, key=NAMES.index)
    settings = sorted({(r["step_fraction"], r["iterations"]) for r in rows})
    lines = [
        "| step_fraction | iterations | " + " | ".join(models) + " |",
        "| --- | --- |" + " --- |" * len(models),
    ]
    for fraction, iterations in settings:
        cells = []
        for model in models:
            key = (fraction, iterations, model)
            mine = [r for r in rows if (r["step_fraction"], r["iterations"], r["model"]) == key]
            bad = [f"{r['case']}: {'; '.join(r['failures'])}" for r in mine if r["failures"]]
            cells.append("stable" if not bad else "<br>".join(bad))
        lines.append(f"| {fraction} | {iterations} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fractions", type=float, nargs="+", default=[0.2, 0.45, 0.6, 0.8])
    parser.add_argument("--iterations", type=int, nargs="+", default=[2, 5, 10, 20])
    parser.add_argument("--models", nargs="+", default=list(NAMES))
    parser.add_argument("--cases", nargs="+", default=list(CASES))
    args = parser.parse_args()
    rows = []
    for fraction in args.fractions:
        for iterations in args.iterations:
            for model in args.models:
                for case in args.cases:
                    row = run(case, model, fraction, iterations)
                    rows.append(row)
                    print(json.dumps(row), flush=True)
    RESULTS.mkdir(exist_ok=True)
    command = "PYTHONPATH=. python " + shlex.join(sys.argv)
    doc = {"command": command, "runs": rows}
    (RESULTS / "stability.json").write_text(json.dumps(doc, indent=1) + "\n")
    (RESULTS / "stability.md").write_text(f"`{command}`\n\n" + table(rows))


if __name__ == "__main__":
    main()
