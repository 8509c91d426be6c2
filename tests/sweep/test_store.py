"""The results folder: run files, failures, the consolidated dataset (no cluster here)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import h5py
import numpy as np
import pytest
import xarray as xr

from sandpic.pipeline import run_scene
from sandpic.scene import SceneError
from sandpic.sweep.plan import plan_sweep
from sandpic.sweep.spec import load_sweep
from sandpic.sweep.store import Store
from sandpic.sweep.task import compute


@pytest.fixture
def stored(sweep_file: Path, tmp_path: Path) -> tuple[Store, list]:
    """A store with the plan of the 2 x 2 sweep and its first and last runs done."""
    plan = plan_sweep(load_sweep(sweep_file))
    store = Store(tmp_path / "out")
    store.write_plan(plan)
    for run in (plan.runs[0], plan.runs[3]):
        store.write_run(compute(str(run.scene.source), run.values, run.id))
    return store, list(plan.runs)


def test_run_file_holds_picture_grains_profiles_metrics_provenance(stored: tuple) -> None:
    store, runs = stored
    run = runs[0]
    ds = xr.open_dataset(store.run_path(run.id), engine="h5netcdf")
    expected = run_scene(run.scene)
    assert np.array_equal(ds.image.values, expected.picture)
    assert np.array_equal(ds.grain_x.values, expected.deposit.x)
    assert np.array_equal(ds.grain_colour.values, expected.grains.colour)
    assert np.array_equal(ds.grain_layer.values, expected.deposit.layer)
    assert np.array_equal(ds.surface.values, expected.deposit.surface)
    assert int(ds.grains) == 1200 and float(ds.wall_time) > 0 and float(ds.peak_memory_mib) > 10
    assert ds.attrs["run_id"] == run.id and int(ds.attrs["seed"]) == 1
    for key in (
        "params",
        "sandpic_version",
        "git_commit",
        "libraries",
        "host",
        "start_time",
        "end_time",
    ):
        assert ds.attrs[key], key
    assert '"pymunk"' in ds.attrs["libraries"] and '"friction": 0.2' in ds.attrs["params"]
    with h5py.File(store.run_path(run.id), "r") as f:  # plain HDF5 too
        assert f["image"].shape == (40, 60, 3)
    assert not list(store.runs.glob(".*tmp"))  # no temporary file left


def test_dataset_lays_runs_on_the_axes_and_fills_missing_points(stored: tuple) -> None:
    store, runs = stored
    store.write_failure(runs[1].id, "RuntimeError: boom")
    ds = xr.open_dataset(store.write_dataset(), engine="h5netcdf")
    assert ds.image.dims == ("physics.friction", "seed", "y", "x", "rgb")
    assert ds.status.values.tolist() == [["done", "failed"], ["missing", "done"]]
    assert ds.error.sel({"physics.friction": 0.2, "seed": 2}).item() == "RuntimeError: boom"
    last = xr.open_dataset(store.run_path(runs[3].id), engine="h5netcdf")
    picked = ds.image.sel({"physics.friction": 0.9, "seed": 2})
    assert np.array_equal(picked.values, last.image.values)
    assert not ds.image.sel({"physics.friction": 0.9, "seed": 1}).values.any()  # filled black
    assert np.isnan(ds.wall_time.sel({"physics.friction": 0.9, "seed": 1}).item())
    assert ds.run_id.values.tolist() == [[r.id for r in runs[:2]], [r.id for r in runs[2:]]]


def test_rebuilding_from_the_run_files_gives_the_same_dataset(stored: tuple) -> None:
    store, _ = stored
    first = xr.open_dataset(store.write_dataset(), engine="h5netcdf").load()
    store.dataset.unlink()
    again = xr.open_dataset(store.write_dataset(), engine="h5netcdf").load()
    assert first.identical(again)


def test_a_truncated_run_file_counts_as_missing(stored: tuple) -> None:
    store, runs = stored
    path = store.run_path(runs[0].id)
    path.write_bytes(path.read_bytes()[:5000])
    assert store.read_run(runs[0].id) is None
    assert store.status()[runs[0].id][0] == "corrupt"
    assert store.status()[runs[3].id] == ("done", "")


def test_run_ids_cannot_name_paths_outside_the_folder(tmp_path: Path) -> None:
    store = Store(tmp_path)
    for bad in ("../../etc/passwd", "ABCDEF0123456789", "0123"):
        with pytest.raises(SceneError, match="not a run id"):
            store.run_path(bad)


def test_a_plan_naming_paths_is_refused(stored: tuple) -> None:
    store, _ = stored
    doc = json.loads(store.plan_file.read_text())
    doc["runs"][0]["id"] = "../../outside"
    store.plan_file.write_text(json.dumps(doc))
    with pytest.raises(SceneError, match=re.escape("not a run id: '../../outside'")):
        store.read_plan()
    with pytest.raises(SceneError, match="not a run id"):
        store.status()
