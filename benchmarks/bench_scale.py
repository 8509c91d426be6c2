"""A 10,000-run sweep end to end: overhead over bare Dask, memory, resume after a kill,
consolidation, browsing, and the catalog in a browser.

The sweep is 100 seeds x 100 frictions of a 40 x 30 px scene (600 grains; the planning
benchmark's scene) on an embedded ``LocalCluster`` of 2 single-threaded worker processes.

- ``overhead``: in one cluster, a bare ``client.map`` of the task function over the 10,000
  runs (all submitted at once; each writes its run file) against ``run_plan`` (batches,
  progress, dataset brought up to date every 30 s and at the end), alternately, into empty
  folders; goal: the service within 5 % (per-run overhead = the difference / runs).
  Every time here leaves out the time the processes were stopped (:class:`Stalls`).
- ``resume``: ``sandpic sweep run`` as a user runs it (its own cluster), its process's
  resident memory sampled every 0.2 s; killed (SIGKILL to its process group: it, its
  nannies and workers) once about 5,000 run files are stored; then run again to the end.
  The run files stored before the kill must be left as they were (same inode and
  modification time): nothing stored is redone. Then ``sandpic sweep consolidate`` and
  ``sandpic browse`` (with ``--where``/``--sort``, and the whole table) are timed.
- ``catalog`` (with ``--catalog``): ``sandpic catalog`` of the 10,000 runs, and its
  ``index.html`` loaded in headless Chromium: time to the load event and to re-filter.

Results go to ``benchmarks/results/scale.json``. Run from the repository root::

    PYTHONPATH=. python benchmarks/bench_scale.py [--runs-per-axis 100] [--repeats 2] [--catalog]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import psutil
from distributed import Client, LocalCluster

from benchmarks.bench_plan import TINY
from benchmarks.bench_sweep import bare, service
from sandpic.sweep.plan import Plan, plan_sweep
from sandpic.sweep.spec import load_sweep
from sandpic.sweep.store import Store

RESULTS = Path(__file__).parent / "results"


class Stalls:
    """The times this process was stopped and continued (SIGSTOP and SIGCONT: the
    machine's owner pausing background jobs while it times its own), and how long it
    was stopped in all: a thread that wakes every 50 ms and finds over a second gone."""

    def __init__(self) -> None:
        self.count = 0
        self.stopped = 0.0
        threading.Thread(target=self._watch, daemon=True).start()

    def _watch(self) -> None:
        while True:
            before = time.monotonic()
            time.sleep(0.05)
            gap = time.monotonic() - before
            if gap > 1.0:
                self.count += 1
                self.stopped += gap - 0.05


STALLS = Stalls()


def active(action: Callable[[], Any]) -> tuple[float, Any]:
    """Wall seconds of ``action()`` less the time this process was stopped meanwhile (its
    workers, children of it at the same niceness, are stopped and continued with it),
    and what it returned."""
    stopped = STALLS.stopped
    start = time.perf_counter()
    result = action()
    wall = time.perf_counter() - start
    time.sleep(0.2)  # the watcher has seen the last stop
    return wall - (STALLS.stopped - stopped), result


def make_sweep(work: Path, n: int) -> tuple[Path, Plan]:
    (work / "tiny.toml").write_text(TINY)
    frictions = [round(0.1 + 0.8 * k / n, 4) for k in range(n)]
    path = work / "scale.toml"
    path.write_text(
        f'scene = "tiny.toml"\ndescription = "{n * n} runs of a 40 x 30 scene"\n'
        f'[grid]\nseed = {list(range(n))}\n"physics.friction" = {frictions}\n'
    )
    return path, plan_sweep(load_sweep(path))


def overhead(work: Path, plan: Plan, repeats: int) -> dict[str, Any]:
    times: dict[str, list[float]] = {"bare": [], "service": []}
    with (
        LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1") as cluster,
        Client(cluster) as client,
    ):
        warm = Plan(plan.sweep, plan.runs[:50])
        bare(client, warm, work / "warm")  # the workers' imports, not timed
        address = cluster.scheduler_address
        for _ in range(repeats):
            times["bare"].append(active(lambda: bare(client, plan, work / "bare"))[0])
            print(f"bare {times['bare'][-1]:.1f} s", flush=True)
            times["service"].append(active(lambda: service(address, plan, work / "service"))[0])
            print(f"service {times['service'][-1]:.1f} s", flush=True)
    shutil.rmtree(work / "bare", ignore_errors=True)
    shutil.rmtree(work / "service", ignore_errors=True)
    runs = len(plan.runs)
    b, s = sum(times["bare"]), sum(times["service"])
    return {
        "runs": runs,
        "workers": 2,
        "seconds": times,
        "service_over_bare": s / b,
        "pair_ratios": [x / y for x, y in zip(times["service"], times["bare"], strict=True)],
        "bare_ms_per_run": 1000 * b / repeats / runs,
        "overhead_ms_per_run": 1000 * (s - b) / repeats / runs,
    }


class _Sampler:
    """Peak resident memory of one process, sampled every 0.2 s."""

    def __init__(self, pid: int) -> None:
        self.process = psutil.Process(pid)
        self.peak = 0
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while not self.stop.wait(0.2):
            try:
                self.peak = max(self.peak, self.process.memory_info().rss)
            except psutil.Error:
                return


def _stored(store: Store) -> int:
    return sum(1 for name in os.listdir(store.runs) if name.endswith(".h5"))


def _sweep_run(sweep: Path, out: Path, kill_at: int | None) -> dict[str, Any]:
    command = [sys.executable, "-m", "sandpic", "sweep", "run", str(sweep), "--out", str(out)]
    command += ["--workers", "2"]
    log = out.parent / f"{out.name}-{'killed' if kill_at else 'resumed'}.log"
    start, stopped = time.perf_counter(), STALLS.stopped
    with log.open("w") as err:
        child = subprocess.Popen(command, stderr=err, stdout=err, start_new_session=True)
        sampler = _Sampler(child.pid)
        killed = False
        store = Store(out)
        while child.poll() is None:
            time.sleep(0.5)
            if kill_at is not None and store.runs.exists() and _stored(store) >= kill_at:
                os.killpg(child.pid, signal.SIGKILL)  # the sweep, its nannies and workers
                killed = True
                child.wait()
        sampler.stop.set()
    return {
        "seconds": time.perf_counter() - start - (STALLS.stopped - stopped),
        "returncode": child.returncode,
        "killed": killed,
        "peak_rss_mib": sampler.peak / 2**20,
        "log_tail": log.read_text().strip().splitlines()[-3:],
    }


def _timed(command: list[str]) -> float:
    seconds, _ = active(lambda: subprocess.run(command, check=True, capture_output=True))
    return seconds


def resume(work: Path, sweep: Path, plan: Plan) -> dict[str, Any]:
    out = work / "results"
    runs = len(plan.runs)
    stops = STALLS.count
    killed = _sweep_run(sweep, out, kill_at=runs // 2)
    time.sleep(2)  # let the killed processes go
    store = Store(out)
    table = store.table([r.id for r in plan.runs])
    done = [r.id for r, state in zip(plan.runs, table.state, strict=True) if state == 1]
    before = {i: os.stat(store.run_path(i)) for i in done}
    leftovers = sum(1 for n in os.listdir(store.runs) if n.endswith(".tmp"))
    print(f"killed with {len(done)} stored, {leftovers} temporary files", flush=True)
    resumed = _sweep_run(sweep, out, kill_at=None)
    stops = STALLS.count - stops  # their times and memory are not comparable then
    after = {i: os.stat(store.run_path(i)) for i in done}
    redone = [
        i
        for i in done
        if (after[i].st_ino, after[i].st_mtime_ns) != (before[i].st_ino, before[i].st_mtime_ns)
    ]
    status = store.status()
    sandpic = [sys.executable, "-m", "sandpic"]
    consolidate = _timed([*sandpic, "sweep", "consolidate", str(out)])

    up_to_date, _ = active(store.write_dataset)
    browse = [*sandpic, "browse", str(out)]
    where = [*browse, "--where", "physics.friction=0.5", "--sort", "wall_time"]
    return {
        "runs": runs,
        "killed_run": killed,
        "stored_at_kill": len(done),
        "temporary_files_at_kill": leftovers,
        "resumed_run": resumed,
        "stops_during_the_sweep_runs": stops,  # seconds stopped are left out of the times
        "redone_of_stored": len(redone),
        "done_at_end": sum(1 for s, _ in status.values() if s == "done"),
        "consolidate_seconds": consolidate,
        "dataset_up_to_date_seconds": up_to_date,
        "dataset_mib": store.dataset.stat().st_size / 2**20,
        "browse_where_sort_seconds": [_timed(where) for _ in range(3)],
        "browse_all_seconds": [_timed([*browse, "--sort", "wall_time"]) for _ in range(3)],
    }


def catalog(work: Path) -> dict[str, Any]:
    out = work / "catalog"
    stops = STALLS.count
    command = [sys.executable, "-m", "sandpic", "catalog", str(work / "results"), "-o", str(out)]
    seconds = _timed(command)
    stops = STALLS.count - stops
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.by import By

    options = webdriver.ChromeOptions()
    options.binary_location = shutil.which("chromium") or "chromium"
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"):
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=options)
    try:
        loads = []
        for _ in range(3):
            driver.get((out / "index.html").as_uri())
            loads.append(
                driver.execute_script(
                    "const t = performance.getEntriesByType('navigation')[0];"
                    "return (t.loadEventEnd - t.startTime) / 1000;"
                )
            )
        start = time.perf_counter()
        bound = 'input[data-key="physics.friction"][data-bound="min"]'
        inputs = driver.find_elements(By.CSS_SELECTOR, bound)
        if inputs:
            inputs[0].send_keys("0.5")
        else:  # a short axis: a list of its values
            from selenium.webdriver.support.ui import Select

            chooser = 'select[data-key="physics.friction"]'
            Select(driver.find_element(By.CSS_SELECTOR, chooser)).select_by_index(1)
        shown = driver.find_element(By.ID, "count").text
        refilter = time.perf_counter() - start
        nodes = driver.execute_script("return document.getElementsByTagName('*').length")
    finally:
        driver.quit()
    return {
        "catalog_seconds": seconds,
        "stops_during_the_catalog": stops,
        "index_html_mib": (out / "index.html").stat().st_size / 2**20,
        "load_event_seconds": loads,
        "refilter_seconds_incl_webdriver": refilter,
        "shown_after_filter": shown,
        "dom_elements": nodes,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--runs-per-axis", type=int, default=100)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--parts", nargs="*", default=["overhead", "resume"])
    parser.add_argument("--catalog", action="store_true")
    parser.add_argument("--output", type=Path, default=RESULTS / "scale.json")
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="bench_scale."))
    results: dict[str, Any] = json.loads(args.output.read_text()) if args.output.exists() else {}
    try:
        sweep, plan = make_sweep(work, args.runs_per_axis)
        if "overhead" in args.parts:
            results["overhead"] = overhead(work, plan, args.repeats)
            print(json.dumps(results["overhead"], indent=1), flush=True)
        if "resume" in args.parts:
            results["resume"] = resume(work, sweep, plan)
            print(json.dumps(results["resume"], indent=1), flush=True)
            if args.catalog:
                results["catalog"] = catalog(work)
                print(json.dumps(results["catalog"], indent=1), flush=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    results["measured_at"] = datetime.now(UTC).isoformat(timespec="seconds")
    results["command"] = "PYTHONPATH=. python " + shlex.join(sys.argv)
    results["machine"] = {"cpus": os.cpu_count(), "python": platform.python_version()}
    args.output.parent.mkdir(exist_ok=True)
    args.output.write_text(json.dumps(results, indent=1) + "\n")


if __name__ == "__main__":
    main()
