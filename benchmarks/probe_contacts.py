"""How many contacts the numba engine solves a step, against ``PARALLEL``, the count from
which its strips run on several threads: a scene rendered once with every step's contact
count and bodies in the solver recorded (the engine's ``step`` wrapped; the physics is
untouched). Prints the share of steps, and of contact-steps, at or above the threshold, the
counts' percentiles, and writes ``benchmarks/results/<name>.json``::

    PYTHONPATH=. python benchmarks/probe_contacts.py sweeps/scenes/fig14-mountains.toml \
        --set physics.model=three_layer [--set window.width=400] [--name contacts-fig14]
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path
from typing import Any

import numpy as np

import sandpic.physics.bodies as bodies
from sandpic.physics.engines import numba as numba_engine
from sandpic.pipeline import run_scene
from sandpic.scene_file import load_scene

RESULTS = Path(__file__).parent / "results"


def probe(scene_path: str, sets: list[str]) -> dict[str, Any]:
    counts: list[int] = []
    solver: list[int] = []
    made = bodies.make_engine

    def recording(*args: Any, **kwargs: Any) -> Any:
        engine = made(*args, **kwargs)
        step = engine.step

        def stepped(n: int = 1) -> None:
            for _ in range(n):
                step()
                counts.append(int(engine._new.size))
                solver.append(len(engine))

        engine.step = stepped
        return engine

    bodies.make_engine = recording  # type: ignore[assignment]
    try:
        result = run_scene(load_scene(scene_path, sets))
    finally:
        bodies.make_engine = made  # type: ignore[assignment]
    c, b = np.asarray(counts), np.asarray(solver)
    over = c >= numba_engine.PARALLEL
    return {
        "scene": scene_path,
        "sets": sets,
        "grains": len(result.grains),
        "steps": int(c.size),
        "parallel_threshold": numba_engine.PARALLEL,
        "steps_at_or_above": float(over.mean()),
        "contact_steps_at_or_above": float(c[over].sum() / max(c.sum(), 1)),
        "contacts_percentiles": {q: float(np.percentile(c, q)) for q in (10, 50, 90, 99, 100)},
        "bodies_percentiles": {q: float(np.percentile(b, q)) for q in (10, 50, 90, 99, 100)},
        "contacts_per_body": float(c.sum() / max(b.sum(), 1)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene")
    parser.add_argument("--set", action="append", default=[])
    parser.add_argument("--name", default="contacts")
    args = parser.parse_args()
    doc = probe(args.scene, args.set)
    doc["command"] = "PYTHONPATH=. python " + shlex.join(
        ["benchmarks/probe_contacts.py", *sys.argv[1:]]
    )
    (RESULTS / f"{args.name}.json").write_text(json.dumps(doc, indent=1) + "\n")
    print(json.dumps(doc, indent=1))


if __name__ == "__main__":
    main()
