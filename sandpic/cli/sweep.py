"""``sandpic sweep plan|run|status|consolidate``: plan a sweep file, run it on Dask, see what
is stored, rebuild its dataset."""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sandpic.cli.table import print_table
from sandpic.scene import SceneError
from sandpic.sweep.plan import plan_sweep
from sandpic.sweep.spec import load_sweep, palette_name
from sandpic.sweep.store import Store, disk_bytes, size_text

if TYPE_CHECKING:
    from sandpic.sweep.plan import Plan

#: Runs ``sweep plan`` lists without ``--all``.
SHOWN = 40


def add_parser(subparsers: Any) -> None:
    """Register the ``sweep`` subcommand and its own subcommands."""
    p = subparsers.add_parser("sweep", help="plan, run and inspect parameter sweeps")
    sub = p.add_subparsers(dest="sweep_command", required=True)
    plan = sub.add_parser("plan", help="list a sweep's runs and their estimated cost; run nothing")
    plan.add_argument("sweep", type=Path, help="sweep file (TOML)")
    plan.add_argument(
        "--all", action="store_true", help=f"list every run (default: {SHOWN} at most)"
    )
    plan.set_defaults(run=run_plan)
    run = sub.add_parser("run", help="run what is missing of a sweep on Dask")
    run.add_argument("sweep", type=Path, help="sweep file (TOML)")
    run.add_argument(
        "--out",
        help="results folder, or an fsspec URL (s3://bucket/prefix...) "
        "(default: results/<sweep name>)",
    )
    run.add_argument("--workers", type=int, help="worker processes of the embedded cluster")
    run.add_argument("--scheduler", help="address of a running Dask scheduler to use instead")
    run.add_argument(
        "--retries", type=int, default=1, help="times a run that raised is tried again (default 1)"
    )
    run.add_argument("--timeout", type=float, help="seconds a run may take; then it is stopped")
    run.add_argument("--memory-limit", type=float, metavar="MIB", help="memory a run may take, MiB")
    run.add_argument("-q", "--quiet", action="store_true", help="no progress output")
    run.set_defaults(run=run_sweep)
    status = sub.add_parser(
        "status", help="what a results folder holds: done, failed, corrupt, missing"
    )
    status.add_argument("results", help="results folder (or URL) of a sweep")
    status.set_defaults(run=run_status)
    consolidate = sub.add_parser(
        "consolidate", help="rebuild a results folder's sweep.h5 from every run file"
    )
    consolidate.add_argument("results", help="results folder (or URL) of a sweep")
    consolidate.set_defaults(run=run_consolidate)


