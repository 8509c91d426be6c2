"""``sandpic sweep plan|run|status|consolidate``: plan a sweep file, run it on Dask, see what
is stored, rebuild its dataset."""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path
from typing import Any

from sandpic.api.plans import plan_sweep
from sandpic.cli.table import print_table
from sandpic.sweep.spec import palette_name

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
    plan = plan_sweep(args.sweep)
    keys = plan.keys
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
    print(plan.summary())
    return 0


#: Exit status of a sweep whose scheduler went away mid-sweep (what is stored is kept).
SCHEDULER_LOST = 3
#: Exit status of a sweep whose results folder's disk filled mid-sweep (likewise).
DISK_FULL = 4
#: Exit status of a sweep whose results URL went out of reach mid-sweep and stayed so (what
#: is stored is kept in the local copy, to be sent by the next run).
URL_LOST = 5


def run_sweep(args: argparse.Namespace) -> int:
    """Run the sweep's missing runs (:func:`sandpic.api.running.execute`); exit status 1
    if any failed, :data:`SCHEDULER_LOST` if the scheduler went away mid-sweep,
    :data:`DISK_FULL` if the disk filled, :data:`URL_LOST` if the results' URL went out of
    reach."""
    from sandpic.api.running import LineReporter, execute, outcome_line
    from sandpic.sweep.quiet import quiet_no_space
    from sandpic.sweep.runner import DiskFull, SchedulerLost, URLLost

    # the client's own log of a lost scheduler ("Failed to reconnect ...") would come
    # before the one line that says what is stored and how to go on, and so would h5py's
    # tracebacks of a write that found the disk full
    logging.getLogger("distributed.client").setLevel(logging.CRITICAL)
    quiet_no_space()
    try:
        store, outcome = execute(
            args.sweep,
            out=args.out,
            client=args.scheduler,
            workers=args.workers,
            retries=args.retries,
            timeout=args.timeout,
            memory_limit=args.memory_limit,
            report=None if args.quiet else LineReporter(),
        )
    except SchedulerLost as exc:
        print(f"sandpic: error: {exc}", file=sys.stderr)
        return SCHEDULER_LOST
    except DiskFull as exc:
        print(f"sandpic: error: {exc}", file=sys.stderr)
        return DISK_FULL
    except URLLost as exc:
        print(f"sandpic: error: {exc}", file=sys.stderr)
        return URL_LOST
    print(outcome_line(store, outcome), file=sys.stderr)
    return 1 if outcome.failed else 0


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
    """Rebuild the dataset from every run file and failure record; exit status
    :data:`DISK_FULL`, in one line, if there is no room for it."""
    from sandpic.files import no_space
    from sandpic.sweep.browse import open_results

    store = open_results(args.results)
    start = time.perf_counter()
    try:
        store.write_dataset(rebuild=True)
    except OSError as exc:
        if not no_space(exc):
            raise
        print(
            f"sandpic: error: {store.dataset_name}: the disk is full ({exc.strerror}): the "
            "dataset is not rebuilt, and the one before is kept whole; make room there and "
            "run the same command again",
            file=sys.stderr,
        )
        return DISK_FULL
    print(f"{store.dataset_name}: rebuilt in {time.perf_counter() - start:.1f} s", file=sys.stderr)
    return 0


def _value(v: Any) -> str:
    """An axis value in a table: JSON, or a palette of RGB lists by its short name."""
    return palette_name(v) or json.dumps(v)
