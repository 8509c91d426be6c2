"""The results folder: run files, failures, the consolidated dataset (no cluster here)."""

from __future__ import annotations

import dataclasses
import json
import os
import re
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pytest
import xarray as xr

from sandpic.pipeline import run_scene
from sandpic.scene import SceneError
from sandpic.sweep.browse import records
from sandpic.sweep.plan import plan_sweep
from sandpic.sweep.spec import load_sweep
from sandpic.sweep.store import Store, disk_bytes
from sandpic.sweep.task import compute
from tests.sweep.conftest import TINY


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


def test_a_whole_run_file_of_another_run_counts_as_corrupt(stored: tuple) -> None:
    """A valid run file whose ``run_id`` is another run's (copied, or renamed by hand) is
    not taken for the run its name says: not read, ``corrupt`` in the status, the run
    table and the dataset (a black picture and NaN metrics there, not the other run's)."""
    store, runs = stored
    shutil.copy(store.run_path(runs[0].id), store.run_path(runs[1].id))
    assert store.read_run(runs[1].id) is None
    assert store.status()[runs[1].id] == (
        "corrupt",
        f"unreadable run file {store.run_path(runs[1].id)}",
    )
    assert store.status()[runs[0].id] == ("done", "")
    record = {r["id"]: r for r in records(store)}[runs[1].id]
    assert record["status"] == "corrupt" and record["wall_time"] is None
    ds = store.build_dataset()
    at = {"physics.friction": 0.2, "seed": 2}
    assert ds.status.sel(at).item() == "corrupt"
    assert not ds.image.sel(at).values.any() and np.isnan(ds.wall_time.sel(at).item())


def test_malformed_failure_records_are_left_out(stored: tuple) -> None:
    """Failure records that are not JSON, lack the error, are not an object, or name
    another run than their file does are left out (those runs count as missing and are
    run again); a good one beside them is read, and nothing raises."""
    store, runs = stored
    store.write_failure(runs[2].id, "RuntimeError: boom")
    good = store.error_path(runs[2].id).read_text()
    bad = {
        "not json": "{id: ",
        "no error": json.dumps({"id": runs[1].id}),
        "a list": json.dumps([runs[1].id, "boom"]),
        "another run's": json.dumps({"id": runs[2].id, "error": "RuntimeError: elsewhere"}),
    }
    for text in bad.values():
        store.error_path(runs[1].id).write_text(text)
        assert store.failures() == {runs[2].id: "RuntimeError: boom"}, text
        status = store.status()
        assert status[runs[1].id] == ("missing", "") and status[runs[2].id][0] == "failed"
        assert store.build_dataset().status.values.tolist() == [
            ["done", "missing"],
            ["failed", "done"],
        ]
    assert store.error_path(runs[2].id).read_text() == good


def changed(change: Callable[[dict[str, Any]], object]) -> Callable[[dict[str, Any]], bytes]:
    """A spoiler of plan.json: the plan as written, with ``change`` made to it."""

    def spoil(doc: dict[str, Any]) -> bytes:
        change(doc)
        return json.dumps(doc).encode()

    return spoil


@pytest.mark.parametrize(
    ("spoil", "problem"),
    [
        (lambda doc: b"\xff\xfe\x00", "unreadable: 'utf-8' codec can't decode"),
        (lambda doc: json.dumps(doc).encode()[:50], "unreadable: Unterminated string"),
        (lambda doc: b"[1, 2]", "not a sweep plan: must be an object, got list"),
        (changed(lambda doc: doc.pop("sweep")), "not a sweep plan: sweep: must be a string"),
        (
            changed(lambda doc: doc["axes"][1].pop("zipped")),
            "not a sweep plan: axes[1].zipped: must be true or false",
        ),
        (
            changed(lambda doc: doc["runs"][0].update(values=[1])),
            "not a sweep plan: runs[0].values: must be an object",
        ),
        (
            changed(lambda doc: doc["runs"][3].update(index=[1, 2])),  # two values an axis
            "not a sweep plan: runs[3].index: must be a place on the axes, got [1, 2]",
        ),
        (None, "unreadable: [Errno 21] Is a directory"),
    ],
    ids=["not-utf8", "truncated", "list", "no-sweep", "axis", "values", "index", "folder"],
)
def test_an_unreadable_plan_is_one_line(
    stored: tuple, spoil: Callable[[dict[str, Any]], bytes] | None, problem: str
) -> None:
    """Every way a plan.json can be unreadable, from bytes that are not text to a plan
    whose run sits off its axes, raises one ``SceneError`` line naming the file and the
    problem, from every reader (status, the run table, the dataset)."""
    store, _ = stored
    doc = json.loads(store.plan_file.read_text())
    store.plan_file.unlink()
    if spoil is None:
        store.plan_file.mkdir()
    else:
        store.plan_file.write_bytes(spoil(doc))
    for read in (store.read_plan, store.status, lambda: records(store), store.build_dataset):
        with pytest.raises(SceneError) as caught:
            read()
        message = str(caught.value)
        assert message.startswith(f"{store.plan_file}: ") and problem in message, message
        assert "\n" not in message


