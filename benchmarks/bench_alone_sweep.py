"""A run alone against the same run in a sweep, for one or more checkouts side by side.

Every way runs in fresh processes of whichever sandpic the ``--code`` checkout holds
(``PYTHONPATH``), one after the other, so that the ways and the checkouts are compared in
one run on one machine:

- ``alone``: ``benchmarks/bench_ab.py`` in a process of its own, one numba thread;
- ``trim``: the same with ``MALLOC_TRIM_THRESHOLD_=65536`` in its environment, as Dask's
  nanny starts every worker by default (``distributed.nanny.pre-spawn-environ``);
- ``embedded-1``: ``sandpic sweep run --workers 1`` of a one-run sweep (the embedded
  cluster gives its one worker ``cores`` numba threads);
- ``embedded-2``: a two-run sweep (two seeds) on ``--workers 2`` (one thread each): its
  throughput (runs over the sweep's wall time) against ``embedded-1``'s;
- ``local``: the one-run sweep on a ``cluster/local.sh`` cluster of one worker (``dask
  worker`` started by hand), the checkout's own script and its ``cluster/dask.yaml``.

A way's time is each run's deposit time (``deposit_time`` of the run file for a sweep), and
for ``alone`` and ``trim`` the process's user and system CPU seconds and peak memory. The
cases: ``fig14``, the paper's Fig. 14 at full size under ``three_layer`` on numba (seed 14;
14 and 15 in ``embedded-2``); ``short``, the study scene under ``three_layer`` (about
2 s). Keep the other core quiet while it runs. Writes ``benchmarks/results/alone_sweep.json``
and ``.md``::

    PYTHONPATH=. python benchmarks/bench_alone_sweep.py --code /path/to/old --code . \
        [--case fig14 --case short] [--way alone ...]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import shlex
import socket
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import xarray as xr

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"

#: The cases: scene, values set on it, and the seeds of their sweeps.
CASES: dict[str, tuple[str, dict[str, Any], list[int]]] = {
    "fig14": (
        "sweeps/scenes/fig14-mountains.toml",
        {"physics.model": "three_layer", "physics.engine": "numba"},
        [14, 15],
    ),
    "short": (
        "sweeps/scenes/study.toml",
        {"physics.model": "three_layer", "physics.engine": "numba", "window.width": 250},
        [1, 2],
    ),
}
WAYS = ("alone", "trim", "embedded-1", "embedded-2", "local")


def _env(code: Path, **extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "MALLOC_TRIM_THRESHOLD_"}
    env.update(PYTHONPATH=str(code), **extra)
    return env


def alone(code: Path, case: str, work: Path, trim: bool) -> dict[str, Any]:
    """One run of the case (its first seed) in a process of its own."""
    scene, values, seeds = CASES[case]
    extra = {"NUMBA_NUM_THREADS": "1"}
    if trim:
        extra["MALLOC_TRIM_THRESHOLD_"] = "65536"
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks/bench_ab.py"), str(ROOT / scene),
         str(work / "alone.h5"), json.dumps({**values, "seed": seeds[0]})],
        env=_env(code, **extra), check=True, capture_output=True, text=True,
    )  # fmt: skip
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    run = json.loads(out.stdout.strip().splitlines()[-1])
    return {
        "deposit_s": [run["deposit_s"]],
        "user_s": after.ru_utime - before.ru_utime,
        "sys_s": after.ru_stime - before.ru_stime,
        "peak_mib": after.ru_maxrss / 1024,
    }


def _sweep_file(case: str, work: Path, runs: int) -> Path:
    scene, values, seeds = CASES[case]
    lines = [f'scene = "{ROOT / scene}"', "[set]"]
    lines += [f'"{k}" = {json.dumps(v)}' for k, v in values.items()]
    lines += ["[grid]", f"seed = {json.dumps(seeds[:runs])}"]
    path = work / f"{case}-{runs}.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def in_sweep(code: Path, case: str, work: Path, args: list[str], runs: int = 1) -> dict[str, Any]:
    """The case's sweep of its first ``runs`` seeds through ``sandpic sweep run ARGS``:
    each run's deposit time, and the sweep's wall time."""
    out = work / f"results-{time.monotonic_ns()}"
    start = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "sandpic", "sweep", "run", str(_sweep_file(case, work, runs)),
         "--out", str(out), "-q", *args],
        env=_env(code), check=True, capture_output=True, text=True, cwd=work,
    )  # fmt: skip
    wall = time.perf_counter() - start
    deposits = []
    for path in sorted((out / "runs").glob("*.h5")):
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            deposits.append(float(ds.deposit_time))
    return {"deposit_s": deposits, "sweep_wall_s": wall}


def on_local_cluster(code: Path, case: str, work: Path) -> dict[str, Any]:
    """The case's sweep on a ``cluster/local.sh`` cluster of one worker."""
    port = _free_port()
    state = work / f"local-{port}"
    env = _env(code, SCHEDULER_PORT=str(port), DASHBOARD_PORT=str(_free_port()))
    env["PATH"] = f"{Path(sys.executable).parent}:{env['PATH']}"
    local = str(code / "cluster/local.sh")  # the checkout's own, with its cluster/dask.yaml
    subprocess.run([local, "start", "1", str(state)], env=env, check=True, capture_output=True)
    try:
        _wait_for_worker(f"tcp://127.0.0.1:{port}")
        return in_sweep(code, case, work, ["--scheduler", f"tcp://127.0.0.1:{port}"])
    finally:
        subprocess.run([local, "stop", str(state)], env=env, check=True, capture_output=True)
        time.sleep(2)


