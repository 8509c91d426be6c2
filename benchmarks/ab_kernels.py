"""The landing's lift and the numba engine's broadphase of 697bafa (``--old``, a
checkout of it) against this checkout's, on the calls of one run: in one process, each call
timed best of 9 by each (a landing's lift: best of 3), the outputs compared byte for byte.

The calls are captured from fig14 at 400 px under ``three_layer`` on one thread, run by the
old checkout in a process of its own (``PYTHONPATH`` set to it): every landing's lift
(``clear_of``; 240 of them kept, the 40 dearest and 200 more at random) and the
broadphase of steps 1,500 and 3,000. The new broadphase takes the old calls' arguments as
this checkout's engine passes them (the grains copied in the grid's order,
:func:`~sandpic.physics.engines.numba_contacts.floor_lows`)::

    NUMBA_NUM_THREADS=1 PYTHONPATH=. python benchmarks/ab_kernels.py --old /path/to/697bafa
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import pickle
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

SCENE = Path(__file__).parents[1] / "sweeps" / "scenes" / "fig14-mountains.toml"
SETS = ["physics.model=three_layer", "physics.engine=numba", "window.width=400"]
#: The steps whose broadphase is captured.
STEPS = (1500, 3000)


def capture(out: Path) -> None:
    """Run the scene with the sandpic first on the path, keeping the calls (module docstring)."""
    import sandpic.physics.bodies as bodies
    import sandpic.physics.engines.numba as engine
    from sandpic.pipeline import run_scene
    from sandpic.scene_file import load_scene

    kept: dict[str, list[Any]] = {"clear_of": [], "contacts": []}
    calls = {"contacts": 0}

    def copy(args: tuple[Any, ...]) -> list[Any]:
        return [np.array(a, copy=True) if isinstance(a, np.ndarray) else a for a in args]

    def at_steps(name: str, f: Any) -> Any:
        def wrapper(*args: Any) -> Any:
            calls[name] += 1
            if calls[name] in STEPS:
                kept[name].append(copy(args))
            return f(*args)

        return wrapper

    def lift(f: Any) -> Any:
        def wrapper(*args: Any) -> Any:
            t = time.perf_counter()
            y = f(*args)
            kept["clear_of"].append((time.perf_counter() - t, copy(args), y))
            return y

        return wrapper

    run_scene(load_scene(str(SCENE), [*SETS, "window.width=60"]))  # compile, warm
    bodies.clear_of = lift(bodies.clear_of)
    engine.find_contacts = at_steps("contacts", engine.find_contacts)
    run_scene(load_scene(str(SCENE), SETS))
    lifts = sorted(kept["clear_of"], key=lambda c: -c[0])
    kept["clear_of"] = lifts[:40] + random.Random(0).sample(lifts[40:], 200)
    out.write_bytes(pickle.dumps(kept))


def load(name: str, path: Path) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def best(f: Any, args: Any, k: int = 9) -> float:
    times = []
    for _ in range(k):
        a = args()
        t = time.perf_counter()
        f(*a)
        times.append(time.perf_counter() - t)
    return min(times)


def compare(kept: dict[str, list[Any]], old: Path) -> None:
    import sandpic.physics.bodies as bodies
    import sandpic.physics.engines.numba_contacts as new_contacts

    engines = old / "sandpic" / "physics" / "engines"
    old_contacts = load("old_numba_contacts", engines / "numba_contacts.py")
    old_bodies = load("old_bodies", old / "sandpic" / "physics" / "bodies.py")

    lifts = kept["clear_of"]
    same = all(np.array_equal(bodies.clear_of(*a), y) for _, a, y in lifts)
    t_old = sum(best(old_bodies.clear_of, lambda a=a: a, 3) for _, a, _ in lifts)
    t_new = sum(best(bodies.clear_of, lambda a=a: a, 3) for _, a, _ in lifts)
    print(f"clear_of, {len(lifts)} landings: {t_old:.2f} -> {t_new:.2f} s "
          f"({t_old / t_new:.2f}x), same bytes {same}")  # fmt: skip

    written = (18, 19, 20, 21, 22, 23, 24, 25, 26, 28)  # the contacts, by grain, by strip
    for c in kept["contacts"]:
        n = c[6].shape[0]

        def old_args(c: list[Any] = c) -> list[Any]:
            return [v.copy() if k in written else v for k, v in enumerate(c)]

        def new_args(c: list[Any] = c, n: int = n) -> list[Any]:
            head = [v.copy() if k in written else v for k, v in enumerate(c[:30])]
            floats = [np.empty(n) for _ in range(3)]
            q = [*floats, np.empty(n, np.int64), np.empty(n)]
            return [*head, new_contacts.floor_lows(c[15]), *q, c[30]]

        a, b = old_args(), new_args()
        count = old_contacts.find_contacts(*a)
        same = count == new_contacts.find_contacts(*b)
        same = same and all(np.array_equal(a[k], b[k]) for k in written)
        t_old = best(old_contacts.find_contacts, old_args)
        t_new = best(new_contacts.find_contacts, new_args)
        print(f"broadphase, {n} grains, {count} contacts: {1e3 * t_old:.2f} -> "
              f"{1e3 * t_new:.2f} ms ({t_old / t_new:.2f}x), same bytes {same}")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", type=Path, required=True, help="a checkout of 697bafa")
    parser.add_argument("--capture", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.capture:
        capture(args.capture)
        return
    with tempfile.TemporaryDirectory() as tmp:
        calls = Path(tmp) / "calls.pickle"
        env = {**os.environ, "PYTHONPATH": str(args.old), "NUMBA_NUM_THREADS": "1"}
        command = [sys.executable, __file__, "--old", str(args.old), "--capture", str(calls)]
        subprocess.run(command, env=env, check=True)
        kept = pickle.loads(calls.read_bytes())
    compare(kept, args.old)


if __name__ == "__main__":
    main()