def test_pictures_of_different_sizes_are_padded_to_the_largest(tmp_path: Path) -> None:
    """A sweep over the window's size: the dataset's pictures are the largest run's
    height and width, each run's picture at the top left and black past it, and its
    surface NaN past its own columns."""
    (tmp_path / "tiny.toml").write_text(TINY)
    (tmp_path / "s.toml").write_text(
        'scene = "tiny.toml"\n[zip.size]\n"window.width" = [60, 80]\n"window.height" = [40, 56]\n'
    )
    plan = plan_sweep(load_sweep(tmp_path / "s.toml"))
    store = Store(tmp_path / "out")
    store.write_plan(plan)
    for run in plan.runs:
        store.write_run(compute(str(run.scene.source), run.values, run.id))
    ds = xr.open_dataset(store.write_dataset(), engine="h5netcdf").load()
    assert ds.image.shape == (2, 56, 80, 3) and ds.surface.shape == (2, 80)
    small, large = (xr.open_dataset(store.run_path(r.id), engine="h5netcdf") for r in plan.runs)
    assert small.image.shape == (40, 60, 3) and small.image.values.any()
    picture = ds.image.values[0]
    assert np.array_equal(picture[:40, :60], small.image.values)
    assert not picture[40:].any() and not picture[:, 60:].any()
    assert np.array_equal(ds.image.values[1], large.image.values)
    assert np.array_equal(ds.surface.values[0, :60], small.surface.values)
    assert np.isnan(ds.surface.values[0, 60:]).all()
    assert np.array_equal(ds.surface.values[1], large.surface.values)


def test_leftovers_of_the_given_runs_only_are_removed(stored: tuple) -> None:
    store, runs = stored
    mine, other = runs[1].id, runs[2].id
    names = [f".{mine}.h5.1.2.tmp", f".{mine}.h5.3.4.tmp", f".{other}.h5.1.2.tmp"]
    for name in names:
        (store.runs / name).write_bytes(b"half")
    assert store.remove_leftovers([mine]) == 2
    assert sorted(p.name for p in store.runs.glob(".*.tmp")) == [names[2]]


def test_adding_runs_reads_only_the_new_ones_and_equals_a_rebuild(stored: tuple) -> None:
    """The dataset brought up to date runs by runs (a new run, a failure, a deleted run
    file, a corrupt one) takes the runs it already holds from itself, reads only the
    files that changed, and is the dataset a rebuild from every run file gives."""
    store, runs = stored
    ids = [r.id for r in runs]
    store.write_dataset()
    assert store.table(ids).fresh == {}  # nothing changed: nothing read
    run = runs[1]
    store.write_run(compute(str(run.scene.source), run.values, run.id))
    store.write_failure(runs[2].id, "RuntimeError: boom")
    assert sorted(store.table(ids).fresh) == [1]  # the new run only
    store.write_dataset()
    assert store.table(ids).fresh == {}
    for change in (
        lambda: None,
        lambda: store.run_path(runs[3].id).unlink(),  # done, then gone: missing
        lambda: store.run_path(runs[1].id).write_bytes(b"not hdf5"),  # corrupt
    ):
        change()
        added = xr.open_dataset(store.write_dataset(), engine="h5netcdf").load()
        rebuilt = xr.open_dataset(store.write_dataset(rebuild=True), engine="h5netcdf").load()
        assert added.identical(rebuilt)
    assert added.status.values.tolist() == [["done", "corrupt"], ["failed", "missing"]]
    assert np.array_equal(added.image.values[0, 0], store_image(store, runs[0].id))


def store_image(store: Store, run_id: str) -> np.ndarray:
    with xr.open_dataset(store.run_path(run_id), engine="h5netcdf") as ds:
        return ds.image.values