def _wait_for_worker(address: str) -> None:
    from distributed import Client

    with Client(address, timeout=60) as client:
        client.wait_for_workers(1, timeout=60)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


def measure(code: Path, case: str, way: str, work: Path) -> dict[str, Any]:
    if way in ("alone", "trim"):
        return alone(code, case, work, trim=way == "trim")
    if way == "local":
        return on_local_cluster(code, case, work)
    workers = int(way.split("-")[1])
    return in_sweep(code, case, work, ["--workers", str(workers)], runs=workers)


def table(rows: list[dict[str, Any]]) -> str:
    """The results as a Markdown table, each way's mean deposit against ``alone``'s."""
    lines = [
        "| code | case | way | deposit per run (s) | against alone | user / sys (s) "
        "| peak (MiB) | sweep wall (s) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    base = {
        (r["code"], r["case"]): sum(r["deposit_s"]) / len(r["deposit_s"])
        for r in rows
        if r["way"] == "alone"
    }
    for r in rows:
        mean = sum(r["deposit_s"]) / len(r["deposit_s"])
        ref = base.get((r["code"], r["case"]))
        ratio = f"{mean / ref:.3f}" if ref else "-"
        cpu = f"{r['user_s']:.1f} / {r['sys_s']:.1f}" if "user_s" in r else "-"
        peak = f"{r['peak_mib']:.0f}" if "peak_mib" in r else "-"
        wall = f"{r['sweep_wall_s']:.1f}" if "sweep_wall_s" in r else "-"
        each = " / ".join(f"{d:.1f}" for d in r["deposit_s"])
        lines.append(
            f"| {r['code_label']} | {r['case']} | {r['way']} | {each} | {ratio} | {cpu} "
            f"| {peak} | {wall} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--code", action="append", type=Path, help="a checkout (default .)")
    parser.add_argument("--case", action="append", choices=sorted(CASES))
    parser.add_argument("--way", action="append", choices=WAYS)
    parser.add_argument("--name", default="alone_sweep", help="name of the files written")
    args = parser.parse_args()
    codes = [c.resolve() for c in args.code or [Path(".")]]
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as tmp:
        for case in args.case or ["short", "fig14"]:
            for way in args.way or WAYS:
                for code in codes:
                    label = _label(code)
                    result = measure(code, case, way, Path(tmp))
                    rows.append(
                        {"code": str(code), "code_label": label, "case": case, "way": way,
                         **result}
                    )  # fmt: skip
                    print(json.dumps(rows[-1]), flush=True)
    doc = {
        "command": "PYTHONPATH=. python benchmarks/bench_alone_sweep.py "
        + " ".join(shlex.quote(a) for a in sys.argv[1:]),
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": f"{platform.node()}: {os.cpu_count()} cores, {platform.processor()}",
        "rows": rows,
    }
    (RESULTS / f"{args.name}.json").write_text(json.dumps(doc, indent=1) + "\n")
    (RESULTS / f"{args.name}.md").write_text(
        f"# A run alone against the run in a sweep\n\n`{doc['command']}` ({doc['date']})\n\n"
        + table(rows)
        + "\n"
    )
    print(table(rows))


def _label(code: Path) -> str:
    """The checkout's commit, short, with '+' when its work tree has changes."""
    head = subprocess.run(
        ["git", "-C", str(code), "rev-parse", "--short", "HEAD"], capture_output=True, text=True
    ).stdout.strip()
    dirty = subprocess.run(
        ["git", "-C", str(code), "status", "--porcelain", "--untracked-files=no"],
        capture_output=True, text=True,
    ).stdout.strip()  # fmt: skip
    return head + ("+" if dirty else "")


if __name__ == "__main__":
    main()
