"""Start-up of the commands that read results: ``sandpic browse`` and ``sandpic --help``.

Each command runs in a fresh interpreter (``python -c`` calling ``sandpic.cli.main``)
``REPEATS`` times over a 2 x 2 results folder of the tiny scene; the median wall time is
reported, with the modules the command loaded that only a simulation needs. ``--source
DIR`` times the sandpic package found in ``DIR`` (a checkout of another commit, e.g.
``git archive eaffaf3 sandpic | tar -x -C /tmp/base``) instead of this one.

Results are merged into ``benchmarks/results/startup.json`` under ``--label``. Run from
the repository root::

    PYTHONPATH=. python benchmarks/bench_startup.py --label after
    PYTHONPATH=. python benchmarks/bench_startup.py --label before --source /tmp/base
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

from sandpic.sweep.plan import plan_sweep
from sandpic.sweep.spec import load_sweep
from sandpic.sweep.store import Store
from sandpic.sweep.task import compute

RESULTS = Path(__file__).parent / "results"
REPEATS = 10
TINY = "[window]\nwidth = 40\nheight = 30\ninit_height = 15\n[segmentation]\nsemi_major = [8, 16]\n"
HEAVY = ("pymunk", "numba", "scipy", "xarray", "dask", "distributed", "sandpic.pipeline")


def timed(argv: list[str], source: Path, cwd: Path) -> tuple[float, list[str]]:
    """Median wall seconds of the command, and the heavy modules it loaded."""
    script = (
        "import json, sys\nfrom sandpic.cli.main import main\n"
        f"try:\n    main({argv!r})\nexcept SystemExit:\n    pass\n"
        "print(json.dumps([sys.modules['sandpic'].__file__, sorted(sys.modules)]), "
        "file=sys.stderr)\n"
    )
    env = {**os.environ, "PYTHONPATH": str(source)}
    seconds = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        done = subprocess.run(
            [sys.executable, "-c", script], cwd=cwd, env=env, capture_output=True, text=True
        )
        seconds.append(time.perf_counter() - start)
    where, modules = json.loads(done.stderr.splitlines()[-1])
    assert Path(where).is_relative_to(source), where
    heavy = sorted({m.split(".")[0] if m.split(".")[0] != "sandpic" else m for m in modules
                    if any(m == h or m.startswith(h + ".") for h in HEAVY)})  # fmt: skip
    return statistics.median(seconds), heavy


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--label", required=True)
    parser.add_argument("--source", type=Path, default=Path(__file__).parents[1])
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        (work / "tiny.toml").write_text(TINY)
        (work / "sweep.toml").write_text(
            'scene = "tiny.toml"\n[grid]\n"physics.friction" = [0.2, 0.9]\nseed = [1, 2]\n'
        )
        plan = plan_sweep(load_sweep(work / "sweep.toml"))
        store = Store(work / "results")
        store.write_plan(plan)
        for run in plan.runs:
            store.write_run(compute(str(run.scene.source), run.values, run.id))
        store.write_dataset()
        measured = {}
        for name, argv in (
            ("browse", ["browse", str(store.root)]),
            ("help", ["--help"]),
        ):
            seconds, heavy = timed(argv, args.source.resolve(), work)
            measured[name] = {"median_s": seconds, "heavy_modules_loaded": heavy}
    measured["repeats"] = REPEATS
    measured["source"] = str(args.source)
    measured["measured_at"] = datetime.now(UTC).isoformat(timespec="seconds")
    measured["command"] = "PYTHONPATH=. python " + shlex.join(sys.argv)
    out = RESULTS / "startup.json"
    results = json.loads(out.read_text()) if out.exists() else {}
    results[args.label] = measured
    out.write_text(json.dumps(results, indent=1) + "\n")
    print(json.dumps(measured, indent=1))


if __name__ == "__main__":
    main()
