"""Fit the deposit cost constants of ``sandpic sweep plan`` (``Model.cost``) to Fig. 12
benchmark results (``bench_physics.py``), one ``(a, b)`` per model and engine:

    seconds = a * (grains / 1e5) * (width / 1000) ** b

a least-squares line through ``log(seconds / (grains / 1e5))`` against
``log(width / 1000)`` (the benchmark's width is ``grains / 50``). Runs on one thread only.
Prints the constants and each run's measured time against the fitted one::

    PYTHONPATH=. python benchmarks/fit_cost.py benchmarks/results/engines-physics-quiet.json \
        benchmarks/results/engines-physics-quiet-large.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from bench_physics import REGION_HEIGHT


def fit(rows: list[dict]) -> dict[tuple[str, str], tuple[float, float]]:
    """``(model, engine) -> (a, b)`` from benchmark rows (one thread)."""
    out = {}
    for key in sorted({(r["model"], r.get("engine", "pymunk")) for r in rows}):
        mine = [
            r
            for r in rows
            if (r["model"], r.get("engine", "pymunk")) == key and r.get("threads", 1) == 1
        ]
        g = np.array([r["grains"] for r in mine], float)
        t = np.array([r["wall_s"] for r in mine], float)
        w = g / REGION_HEIGHT
        if len(mine) == 1:
            out[key] = (float(t[0] / (g[0] / 1e5)), 0.0)
            continue
        b, log_a = np.polyfit(np.log(w / 1000), np.log(t / (g / 1e5)), 1)
        out[key] = (float(np.exp(log_a)), float(b))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path, nargs="+")
    args = parser.parse_args()
    rows = [r for path in args.results for r in json.loads(path.read_text())["results"]]
    for (model, engine), (a, b) in fit(rows).items():
        print(f"{model:<12} {engine:<7} cost=({a:.0f}, {b:.2f})")
        for r in rows:
            if (r["model"], r.get("engine", "pymunk")) == (model, engine) and r.get(
                "threads", 1
            ) == 1:
                w = r["grains"] / REGION_HEIGHT
                est = a * (r["grains"] / 1e5) * (w / 1000) ** b
                print(
                    f"    {r['grains']:>8,} grains {r['wall_s']:8.1f} s measured, {est:8.1f} fitted"
                )


if __name__ == "__main__":
    main()
