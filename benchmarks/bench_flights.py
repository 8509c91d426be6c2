"""Flights against bodies in the air: which part of a layer model makes the study's pattern
too steep.

``bcre`` and ``three_layer`` fly their grains in closed form, passing through each other,
and hand them to the solver a few px above the pile (:mod:`sandpic.physics.bodies`);
``full``'s grains are bodies from their release, and meet each other on the way down. This
runs each body model both ways on the study's kinds of scene (``sweeps/scenes/study.toml``
at 20,000 grains, as ``sweeps/speed-vs-error-converged.toml`` sets it): with its own rules,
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
from sandpic.scene_file import load_scene

ROOT = Path(__file__).parents[1]
RESULTS = Path(__file__).parent / "results"
#: The study's kinds of scene (``sweeps/speed-vs-error-converged.toml``).
KINDS = {
    "mountains": [
        'initialization.method="tessellation"',
        'initialization.tessellation="rows"',
        'segmentation.method="ellipses"',
    ],
    "halftone": ['initialization.method="halftone"', 'segmentation.method="ellipses"'],
    "pattern": [
        'initialization.method="tessellation"',
        'initialization.tessellation="strips"',
        'segmentation.method="pattern"',
    ],
}
RULES: dict[str, type[bodies.Rules]] = {"full": Full, "bcre": Bcre, "three_layer": ThreeLayer}
SPANS = (1, 8, 64)


def slope(surface: NDArray[np.float64], span: int) -> float:
    """Mean absolute slope of ``surface`` over ``span`` px, degrees."""
    rise = surface[span:] - surface[:-span]
    return float(np.degrees(np.arctan(np.abs(rise) / span)).mean())


def one(model: str, flies: bool, kind: str, seed: int) -> dict[str, Any]:
    """One run of ``model`` on the study's ``kind`` at ``seed``, its flights as ``flies``."""
    sets = [
        "window.width=250",
        'physics.engine="numba"',
        f'physics.model="{model}"',
        f"seed={seed}",
        'initialization.image="assets/fig16-desert.png"',
        *KINDS[kind],
    ]
    scene = load_scene(ROOT / "sweeps" / "scenes" / "study.toml", sets)
    rules = type(f"{RULES[model].__name__}Flies{flies}", (RULES[model],), {"flies": flies})
    p = prepare(scene)
    deposit = bodies.run(rules, scene, p.grains, p.cells, p.schedule, rng=p.rng)
    h = deposit.surface
    return {
        "model": model,
        "flights": "closed form" if flies else "bodies",
        "kind": kind,
        "seed": seed,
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
    rows = []
    for kind in args.kinds:
        for model in args.models:
            for flies in (model != "full", model == "full"):  # its own way first
                for seed in args.seeds:
                    rows.append(one(model, flies, kind, seed))
                    print(json.dumps(rows[-1]), flush=True)
    (RESULTS / f"{args.name}.json").write_text(
        json.dumps({"command": command, "rows": rows}, indent=1) + "\n"
    )
    (RESULTS / f"{args.name}.md").write_text(table(command, rows))
    print(table(command, rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
