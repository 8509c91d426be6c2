"""Why the numba engine's solve does not run twice as fast on two threads: its calls from
one run, each timed on one thread, on two, and on one while a second process solves
the same call on the other core.

The calls (``_solve_serial``'s arguments) are captured from fig14 under ``three_layer`` on
one thread, at ``--width`` px (400 or 1000, full size), every ``EVERY``-th step that has
``PARALLEL`` contacts or more. For each call, the best of ``--repeats`` rounds, each round
every way in turn (the machine's speed drifts between runs: the ways are compared within
rounds):

- *serial*: ``_solve_serial`` on one thread;
- *parallel, 1 thread*: ``_solve_parallel`` held to one thread (what its parallel regions
  cost over the serial loop);
- *parallel, 2 threads*: ``_solve_parallel`` on two, strips handed out one at a time, as
  the engine calls it; its result compared byte for byte with the serial one;
- *serial, other core busy*: ``_solve_serial`` while a second process runs
  ``_solve_serial`` on the same call in a loop (what the two cores' shared caches, memory
  and clock cost a thread that is not waiting on another);
- *strip balance*: the slowest thread's share of each parity's contacts, strips handed
  out in order to whichever of two threads is free and timed by their contacts, over an
  even split (what waiting at each parity's barrier can cost).

::

    NUMBA_NUM_THREADS=2 PYTHONPATH=. python benchmarks/solve_scaling.py --width 400
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

SCENE = Path(__file__).parents[1] / "sweeps" / "scenes" / "fig14-mountains.toml"
#: Steps between captured calls.
EVERY = 400
#: The solver's outputs (its arguments written in place): jn, jt, jb, jr, vx, vy, bx, by, w.
OUTPUTS = (7, 8, 9, 10, 11, 12, 13, 14, 15)
#: The ways each call is solved (module docstring).
WAYS = ("serial_s", "parallel_1_thread_s", "parallel_2_threads_s", "serial_other_core_busy_s")


def capture(width: int, out: Path) -> None:
    """Run fig14 at ``width`` px on one thread, keeping the solver's calls (docstring)."""
    import numba

    import sandpic.physics.engines.numba as engine
    from sandpic.pipeline import run_scene
    from sandpic.scene_file import load_scene

    sets = ["physics.model=three_layer", "physics.engine=numba", f"window.width={width}"]
    numba.set_num_threads(1)
    kept: list[list[Any]] = []
    calls = [0]
    solve = engine._solve_serial

    def wrapper(*args: Any) -> Any:
        calls[0] += 1
        if calls[0] % EVERY == 0 and args[0].shape[0] >= engine.PARALLEL:
            kept.append([np.array(a, copy=True) if isinstance(a, np.ndarray) else a for a in args])
        return solve(*args)

    engine._solve_serial = wrapper
    run_scene(load_scene(str(SCENE), sets))
    out.write_bytes(pickle.dumps(kept))


def fresh(args: list[Any]) -> list[Any]:
    return [a.copy() if isinstance(a, np.ndarray) else a for a in args]


def timed(f: Any, args: list[Any]) -> tuple[float, list[Any]]:
    out = fresh(args)
    t = time.perf_counter()
    f(*out)
    return time.perf_counter() - t, out


def balance(strip_start: np.ndarray) -> float:
    """The slowest of two threads' contacts over half of them, summed over both parities:
    strips handed out in order, each to the thread that is free first."""
    counts = np.diff(strip_start)
    worst = 0.0
    for parity in range(2):
        loads = [0.0, 0.0]
        for c in counts[parity::2]:
            loads[int(np.argmin(loads))] += c
        worst += max(loads)
    return worst / (counts.sum() / 2)


def busy(calls: Path) -> None:
    """Solve the first captured call on one thread, again and again, until killed."""
    import numba

    import sandpic.physics.engines.numba as engine

    numba.set_num_threads(1)
    args = pickle.loads(calls.read_bytes())[0]
    while True:
        engine._solve_serial(*fresh(args))