def run_plan(args: argparse.Namespace) -> int:
    """Print the runs of a sweep with their ids and estimated cost (the first and last
    :data:`SHOWN` halves of a larger sweep, unless ``--all``)."""
    plan = plan_sweep(load_sweep(args.sweep))
    keys = [k for axis in plan.sweep.axes for k in axis.keys]
    runs = list(plan.runs)
    hidden = 0 if args.all or len(runs) <= SHOWN else len(runs) - SHOWN
    if hidden:
        runs = runs[: SHOWN // 2] + runs[-SHOWN // 2 :]
    rows = [
        [r.id, *(_value(r.values[k]) for k in keys), f"{r.grains:,}", f"{r.estimate:.1f}"]
        for r in runs
    ]
    if hidden:
        rows.insert(
            SHOWN // 2, [f"... {hidden:,} more runs (--all lists them)"] + [""] * (len(keys) + 2)
        )
    print_table(["id", *keys, "grains", "est. s"], rows)
    cores = os.cpu_count() or 1
    files, dataset = disk_bytes(plan.runs, plan.sweep.keep)
    print(
        f"{len(plan.runs)} runs; estimated {plan.estimate:,.0f} CPU-seconds "
        f"(~{plan.estimate / cores / 60:.1f} min on {cores} workers); disk up to "
        f"{size_text(files + dataset)} (keep = {json.dumps(plan.sweep.keep)}: run files "
        f"{size_text(files)}, sweep.h5 {size_text(dataset)})"
    )
    return 0


#: Exit status of a sweep whose scheduler went away mid-sweep (what is stored is kept).
SCHEDULER_LOST = 3
#: Exit status of a sweep whose results folder's disk filled mid-sweep (likewise).
DISK_FULL = 4
#: Exit status of a sweep whose results URL went out of reach mid-sweep and stayed so (what
#: is stored is kept in the local copy, to be sent by the next run).
URL_LOST = 5


def run_sweep(args: argparse.Namespace) -> int:
    """Run the sweep's missing runs; exit status 1 if any failed, :data:`SCHEDULER_LOST`
    if the scheduler went away mid-sweep, :data:`DISK_FULL` if the disk filled,
    :data:`URL_LOST` if the results' URL went out of reach."""
    from sandpic.sweep.quiet import quiet_no_space
    from sandpic.sweep.runner import DiskFull, SchedulerLost, URLLost
    from sandpic.sweep.runner import run_plan as execute_plan

    plan = plan_sweep(load_sweep(args.sweep))  # every check before anything is written
    if args.workers is not None and args.workers < 1:
        raise SceneError(f"--workers: must be >= 1, got {args.workers}")
    if args.workers is not None and args.scheduler is not None:
        raise SceneError(
            "--workers: the embedded cluster's size; a --scheduler has its own workers"
        )
    for flag, value in (("--timeout", args.timeout), ("--memory-limit", args.memory_limit)):
        if value is not None and not value > 0:
            raise SceneError(f"{flag}: must be > 0, got {value:g}")
    if args.retries < 0:
        raise SceneError(f"--retries: must be >= 0, got {args.retries}")
    store = _results_out(args.out if args.out is not None else f"results/{plan.sweep.name}")
    _check_plan_matches(store, plan)
    # the client's own log of a lost scheduler ("Failed to reconnect ...") would come
    # before the one line that says what is stored and how to go on, and so would h5py's
    # tracebacks of a write that found the disk full
    logging.getLogger("distributed.client").setLevel(logging.CRITICAL)
    quiet_no_space()
    try:
        outcome = execute_plan(
            plan,
            store,
            workers=args.workers,
            scheduler=args.scheduler,
            retries=args.retries,
            timeout=args.timeout,
            memory_mib=args.memory_limit,
            report=None if args.quiet else _Reporter(),
        )
    except SchedulerLost as exc:
        print(f"sandpic: error: {args.sweep}: {exc}", file=sys.stderr)
        return SCHEDULER_LOST
    except DiskFull as exc:
        print(f"sandpic: error: {args.sweep}: {exc}", file=sys.stderr)
        return DISK_FULL
    except URLLost as exc:
        print(f"sandpic: error: {args.sweep}: {exc}", file=sys.stderr)
        return URL_LOST
    print(
        f"{store.name}: {outcome.skipped + outcome.done} of {outcome.planned} runs stored, "
        f"{outcome.failed} failed; dataset {store.dataset_name}",
        file=sys.stderr,
    )
    return 1 if outcome.failed else 0


def _results_out(where: str) -> Store:
    """The store ``--out`` names: a folder this process can write, or the local copy of
    the results folder at an fsspec URL (:mod:`sandpic.sweep.remote`), what it holds that
    the URL lacks sent first."""
    from sandpic.sweep.remote import is_url, open_store

    if is_url(where):
        store: Store = open_store(where, sweep=True)
        return store
    out = Path(where)
    if out.exists() and not out.is_dir():
        raise SceneError(f"{out}: --out: is not a folder")
    made = next(p for p in (out, *out.absolute().parents) if p.exists())  # what exists of it
    if not made.is_dir() or not os.access(made, os.W_OK):
        problem = "is not a folder" if not made.is_dir() else "is not writable"
        raise SceneError(f"{out}: --out: cannot write output: {made} {problem}")
    return Store(out)


def run_status(args: argparse.Namespace) -> int:
    """Print what a results folder holds."""
    from sandpic.sweep.browse import open_results

    store = open_results(args.results)
    doc = store.read_plan()
    status = store.status()
    states = ("done", "failed", "corrupt", "missing")
    counts = {s: sum(1 for v, _ in status.values() if v == s) for s in states}
    keys = [k for axis in doc["axes"] for k in axis["keys"]]
    rows = [
        [r["id"], *(_value(r["values"].get(k)) for k in keys), *status[r["id"]]]
        for r in doc["runs"]
    ]
    print_table(["id", *keys, "status", "error"], rows)
    print(
        f"{doc['sweep']}: {len(status)} runs: {counts['done']} done, {counts['failed']} failed, "
        f"{counts['corrupt']} corrupt, {counts['missing']} missing"
    )
    delivery = store.read_delivery()
    if delivery is not None:
        from sandpic.sweep.runner import delivery_text

        how = delivery_text(delivery["written_by_workers"], delivery["shipped_back"])
        print(f"last sweep run ({delivery.get('time', '?')}): run files {how[2:] or 'none'}")
    return 0


def run_consolidate(args: argparse.Namespace) -> int:
    """Rebuild the dataset from every run file and failure record."""
    from sandpic.sweep.browse import open_results

    store = open_results(args.results)
    start = time.perf_counter()
    store.write_dataset(rebuild=True)
    print(f"{store.dataset_name}: rebuilt in {time.perf_counter() - start:.1f} s", file=sys.stderr)
    return 0


def _value(v: Any) -> str:
    """An axis value in a table: JSON, or a palette of RGB lists by its short name."""
    return palette_name(v) or json.dumps(v)


def _check_plan_matches(store: Store, plan: Plan) -> None:
    """A results folder belongs to one sweep file: refuse to mix another one's runs in."""
    if not store.plan_file.exists():
        return
    recorded = store.read_plan()["sweep"]
    if store.mirror is not None:  # results at a URL: the same sweep file, wherever it is now
        same = Path(recorded).name == plan.sweep.path.name
    else:
        same = Path(recorded).resolve() == plan.sweep.path.resolve()
    if not same:
        raise SceneError(f"{store.name}: --out: holds the results of another sweep ({recorded})")


class _Reporter:
    """Progress lines to standard error: redrawn on a terminal, every few seconds otherwise."""

    def __init__(self) -> None:
        self.tty = sys.stderr.isatty()
        self.last = 0.0

    def __call__(self, line: str, final: bool) -> None:
        now = time.monotonic()
        if self.tty:
            sys.stderr.write("\r" + line + ("\n" if final else ""))
        elif final or now - self.last >= 5.0:
            sys.stderr.write(line + "\n")
        else:
            return
        self.last = now
        sys.stderr.flush()
