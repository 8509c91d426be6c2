"""Sweeps on a real Dask scheduler with two worker processes: store, resume, retry."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from distributed import Client

from sandpic.sweep.plan import plan_sweep
from sandpic.sweep.runner import _Submitter, run_plan
from sandpic.sweep.spec import load_sweep
from sandpic.sweep.store import Store


def mtimes(store: Store) -> dict[str, int]:
    return {p.name: p.stat().st_mtime_ns for p in store.runs.glob("*.h5")}


def test_sweep_runs_every_point_once_and_resumes(
    sweep_file: Path, scheduler: str, tmp_path: Path
) -> None:
    store = Store(tmp_path / "out")
    lines: list[str] = []
    outcome = run_plan(
        plan_sweep(load_sweep(sweep_file)),
        store,
        scheduler=scheduler,
        report=lambda line, final: lines.append(line),
    )
    assert (outcome.done, outcome.failed, outcome.skipped) == (4, 0, 0)
    assert any("4 done, 0 failed, 0 running, 0 remaining" in line for line in lines)
    ds = xr.open_dataset(store.dataset, engine="h5netcdf")
    assert (ds.status == "done").all()
    assert ds.image.sel({"physics.friction": 0.9, "seed": 2}).values.any()
    # friction changes the pile: the two frictions give different pictures
    assert not np.array_equal(ds.image.values[0, 0], ds.image.values[1, 0])
    before = mtimes(store)
    assert len(before) == 4

    again = run_plan(plan_sweep(load_sweep(sweep_file)), store, scheduler=scheduler)
    assert (again.done, again.skipped) == (0, 4)
    assert mtimes(store) == before  # nothing rewritten

    sweep_file.write_text(sweep_file.read_text().replace("[0.2, 0.9]", "[0.2, 0.9, 0.5]"))
    grown = run_plan(plan_sweep(load_sweep(sweep_file)), store, scheduler=scheduler)
    assert (grown.done, grown.skipped) == (2, 4)  # only the new value's points
    assert {k: v for k, v in mtimes(store).items() if k in before} == before
    ds = xr.open_dataset(store.dataset, engine="h5netcdf")
    assert ds["physics.friction"].values.tolist() == [0.2, 0.9, 0.5]
    assert (ds.status == "done").all()


def test_failed_runs_are_recorded_with_their_reason_and_retried(
    sweep_file: Path, scheduler: str, tmp_path: Path
) -> None:
    plan = plan_sweep(load_sweep(sweep_file))
    scene = sweep_file.parent / "tiny.toml"
    original = scene.read_text()
    scene.write_text(original.replace("width = 60", "width = 61"))  # inputs change after planning
    store = Store(tmp_path / "out")
    outcome = run_plan(plan, store, scheduler=scheduler, retries=0)
    assert (outcome.done, outcome.failed) == (0, 4)
    status = store.status()
    assert {s for s, _ in status.values()} == {"failed"}
    assert all("inputs changed since planning" in e for _, e in status.values())
    ds = xr.open_dataset(store.dataset, engine="h5netcdf")
    assert (ds.status == "failed").all() and "inputs changed" in str(ds.error.values[0, 0])

    scene.write_text(original)
    retried = run_plan(plan_sweep(load_sweep(sweep_file)), store, scheduler=scheduler)
    assert (retried.done, retried.failed) == (4, 0)
    assert not list(store.runs.glob("*.error.json"))
    assert {s for s, _ in store.status().values()} == {"done"}


def dataset_now(store: Store) -> dict[str, str] | None:
    """The status of every run in the dataset on disk now, by id; None if there is none."""
    if not store.dataset.exists():
        return None
    with xr.open_dataset(store.dataset, engine="h5netcdf") as ds:
        return dict(zip(ds.run_id.values.ravel(), ds.status.values.ravel(), strict=True))


def test_the_dataset_is_rebuilt_while_the_runs_go_on(
    sweep_file: Path, scheduler: str, tmp_path: Path
) -> None:
    """``refresh`` seconds after the start (here 0) the dataset is rebuilt as soon as a run
    has ended, before the sweep's end: at the second progress line it is on disk, every
    run done in it has a whole run file and the others are missing. With a refresh longer
    than the sweep, no progress line sees a dataset. Either way the end's has every run."""
    plan = plan_sweep(load_sweep(sweep_file))
    ids = {r.id for r in plan.runs}
    for refresh, name in ((0.0, "often"), (3600.0, "at-the-end")):
        store = Store(tmp_path / name)
        seen: list[tuple[dict[str, str] | None, set[str]]] = []

        def report(line: str, final: bool, store: Store = store, seen: list = seen) -> None:
            if line.startswith("runs [") and not final:  # a progress line, after a run ended
                whole = {i for i in ids if store.read_run(i) is not None}
                seen.append((dataset_now(store), whole))

        outcome = run_plan(plan, store, scheduler=scheduler, refresh=refresh, report=report)
        assert outcome.done == 4 and len(seen) == 4
        assert seen[0][0] is None  # the first progress line comes before any rebuild
        if refresh == 0.0:
            status, whole = seen[1]
            assert status is not None and set(status) == ids
            done = {i for i, s in status.items() if s == "done"}
            assert done and done <= whole
            assert {status[i] for i in ids - done} <= {"missing"}
        else:
            assert all(status is None for status, _ in seen)
        assert dataset_now(store) == dict.fromkeys(ids, "done")


