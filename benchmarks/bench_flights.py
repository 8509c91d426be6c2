"""Flights against bodies in the air: which part of a layer model makes the study's pattern
too steep.

``bcre`` and ``three_layer`` fly their grains in closed form, passing through each other,
and hand them to the solver a few px above the pile (:mod:`sandpic.physics.bodies`);
``full``'s grains are bodies from their release, and meet each other on the way down. This
runs each body model both ways on the study's kinds of scene (the runs of
``sweeps/speed-vs-error-converged.toml`` with each model at its defaults): with its own rules,
and with only ``Rules.flies`` swapped (``full`` with flights, the layer models with bodies in
the air). Per model, way and kind, over the seeds: the mean absolute slope of the final
surface over spans of 1, 8 (:func:`sandpic.metrics.slope_angle`, the study's) and 64 px,
the mean height, and the body-steps (the cost, whatever else the machine runs).

Writes ``benchmarks/results/<name>.json`` and ``.md``::

    NUMBA_NUM_THREADS=1 PYTHONPATH=. python benchmarks/bench_flights.py --seeds 1 2 3
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sandpic.physics import bodies
from sandpic.physics.bcre import Bcre
from sandpic.physics.full import Full
from sandpic.physics.three_layer import ThreeLayer
from sandpic.pipeline import prepare
from sandpic.scene import Scene
from sandpic.sweep.plan import plan_sweep
from sandpic.sweep.spec import load_sweep

ROOT = Path(__file__).parents[1]
RESULTS = Path(__file__).parent / "results"
STUDY = ROOT / "sweeps" / "speed-vs-error-converged.toml"
#: The study's kinds of scene, in the order of its ``kind`` axis.
KINDS = ("mountains", "halftone", "pattern")
#: Each model at its defaults: its index on the study's ``variant`` axis.
VARIANT = {"full": 3, "bcre": 4, "three_layer": 5}
RULES: dict[str, type[bodies.Rules]] = {"full": Full, "bcre": Bcre, "three_layer": ThreeLayer}
SPANS = (1, 8, 64)


def slope(surface: NDArray[np.float64], span: int) -> float:
    """Mean absolute slope of ``surface`` over ``span`` px, degrees."""
    rise = surface[span:] - surface[:-span]
    return float(np.degrees(np.arctan(np.abs(rise) / span)).mean())


def study_scenes() -> dict[tuple[str, str, int], Scene]:
    """The study's scenes of each model at its defaults, by model, kind and seed."""
    plan = plan_sweep(load_sweep(STUDY))
    names = [a.name for a in plan.sweep.axes]
    seeds = plan.sweep.axes[names.index("seed")].values
    by_variant = {v: m for m, v in VARIANT.items()}
    scenes = {}
    for run in plan.runs:
        at = dict(zip(names, run.index, strict=True))
        if at["variant"] in by_variant:
            (seed,) = seeds[at["seed"]]
            scenes[by_variant[at["variant"]], KINDS[at["kind"]], seed] = run.scene
    return scenes


def one(scene: Scene, flies: bool) -> dict[str, Any]:
    """One run of ``scene`` under its model's rules, its flights as ``flies``."""
    model = scene.physics.model
    rules = type(f"{RULES[model].__name__}Flies{flies}", (RULES[model],), {"flies": flies})
    p = prepare(scene)
    deposit = bodies.run(rules, scene, p.grains, p.cells, p.schedule, rng=p.rng)
    h = deposit.surface
    return {
        "model": model,
        "flights": "closed form" if flies else "bodies",
        "seed": scene.seed,
        **{f"slope_{s}px": slope(h, s) for s in SPANS},
        "height_px": float(h.mean()),
        "body_steps": int(deposit.body_steps),
        "deposit_s": deposit.wall_time,
    }


def table(command: str, rows: list[dict[str, Any]]) -> str:
    """The rows' means over seeds, one line per model and way, a column group per kind."""
    kinds = list(dict.fromkeys(r["kind"] for r in rows))
    ways = list(dict.fromkeys((r["model"], r["flights"]) for r in rows))
    head = " | ".join(f"{k}: slope 1 / 8 / 64 px, deg | height px" for k in kinds)
    lines = [
        "# Flights in closed form against bodies in the air",
        "",
        f"`{command}`",
        "",
        "Means over the seeds; the study's slope is the 8 px one. Body-steps: millions a run,",
        "the mean over every kind.",
        "",
        f"| model | flights | {head} | body-steps |",
        "| --- | --- | " + " | ".join("--- | ---" for _ in kinds) + " | --- |",
    ]
    for model, way in ways:
        cells = []
        mine = [r for r in rows if (r["model"], r["flights"]) == (model, way)]
        for kind in kinds:
            k = [r for r in mine if r["kind"] == kind]
            slopes = " / ".join(f"{np.mean([r[f'slope_{s}px'] for r in k]):.1f}" for s in SPANS)
            cells.append(f"{slopes} | {np.mean([r['height_px'] for r in k]):.1f}")
        steps = np.mean([r["body_steps"] for r in mine]) / 1e6
        lines.append(f"| `{model}` | {way} | " + " | ".join(cells) + f" | {steps:.1f} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--models", nargs="+", default=list(RULES), choices=list(RULES))
    parser.add_argument("--kinds", nargs="+", default=list(KINDS), choices=list(KINDS))
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--name", default="flights_bodies")
    args = parser.parse_args(argv)
    command = "PYTHONPATH=. python benchmarks/bench_flights.py " + shlex.join(
        argv if argv is not None else sys.argv[1:]
    )
    scenes = study_scenes()
    rows = []
    for kind in args.kinds:
        for model in args.models:
            for flies in (model != "full", model == "full"):  # its own way first
                for seed in args.seeds:
                    rows.append({**one(scenes[model, kind, seed], flies), "kind": kind})
                    print(json.dumps(rows[-1]), flush=True)
    (RESULTS / f"{args.name}.json").write_text(
        json.dumps({"command": command, "rows": rows}, indent=1) + "\n"
    )
    (RESULTS / f"{args.name}.md").write_text(table(command, rows))
    print(table(command, rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
