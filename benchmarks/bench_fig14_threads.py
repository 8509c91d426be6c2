"""fig14 at full size rendered alone, by model and by the numba engine's threads: each run
is ``sandpic render`` in a process of its own with ``NUMBA_NUM_THREADS`` set, one after the
other, nothing else running; measured from outside the process: wall time, CPU (user) and
system time, and peak memory (the child's own rusage, ``os.wait4``), and the deposit's own seconds
as ``render`` prints them. Writes ``benchmarks/results/<name>.json`` and ``.md``::

    PYTHONPATH=. python benchmarks/bench_fig14_threads.py [--models three_layer full]
        [--threads 1 2] [--name fig14_threads] [--pictures DIR]

``--pictures DIR`` keeps each model's picture of its first thread count there, as
``fig14-<model>.png`` (its keys joined with ``-``).

A model may carry scene keys after it, ``--models "three_layer physics.sleep=true"``.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

RESULTS = Path(__file__).parent / "results"
SCENE = Path(__file__).parents[1] / "sweeps" / "scenes" / "fig14-mountains.toml"
SANDPIC = Path(sys.executable).parent / "sandpic"


def one(model: str, threads: int, picture: Path | None = None) -> dict[str, Any]:
    """One render of fig14 under ``model`` (its name, then any ``KEY=VALUE`` to set) with
    ``threads`` numba threads; its picture copied to ``picture`` if given."""
    env = {**os.environ, "NUMBA_NUM_THREADS": str(threads)}
    name, *sets = model.split()
    with tempfile.TemporaryDirectory() as tmp:
        command = [str(SANDPIC), "render", str(SCENE), "-o", f"{tmp}/fig14.png", "--model", name]
        command += [arg for key in sets for arg in ("--set", key)]
        start = time.perf_counter()
        child = subprocess.Popen(
            command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
        )
        assert child.stderr is not None
        out = child.stderr.read().decode()  # its progress, then its line of the deposit
        _, status, usage = os.wait4(child.pid, 0)  # this child's own resources
        wall = time.perf_counter() - start
        child.returncode = os.waitstatus_to_exitcode(status)
        if picture is not None and child.returncode == 0:
            shutil.copyfile(f"{tmp}/fig14.png", picture)
    assert child.returncode == 0, out
    deposit = re.search(r"([\d.]+) s deposit", out)
    return {
        "model": model,
        "threads": threads,
        "wall_s": wall,
        "user_s": usage.ru_utime,
        "sys_s": usage.ru_stime,
        "peak_mib": usage.ru_maxrss / 1024,
        "deposit_s": float(deposit.group(1)) if deposit else None,
    }


def _seconds(value: float | None) -> str:
    return "-" if value is None else f"{value:.1f}"


def table(doc: dict[str, Any]) -> str:
    lines = [
        "# fig14 at full size (350,000 grains), numba engine, alone",
        "",
        f"`{doc['command']}`",
        "",
        "| model | threads | deposit s | wall s | CPU (user) s | system s | peak MiB |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in doc["runs"]:
        lines.append(
            f"| {r['model']} | {r['threads']} | {_seconds(r['deposit_s'])} | {r['wall_s']:.1f} | "
            f"{r['user_s']:.1f} | {r['sys_s']:.1f} | {r['peak_mib']:.0f} |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", nargs="+", default=["three_layer", "full"])
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--name", default="fig14_threads")
    parser.add_argument("--pictures", type=Path, help="folder to keep each model's picture in")
    args = parser.parse_args()
    runs = []
    for model in args.models:
        slug = "-".join(model.replace("physics.", "").replace("=", "-").split())
        for k, threads in enumerate(args.threads):
            keep = args.pictures / f"fig14-{slug}.png" if args.pictures and k == 0 else None
            runs.append(one(model, threads, keep))
            print(json.dumps(runs[-1]), flush=True)
    command = "PYTHONPATH=. python " + shlex.join(
        ["benchmarks/bench_fig14_threads.py", *sys.argv[1:]]
    )
    doc = {"command": command, "runs": runs}
    (RESULTS / f"{args.name}.json").write_text(json.dumps(doc, indent=1) + "\n")
    (RESULTS / f"{args.name}.md").write_text(table(doc))
    print(table(doc))


if __name__ == "__main__":
    main()
