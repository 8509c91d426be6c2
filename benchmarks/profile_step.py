"""Where a body model's run spends its time: one scene rendered with the numba engine's
kernels and the shared loop's phases timed (each wrapped in ``perf_counter``; the physics is
untouched), on the threads ``NUMBA_NUM_THREADS`` gives. Prints each phase's seconds and
share of the deposit, and writes ``benchmarks/results/<name>.json``::

    NUMBA_NUM_THREADS=1 PYTHONPATH=. python benchmarks/profile_step.py \\
        sweeps/scenes/fig14-mountains.toml --set physics.model=three_layer --name profile-fig14
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import numba

import sandpic.physics.bodies as bodies
import sandpic.physics.engines.numba as engine
from sandpic.physics.pile import Pile
from sandpic.pipeline import run_scene
from sandpic.scene_file import load_scene

RESULTS = Path(__file__).parent / "results"

#: The engine's kernels (module names of ``sandpic.physics.engines.numba``) and the shared
#: loop's phases (of ``sandpic.physics.bodies``), timed one call at a time.
KERNELS = (
    "_hold_and_move", "_hold_and_move_each", "find_contacts", "find_contacts_parallel",
    "strip_bounds", "grid_sort", "_prestep", "_gravity_each", "_carry_over",
    "_warm_start",
    "_solve_serial",
    "_solve_parallel", "_wake",
)  # fmt: skip
PHASES = ("_land", "_positions", "clear_of", "_raise_by_slowed", "_near_pile")
#: Parts of a model's cycle, methods of its rules or of the pile, timed one call at a time.
CYCLE_PARTS = ("squeezed",)
PILE_PARTS = ("settle", "lift_out_of_hollows")


def profile(scene_path: str, sets: list[str]) -> dict[str, Any]:
    spent: dict[str, float] = defaultdict(float)
    calls: dict[str, int] = defaultdict(int)

    def timed(name: str, f: Any) -> Any:
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            t = time.perf_counter()
            try:
                return f(*args, **kwargs)
            finally:
                spent[name] += time.perf_counter() - t
                calls[name] += 1

        return wrapper

    saved: list[tuple[Any, str, Any]] = []
    for module, names in ((engine, KERNELS), (bodies, PHASES)):
        for name in names:
            if hasattr(module, name):
                saved.append((module, name, getattr(module, name)))
                setattr(module, name, timed(name, getattr(module, name)))
    for cls in _subclasses(bodies.Rules):
        if "cycle" in vars(cls):
            saved.append((cls, "cycle", cls.cycle))
            cls.cycle = timed("model cycle", cls.cycle)  # type: ignore[method-assign]
        for name in CYCLE_PARTS:
            if name in vars(cls):
                saved.append((cls, name, getattr(cls, name)))
                setattr(cls, name, timed(f"cycle: {name}", getattr(cls, name)))
    for name in PILE_PARTS:
        saved.append((Pile, name, getattr(Pile, name)))
        setattr(Pile, name, timed(f"pile.{name}", getattr(Pile, name)))
    saved.append((engine.NumbaEngine, "state", engine.NumbaEngine.state))
    engine.NumbaEngine.state = timed("engine.state", engine.NumbaEngine.state)  # type: ignore[method-assign]
    saved.append((engine.NumbaEngine, "_renumber", engine.NumbaEngine._renumber))
    engine.NumbaEngine._renumber = timed("renumber", engine.NumbaEngine._renumber)  # type: ignore[method-assign]
    try:
        scene = load_scene(scene_path, sets)
        run_scene(load_scene(scene_path, [*sets, "window.width=60"]))  # compile, warm
        spent.clear()
        calls.clear()
        result = run_scene(scene)
    finally:
        for owner, name, f in saved:
            setattr(owner, name, f)
    deposit = result.flips[-1].deposit.wall_time
    accounted = sum(spent.values())
    return {
        "scene": scene_path,
        "sets": sets,
        "threads": numba.get_num_threads(),
        "grains": len(result.grains),
        "deposit_s": deposit,
        "phases_s": dict(sorted(spent.items(), key=lambda kv: -kv[1])),
        "calls": dict(calls),
        "rest_s": deposit - accounted,
    }


def _subclasses(cls: type) -> list[type]:
    out = [cls]
    for sub in cls.__subclasses__():
        out += _subclasses(sub)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene")
    parser.add_argument("--set", action="append", default=[])
    parser.add_argument("--name", default="profile")
    args = parser.parse_args()
    import sandpic.physics.bcre  # the models' rules, to be timed
    import sandpic.physics.full
    import sandpic.physics.three_layer  # noqa: F401

    doc = profile(args.scene, args.set)
    doc["command"] = "PYTHONPATH=. python " + shlex.join(
        ["benchmarks/profile_step.py", *sys.argv[1:]]
    )
    (RESULTS / f"{args.name}.json").write_text(json.dumps(doc, indent=1) + "\n")
    total = doc["deposit_s"]
    for name, s in doc["phases_s"].items():
        print(f"{name:20s} {s:8.2f} s {100 * s / total:5.1f} %")
    print(f"{'rest (Python)':20s} {doc['rest_s']:8.2f} s {100 * doc['rest_s'] / total:5.1f} %")
    print(f"{'deposit':20s} {total:8.2f} s on {doc['threads']} thread(s)")


if __name__ == "__main__":
    main()
