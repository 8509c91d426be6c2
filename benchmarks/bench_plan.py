"""Planning a large sweep: 100,000 points of a tiny scene planned and their plan.json written.

The sweep has five axes of ten values on a 40 x 30 px scene: seed, friction, restitution,
the tessellation's dominant-colour probability and the window width (which the regions
read too, so that two parts of the scene vary). Measured in this process: the time of
``plan_sweep`` (every run resolved, checked and identified), of ``Store.write_plan``, and
the process's peak resident memory; and, for comparison, the time per run of resolving a
run's scene alone and hashing it (what planning did per run before parts were cached),
on the first 1,000 runs. Goals: under 10 s to plan and write, under 1 GiB.

Results go to ``benchmarks/results/plan.json``. Run from the repository root::

    PYTHONPATH=. python benchmarks/bench_plan.py
"""

from __future__ import annotations

import json
import os
import platform
import resource
import shlex
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

from sandpic.scene_file import resolve_scene
from sandpic.sweep.plan import plan_sweep, run_id
from sandpic.sweep.spec import load_sweep
from sandpic.sweep.store import Store

RESULTS = Path(__file__).parent / "results"

#: The tiny scene: 40 x 30 px, 600 grains.
TINY = """
seed = 3
[window]
width = 40
height = 30
init_height = 15
[initialization]
cell_width = [8, 20]
cell_height = [3, 8]
[segmentation]
semi_major = [8, 16]
"""


def sweep_text(values: int = 10) -> str:
    """Five axes of ``values`` values each."""
    tenths = [round(0.1 * k, 1) for k in range(1, values + 1)]
    return (
        'scene = "tiny.toml"\n[grid]\n'
        f"seed = {list(range(values))}\n"
        f'"physics.friction" = {tenths}\n'
        f'"physics.restitution" = {[round(t * 0.9, 2) for t in tenths]}\n'
        f'"initialization.dominant" = {[round(0.5 + t * 0.4, 2) for t in tenths]}\n'
        f'"window.width" = {[40 + 2 * k for k in range(values)]}\n'
    )


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        (work / "tiny.toml").write_text(TINY)
        (work / "sweep.toml").write_text(sweep_text())
        sweep = load_sweep(work / "sweep.toml")
        start = time.perf_counter()
        plan = plan_sweep(sweep)
        planned = time.perf_counter() - start
        store = Store(work / "out")
        start = time.perf_counter()
        store.write_plan(plan)
        written = time.perf_counter() - start
        plan_mib = store.plan_file.stat().st_size / 2**20
        start = time.perf_counter()
        store.read_plan()
        read = time.perf_counter() - start
        start = time.perf_counter()
        alone = plan.runs[:1000]
        for run in alone:
            assert run_id(resolve_scene(sweep.scene, run.values)) == run.id
        per_run_alone = (time.perf_counter() - start) / len(alone)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux
    result = {
        "runs": len(plan.runs),
        "axes": [len(a) for a in sweep.axes],
        "plan_seconds": planned,
        "write_plan_seconds": written,
        "plan_and_write_seconds": planned + written,
        "read_plan_seconds": read,
        "plan_json_mib": plan_mib,
        "peak_rss_mib": peak,
        "resolve_alone_ms_per_run": per_run_alone * 1e3,
        "resolve_alone_100000_runs_s_extrapolated": per_run_alone * 100_000,
        "measured_at": datetime.now(UTC).isoformat(timespec="seconds"),
        "command": "PYTHONPATH=. python " + shlex.join(sys.argv),
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version()},
    }
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "plan.json").write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
