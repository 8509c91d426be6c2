"""The results store at scale: 100,000 runs consolidated, 1,000 more added, browsed.

A 101,000-point sweep of a 40 x 30 px scene (seed x friction, 100 x 1,010) is planned
and its plan written. One run is computed for real; its file is copied under every other
run's id with the id stamped in (``run_id`` attribute), so that each is a whole, valid run
file of its id as the store checks it. Then, timed:

- ``from reports``: the first 100,000 consolidated as a sweep does it, from the reports
  its workers return (:class:`~sandpic.sweep.store.Stored`), no run file read back;
- ``rebuild`` (with ``--rebuild``): ``sweep consolidate`` of them, every file read;
- ``add``: 1,000 more run files appear and the dataset is brought up to date (goal: under
  30 s): only those are read, the others' pictures copied from the dataset as chunks;
- ``browse``: ``sandpic browse DIR --where ... --sort wall_time`` as a subprocess, start-up
  included (goal: under 2 s), over 101,000 runs, and the whole table printed;
- ``one_run``: the lazily opened dataset (``Store.open_dataset``), one run's picture read.

Times leave out the time the process was stopped (``bench_scale.Stalls``).

Results go to ``benchmarks/results/store.json``. Run from the repository root::

    PYTHONPATH=. python benchmarks/bench_store.py [--seeds 100] [--frictions 1010] [--rebuild]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import resource
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import h5py

from benchmarks.bench_plan import TINY
from benchmarks.bench_scale import active
from sandpic.sweep.plan import plan_sweep
from sandpic.sweep.spec import load_sweep
from sandpic.sweep.store import Store, Stored
from sandpic.sweep.task import compute

RESULTS = Path(__file__).parent / "results"
#: Runs added to the consolidated dataset in ``add``.
ADDED = 1000


def stamp_copies(store: Store, template: Path, ids: list[str], report: Stored) -> dict[str, Stored]:
    """A copy of the run file ``template`` under each id, its ``run_id`` set to it; and
    the report its writer would have made of each (:meth:`Store.report`)."""
    data = template.read_bytes()
    reports = {}
    for run_id in ids:
        path = store.run_path(run_id)
        path.write_bytes(data)
        with h5py.File(path, "r+") as f:
            f.attrs["run_id"] = run_id
        st = os.stat(path)
        summary = dataclasses.replace(report.summary, path=path)
        key = (st.st_ino, st.st_size, st.st_mtime_ns)
        reports[run_id] = dataclasses.replace(report, run_id=run_id, key=key, summary=summary)
    return reports


def timed(command: list[str]) -> tuple[float, str]:
    seconds, done = active(
        lambda: subprocess.run(command, capture_output=True, text=True, check=True)
    )
    return seconds, done.stdout


def seconds(action: Any) -> float:
    """Wall time of ``action()``, less the time this process was stopped meanwhile."""
    taken, _ = active(action)
    return taken


def measure(work: Path, seeds: int, frictions: int, full_rebuild: bool) -> dict[str, Any]:
    (work / "tiny.toml").write_text(TINY)
    sweep = work / "big.toml"
    values = [round(0.1 + 0.8 * k / frictions, 6) for k in range(frictions)]
    sweep.write_text(
        f'scene = "tiny.toml"\n[grid]\nseed = {list(range(seeds))}\n"physics.friction" = {values}\n'
    )
    plan = plan_sweep(load_sweep(sweep))
    store = Store(work / "out")
    store.write_plan(plan)
    first = plan.runs[0]
    ds = compute(str(first.scene.source), first.values, first.id)
    report = store.report(ds, store.write_run(ds))
    ids = [r.id for r in plan.runs]
    start = time.perf_counter()
    reports = stamp_copies(store, store.run_path(first.id), ids[1 : len(ids) - ADDED], report)
    reports[first.id] = report
    made = time.perf_counter() - start
    print(f"{len(ids) - ADDED:,} run files made in {made:.0f} s", flush=True)

    # as a sweep does: from its workers' reports, no run file read back
    from_reports = seconds(lambda: store.write_dataset(known=reports))
    print(f"consolidated from reports in {from_reports:.1f} s", flush=True)
    rebuild = seconds(lambda: store.write_dataset(rebuild=True)) if full_rebuild else None
    print(f"rebuilt in {rebuild} s", flush=True)
    stamp_copies(store, store.run_path(first.id), ids[len(ids) - ADDED :], report)

    add = seconds(store.write_dataset)
    print(f"{ADDED} added in {add:.1f} s", flush=True)
    store.write_dataset()
    nothing = seconds(store.write_dataset)

    sandpic = [sys.executable, "-m", "sandpic", "browse", str(store.root)]
    where = [
        *sandpic,
        "--where",
        f"physics.friction={values[frictions // 2]}",
        "--sort",
        "wall_time",
    ]
    browse_where = [timed(where)[0] for _ in range(3)]
    lines = timed(where)[1].count("\n")
    browse_all = [timed([*sandpic, "--sort", "wall_time"])[0] for _ in range(3)]

    def read_one() -> tuple[float, float, Any]:
        start = time.perf_counter()
        with store.open_dataset() as ds:
            opened = time.perf_counter() - start
            picture = ds.image.isel(seed=seeds // 2, **{"physics.friction": 3}).values
        return opened, time.perf_counter() - start, picture

    _, (opened, one_run, picture) = active(read_one)
    assert picture.any()
    return {
        "runs": len(ids),
        "image_shape": list(picture.shape),
        "rebuild_runs": len(ids) - ADDED,
        "consolidate_from_reports_seconds": from_reports,
        "rebuild_seconds": rebuild,
        "added_runs": ADDED,
        "add_seconds": add,
        "up_to_date_seconds": nothing,
        "dataset_mib": store.dataset.stat().st_size / 2**20,
        "browse_where_sort_seconds": browse_where,
        "browse_where_rows": lines - 2,
        "browse_all_sorted_seconds": browse_all,
        "open_dataset_seconds": opened,
        "open_and_read_one_run_seconds": one_run,
        "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=100)
    parser.add_argument("--frictions", type=int, default=1010)
    parser.add_argument(
        "--rebuild", action="store_true", help="also time sweep consolidate of the 100,000"
    )
    parser.add_argument(
        "--work", type=Path, help="folder for the runs, kept (default: a temporary one, removed)"
    )
    parser.add_argument("--output", type=Path, default=RESULTS / "store.json")
    args = parser.parse_args()
    work = args.work or Path(tempfile.mkdtemp(prefix="bench_store."))
    work.mkdir(parents=True, exist_ok=True)
    try:
        measured = measure(work, args.seeds, args.frictions, args.rebuild)
    finally:
        if args.work is None:  # a folder given is the user's: left as it is
            shutil.rmtree(work, ignore_errors=True)
    measured["measured_at"] = datetime.now(UTC).isoformat(timespec="seconds")
    measured["command"] = "PYTHONPATH=. python " + shlex.join(sys.argv)
    measured["machine"] = {"cpus": os.cpu_count(), "python": platform.python_version()}
    args.output.parent.mkdir(exist_ok=True)
    args.output.write_text(json.dumps(measured, indent=1) + "\n")
    print(json.dumps(measured, indent=1))


if __name__ == "__main__":
    main()