def test_a_killed_writers_temporary_file_is_removed_by_the_next_attempt(
    sweep_file: Path, scheduler: str, tmp_path: Path
) -> None:
    """A run file's temporary name left by a writer that died before renaming it (a
    worker killed mid-write) is deleted once that run has been run again; what is left
    in ``runs/`` is the run files."""
    plan = plan_sweep(load_sweep(sweep_file))
    store = Store(tmp_path / "out")
    store.write_plan(plan)
    leftover = store.runs / f".{plan.runs[1].id}.h5.99999.12345.tmp"
    leftover.write_bytes(b"\x89HDF\r\n\x1a\n half a run")
    outcome = run_plan(plan, store, scheduler=scheduler)
    assert outcome.done == 4 and not leftover.exists()
    assert sorted(p.name for p in store.runs.iterdir()) == sorted(f"{r.id}.h5" for r in plan.runs)


def test_runs_are_handed_over_in_bounded_batches(
    sweep_file: Path, scheduler: str, tmp_path: Path
) -> None:
    # window 2: a batch of one whenever at most one is in flight, never more than two
    plan = plan_sweep(load_sweep(sweep_file))
    store = Store(tmp_path / "out")
    store.write_plan(plan)
    with Client(scheduler) as client:
        submit = _Submitter(
            client, store, list(plan.runs), window=2, retries=0, timeout=None, memory_mib=None
        )
        ended, most = [], 0
        for future, run, _ in submit:
            most = max(most, len(submit.in_flight) + 1)  # + the one that just ended
            assert future.status == "finished"
            ended.append(run.id)
            future.release()
    assert sorted(ended) == sorted(r.id for r in plan.runs) and most == 2
    assert all(store.read_run(r.id) is not None for r in plan.runs)
    outcome = run_plan(plan, Store(tmp_path / "again"), scheduler=scheduler, window=3)
    assert (outcome.done, outcome.failed) == (4, 0)


def test_run_files_are_written_without_a_lock_on_the_scheduler(
    sweep_file: Path, scheduler: str, tmp_path: Path
) -> None:
    """Each file has one writer, so writing it takes no ``distributed.Lock``: no round
    trip to the scheduler for each variable of each run file (xarray's default under a
    Dask client). The scheduler's lock requests are counted while the sweep runs."""

    def count_locks(dask_scheduler: Any) -> None:
        take = dask_scheduler.handlers["semaphore_acquire"]
        dask_scheduler.sandpic_locks = 0

        async def counted(**kwargs: Any) -> Any:
            dask_scheduler.sandpic_locks += 1
            return await take(**kwargs)

        counted.original = take  # type: ignore[attr-defined]
        dask_scheduler.handlers["semaphore_acquire"] = counted

    def locks_taken(dask_scheduler: Any) -> int:
        counted = dask_scheduler.handlers["semaphore_acquire"]
        dask_scheduler.handlers["semaphore_acquire"] = counted.original
        return int(dask_scheduler.sandpic_locks)

    with Client(scheduler) as client:
        client.run_on_scheduler(count_locks)
        try:
            plan = plan_sweep(load_sweep(sweep_file))
            outcome = run_plan(plan, Store(tmp_path / "o"), scheduler=scheduler)
        finally:
            taken = client.run_on_scheduler(locks_taken)
    assert outcome.done == 4
    assert taken == 0