def test_a_larger_picture_added_later_repads_the_others(tmp_path: Path) -> None:
    """A sweep over the window's size whose larger run ends last: the dataset grows to
    it, the pictures it held re-padded from itself, equal to a rebuild."""
    (tmp_path / "tiny.toml").write_text(TINY)
    (tmp_path / "s.toml").write_text(
        'scene = "tiny.toml"\n[zip.size]\n"window.width" = [60, 80]\n"window.height" = [40, 56]\n'
    )
    plan = plan_sweep(load_sweep(tmp_path / "s.toml"))
    store = Store(tmp_path / "out")
    store.write_plan(plan)
    small, large = plan.runs
    store.write_run(compute(str(small.scene.source), small.values, small.id))
    assert xr.open_dataset(store.write_dataset(), engine="h5netcdf").image.shape == (2, 40, 60, 3)
    store.write_run(compute(str(large.scene.source), large.values, large.id))
    added = xr.open_dataset(store.write_dataset(), engine="h5netcdf").load()
    assert sorted(store.table([small.id, large.id]).fresh) == []
    rebuilt = xr.open_dataset(store.write_dataset(rebuild=True), engine="h5netcdf").load()
    assert added.image.shape == (2, 56, 80, 3) and added.identical(rebuilt)


def test_the_dataset_opens_lazily_one_chunk_a_run(stored: tuple) -> None:
    store, runs = stored
    store.write_dataset()
    with store.open_dataset() as ds:
        assert ds.image.data.chunksize == (1, 1, 40, 60, 3)
        one = ds.image.sel({"physics.friction": 0.9, "seed": 2}).data
        assert one.npartitions == 1  # one chunk to read
        assert np.array_equal(one.compute(), store_image(store, runs[3].id))
    with h5py.File(store.dataset, "r") as f:  # the missing runs' chunks are not even stored
        assert f["image"].id.get_num_chunks() == 2


@pytest.mark.parametrize(
    ("keep", "kept"),
    [
        ("image", {"image"}),
        ("surface", {"image", "surface"}),
        ("grains", {"image", "surface", "grain_x"}),
    ],
)
def test_a_sweep_keeps_what_it_asks_of_each_run(
    sweep_file: Path, tmp_path: Path, keep: str, kept: set[str]
) -> None:
    sweep_file.write_text(f'keep = "{keep}"\n' + sweep_file.read_text())
    plan = plan_sweep(load_sweep(sweep_file))
    assert plan.sweep.keep == keep
    store = Store(tmp_path / "out")
    store.write_plan(plan)
    run = plan.runs[0]
    store.write_run(compute(str(run.scene.source), run.values, run.id, keep=keep))
    with xr.open_dataset(store.run_path(run.id), engine="h5netcdf") as ds:
        names = set(ds.data_vars)
        assert {"image", "surface", "grain_x"} & names == kept and ds.attrs["keep"] == keep
        assert "wall_time" in names and ("release_index" in names) == (keep == "grains")
    ds = xr.open_dataset(store.write_dataset(), engine="h5netcdf")
    assert ds.status.values.tolist()[0][0] == "done"
    assert ds.surface.shape[-1] == (0 if keep == "image" else 60)
    files = {k: disk_bytes(plan.runs, k)[0] for k in ("image", "surface", "grains")}
    assert files["image"] < files["surface"] < files["grains"]
    assert store.run_path(run.id).stat().st_size <= files[keep] / len(plan.runs)


def test_a_writers_report_stands_for_its_file_while_it_is_that_file(stored: tuple) -> None:
    """The report a worker returns of the run file it wrote is taken instead of reading
    the file back, as long as the file is the one it wrote (inode, size, mtime)."""
    store, runs = stored
    run = runs[1]
    ds = compute(str(run.scene.source), run.values, run.id)
    report = store.report(ds, store.write_run(ds))
    assert report.image is not None and np.array_equal(report.image, ds.image.values)
    marked = dataclasses.replace(
        report,
        summary=dataclasses.replace(
            report.summary, metrics={**report.summary.metrics, "wall_time": -1.0}
        ),
    )
    at = {"physics.friction": 0.2, "seed": 2}
    taken = xr.open_dataset(store.write_dataset(known={run.id: marked}), engine="h5netcdf")
    assert taken.wall_time.sel(at).item() == -1.0  # the report, not the file
    os.utime(store.run_path(run.id), ns=(1, 1))  # another file now, as far as anyone knows
    read = xr.open_dataset(store.write_dataset(known={run.id: marked}), engine="h5netcdf").load()
    assert read.wall_time.sel(at).item() == float(ds.wall_time)
    rebuilt = xr.open_dataset(store.write_dataset(rebuild=True), engine="h5netcdf").load()
    assert read.identical(rebuilt)