def measure(calls: Path, repeats: int) -> list[dict[str, Any]]:
    """Each call ``repeats`` rounds, each round every way in turn (the second process
    stopped but while it is meant to run), and the best of each way's rounds."""
    import numba

    import sandpic.physics.engines.numba as engine

    captured = pickle.loads(calls.read_bytes())
    threads = numba.get_num_threads()
    chunk = numba.set_parallel_chunksize(1)
    other = subprocess.Popen(
        [sys.executable, __file__, "--busy", str(calls)],
        env={**os.environ, "NUMBA_NUM_THREADS": "1"},
    )
    rows = []
    try:
        time.sleep(5.0)  # its imports and first solve
        os.kill(other.pid, signal.SIGSTOP)
        for args in captured:
            times: dict[str, list[float]] = {k: [] for k in WAYS}
            same = True
            for _ in range(repeats):
                numba.set_num_threads(1)
                t, out_serial = timed(engine._solve_serial, args)
                times["serial_s"].append(t)
                times["parallel_1_thread_s"].append(timed(engine._solve_parallel, args)[0])
                numba.set_num_threads(threads)
                t, out_par = timed(engine._solve_parallel, args)
                times["parallel_2_threads_s"].append(t)
                same &= all(np.array_equal(out_serial[i], out_par[i]) for i in OUTPUTS)
                numba.set_num_threads(1)
                os.kill(other.pid, signal.SIGCONT)
                time.sleep(0.05)
                times["serial_other_core_busy_s"].append(timed(engine._solve_serial, args)[0])
                os.kill(other.pid, signal.SIGSTOP)
            rows.append(
                {
                    "contacts": int(args[0].shape[0]),
                    "grains": int(args[11].shape[0]),
                    **{k: min(v) for k, v in times.items()},
                    "same_bytes": same,
                    "balance": balance(args[-1]),
                }
            )
    finally:
        other.kill()
        other.wait()
    numba.set_parallel_chunksize(chunk)
    numba.set_num_threads(threads)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--width", type=int, default=400)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--calls", type=Path, help="captured calls (default: capture them)")
    parser.add_argument("--busy", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--capture-to", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--name", default=None)
    a = parser.parse_args()
    if a.busy:
        busy(a.busy)
        return
    if a.capture_to:
        capture(a.width, a.capture_to)
        return
    rows = measure(captured_calls(a.calls, a.width), a.repeats)
    total = {k: sum(r[k] for r in rows) for k in rows[0] if k.endswith("_s")}
    doc = {
        "command": "NUMBA_NUM_THREADS=2 PYTHONPATH=. python benchmarks/solve_scaling.py "
        + " ".join(sys.argv[1:]),
        "time": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "width": a.width,
        "rows": rows,
        "total": total,
    }
    for r in rows:
        print(
            f"{r['contacts']:>7} contacts {r['grains']:>7} grains"
            f"  serial {r['serial_s'] * 1e3:7.2f} ms"
            f"  par/1 {r['parallel_1_thread_s'] / r['serial_s']:.3f}"
            f"  2 threads {r['serial_s'] / r['parallel_2_threads_s']:.2f}x"
            f"  busy {r['serial_other_core_busy_s'] / r['serial_s']:.3f}"
            f"  balance {r['balance']:.3f}  same {r['same_bytes']}"
        )
    s = total["serial_s"]
    print(
        f"all: 2 threads {s / total['parallel_2_threads_s']:.2f}x, parallel on 1 thread "
        f"{total['parallel_1_thread_s'] / s:.3f}, other core busy "
        f"{total['serial_other_core_busy_s'] / s:.3f}"
    )
    if a.name:
        path = Path(__file__).parent / "results" / f"{a.name}.json"
        path.write_text(json.dumps(doc, indent=1) + "\n")


def captured_calls(calls: Path | None, width: int) -> Path:
    """The file of the captured calls: ``calls`` if given, else the calls captured now at
    ``width`` px (:func:`capture_in_child`) into a temporary folder, named on the way."""
    if calls is not None:
        return calls
    calls = Path(tempfile.mkdtemp()) / "solve-calls.pkl"
    capture_in_child(width, calls)
    print(f"calls captured in {calls}")
    return calls


def capture_in_child(width: int, calls: Path) -> None:
    """Capture in a process of its own on one thread (its run compiles and warms nothing
    that the timing shares)."""
    command = [sys.executable, __file__, "--width", str(width), "--capture-to", str(calls)]
    subprocess.run(command, check=True, env={**os.environ, "NUMBA_NUM_THREADS": "1"})


if __name__ == "__main__":
    main()
