"""Sweeps on a real Dask scheduler with two worker processes: store, resume, retry."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from sandpic.sweep.plan import plan_sweep
from sandpic.sweep.runner import run_plan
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
