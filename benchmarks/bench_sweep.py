"""The sweep service's costs: its overhead over bare Dask, scaling with workers, and
consolidating many run files.

- ``overhead``: 64 short runs on 2 workers through ``run_plan`` (store, progress, dataset)
  against a bare ``client.map`` of the same task function (which computes a run and writes
  its file), in the same cluster, measured alternately (bare, service, four times each);
  goal: the service within 5 %.
- ``scaling``: the same CPU-bound runs on 1 worker and on 2 (a fresh embedded cluster
  each); goal: at least 1.85 times the throughput.
- ``throughput``: the same 16 runs per second on 1 to 4 workers of a cluster started with
  ``cluster/local.sh`` (real ``dask scheduler`` and ``dask worker`` processes).
- ``shipping``: run files shipped back to the sweep's process (as from workers that do
  not share the results folder) against written by the workers, 64 short runs and 16 of
  the CPU-bound ones on 2 workers, measured alternately (four times each), wall time and
  CPU seconds of the workers and of the sweep's process; goal: shipped within 10 %.
- ``consolidate``: 1,000 run files on a 10 x 100 grid, rebuilt into the dataset; goal:
  under 30 s.

Results go to ``benchmarks/results/sweep.json``. Run from the repository root::

    PYTHONPATH=. python benchmarks/bench_sweep.py [overhead] [scaling] [throughput] [shipping]
        [consolidate]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shlex
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from distributed import Client, LocalCluster, wait

from sandpic.sweep.plan import Plan, plan_sweep
from sandpic.sweep.runner import run_plan
from sandpic.sweep.spec import load_sweep
from sandpic.sweep.store import Store
from sandpic.sweep.task import compute, execute

RESULTS = Path(__file__).parent / "results"

#: The short runs of ``overhead``: 400 x 280 heightfield scenes, about 0.5 s each.
SHORT = """
[window]
width = 400
height = 280
init_height = 140
[segmentation]
semi_major = [30, 60]
"""
#: The CPU-bound runs of ``scaling``: the default 1000 x 700 scene (350,000 grains).
LONG = "[window]\nwidth = 1000\n"
#: Alternations of bare and service runs in ``overhead`` (the machine's noise between two
#: runs of the same thing is several per cent).
REPEATS = 4


def make_sweep(folder: Path, scene: str, runs: int) -> Plan:
    """A sweep of ``runs`` seeds over ``scene``, planned."""
    (folder / "scene.toml").write_text(scene)
    path = folder / "sweep.toml"
    path.write_text(f'scene = "scene.toml"\n[grid]\nseed = {list(range(runs))}\n')
    return plan_sweep(load_sweep(path))


def bare(client: Client, plan: Plan, out: Path) -> float:
    """Wall time of a plain ``client.map`` of the task function over the plan's runs
    (which writes each run file into ``out``)."""
    shutil.rmtree(out, ignore_errors=True)
    start = time.perf_counter()
    futures = client.map(
        execute,
        [str(out)] * len(plan.runs),
        [str(r.scene.source) for r in plan.runs],
        [r.values for r in plan.runs],
        [r.id for r in plan.runs],
        pure=False,
    )
    wait(futures)
    client.gather(futures)
    return time.perf_counter() - start


def service(address: str, plan: Plan, out: Path, *, ship: bool = False) -> float:
    """Wall time of ``run_plan`` into an empty results folder (``ship``: every run file
    shipped back)."""
    shutil.rmtree(out, ignore_errors=True)
    start = time.perf_counter()
    run_plan(plan, Store(out), scheduler=address, ship=ship)
    return time.perf_counter() - start


def overhead(work: Path) -> dict[str, Any]:
    plan = make_sweep(work, SHORT, 64)
    times: dict[str, list[float]] = {"bare": [], "service": []}
    with (
        LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1") as cluster,
        Client(cluster) as client,
    ):
        bare(client, plan, work / "bare")  # warm the workers' imports
        for _ in range(REPEATS):
            times["bare"].append(bare(client, plan, work / "bare"))
            times["service"].append(service(cluster.scheduler_address, plan, work / "out"))
    pairs = [s / b for s, b in zip(times["service"], times["bare"], strict=True)]
    return {
        "runs": 64,
        "workers": 2,
        "seconds": times,
        "service_over_bare": sum(times["service"]) / sum(times["bare"]),
        "pair_ratios": pairs,
    }


def scaling(work: Path) -> dict[str, Any]:
    plan = make_sweep(work, LONG, 16)
    seconds = {}
    for workers in (1, 2):
        with LocalCluster(n_workers=workers, threads_per_worker=1, host="127.0.0.1") as cluster:
            with Client(cluster) as client:
                bare(client, make_sweep(work, LONG, 1), work / "warm")  # not timed
            seconds[workers] = service(cluster.scheduler_address, plan, work / f"out{workers}")
    return {
        "runs": 16,
        "seconds": seconds,
        "throughput_runs_per_s": {w: 16 / s for w, s in seconds.items()},
        "speedup_2_over_1": seconds[1] / seconds[2],
    }


def throughput(work: Path) -> dict[str, Any]:
    """Runs per second against the number of workers of a cluster started with
    ``cluster/local.sh`` (a scheduler and worker processes from the ``dask`` command line)."""
    plan = make_sweep(work, LONG, 16)
    local = Path(__file__).parents[1] / "cluster" / "local.sh"
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    rates = {}
    for workers in (1, 2, 3, 4):
        port = _free_port()
        env.update(SCHEDULER_PORT=str(port), DASHBOARD_PORT=str(_free_port()))
        state = work / f"state{workers}"
        subprocess.run([str(local), "start", str(workers), str(state)], env=env, check=True)
        try:
            address = f"tcp://127.0.0.1:{port}"
            with Client(address, timeout=60) as client:
                client.wait_for_workers(workers, timeout=120)
                bare(client, make_sweep(work, LONG, 1), work / "warm")  # not timed
            seconds = service(address, plan, work / f"out{workers}")
        finally:
            subprocess.run([str(local), "stop", str(state)], env=env, check=True)
        rates[workers] = 16 / seconds
    return {"runs": 16, "cores": os.cpu_count(), "runs_per_s": rates}


def shipping(work: Path, repeats: int = REPEATS) -> dict[str, Any]:
    results: dict[str, Any] = {}
    with (
        LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1") as cluster,
        Client(cluster) as client,
    ):
        for name, scene, runs in (("short", SHORT, 64), ("full_size", LONG, 16)):
            folder = work / name
            folder.mkdir()
            bare(client, make_sweep(folder, scene, 1), folder / "warm")  # not timed
            plan = make_sweep(folder, scene, runs)
            times: dict[str, list[float]] = {"written": [], "shipped": []}
            cpu: dict[str, list[dict[str, float]]] = {"written": [], "shipped": []}
            for _ in range(repeats):
                for mode in ("written", "shipped"):
                    before = _cpu(client)
                    times[mode].append(
                        service(
                            cluster.scheduler_address, plan, folder / mode, ship=mode == "shipped"
                        )
                    )
                    after = _cpu(client)
                    cpu[mode].append({k: after[k] - before[k] for k in before})
            sizes = [p.stat().st_size for p in (folder / "shipped" / "runs").glob("*.h5")]
            results[name] = {
                "runs": runs,
                "run_file_mib": sum(sizes) / len(sizes) / 2**20,
                "seconds": times,
                "shipped_over_written": sum(times["shipped"]) / sum(times["written"]),
                "pair_ratios": [
                    s / w for s, w in zip(times["shipped"], times["written"], strict=True)
                ],
                "cpu_seconds_per_run": {
                    mode: {k: sum(c[k] for c in cpu[mode]) / (repeats * runs) for k in cpu[mode][0]}
                    for mode in cpu
                },
            }
    return {"workers": 2, "repeats": repeats, **results}


def _cpu(client: Client) -> dict[str, float]:
    """CPU seconds so far of this process (the sweep's, with the embedded cluster's
    scheduler) and of the workers, all together."""
    import psutil

    def used() -> float:
        t = psutil.Process().cpu_times()
        return float(t.user + t.system)

    return {"sweep_and_scheduler": used(), "workers": sum(client.run(used).values())}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def consolidate(work: Path) -> dict[str, Any]:
    """1,000 run files (copies of one real run under each planned id), then the rebuild."""
    (work / "scene.toml").write_text(SHORT)
    path = work / "sweep.toml"
    path.write_text(
        'scene = "scene.toml"\n[grid]\n'
        f'"physics.friction" = {[round(0.1 * k, 1) for k in range(1, 11)]}\n'
        f"seed = {list(range(100))}\n"
    )
    plan = plan_sweep(load_sweep(path))
    store = Store(work / "out")
    store.write_plan(plan)
    first = compute(str(plan.runs[0].scene.source), plan.runs[0].values, plan.runs[0].id)
    for run in plan.runs:  # the same content, each file stamped with its own id
        first.attrs["run_id"] = run.id
        store.write_run(first)
    start = time.perf_counter()
    store.write_dataset()
    seconds = time.perf_counter() - start
    return {
        "run_files": len(plan.runs),
        "image_shape": list(first.image.shape),
        "seconds": seconds,
        "dataset_mib": store.dataset.stat().st_size / 2**20,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "parts",
        nargs="*",
        default=["overhead", "scaling", "throughput", "shipping", "consolidate"],
    )
    parser.add_argument(
        "--repeats", type=int, default=REPEATS, help="alternations in shipping (default 4)"
    )
    args = parser.parse_args()
    RESULTS.mkdir(exist_ok=True)
    out = RESULTS / "sweep.json"
    results: dict[str, Any] = json.loads(out.read_text()) if out.exists() else {}
    for part in args.parts:
        with tempfile.TemporaryDirectory() as tmp:
            print(f"{part} ...", flush=True)
            parts = {
                "overhead": overhead,
                "scaling": scaling,
                "throughput": throughput,
                "shipping": shipping,
                "consolidate": consolidate,
            }
            measured = (
                shipping(Path(tmp), args.repeats) if part == "shipping" else parts[part](Path(tmp))
            )
        measured["measured_at"] = datetime.now(UTC).isoformat(timespec="seconds")
        measured["command"] = "PYTHONPATH=. python " + shlex.join(sys.argv)
        results[part] = measured
        print(json.dumps(measured, indent=1), flush=True)
    results["machine"] = {"cpus": os.cpu_count(), "python": platform.python_version()}
    out.write_text(json.dumps(results, indent=1) + "\n")


if __name__ == "__main__":
    main()
