"""``sandpic.open_results`` and the ``ds.sandpic`` accessor against the command line on the
same stored results (three runs done, one failed): the same records, pictures, reports
and catalogs, and the same one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from PIL import Image

import sandpic
from sandpic.sweep.store import Store
from tests.helpers import sandpic as command


def test_open_results_is_lazy_and_is_the_stored_dataset(results: Store, tmp_path: Path) -> None:
    ds = sandpic.open_results(results.root)
    assert ds.image.chunks is not None  # dask arrays: nothing read yet
    with xr.open_dataset(results.dataset, engine="h5netcdf") as stored:
        xr.testing.assert_identical(ds.load(), stored.load())
    by_file = sandpic.open_results(results.dataset)  # its sweep.h5 names it too
    by_url = sandpic.open_results(f"file://{results.root}")  # a URL: its local copy
    np.testing.assert_array_equal(by_url.image.values, ds.image.values)
    np.testing.assert_array_equal(by_file.run_id.values, ds.run_id.values)


def test_runs_are_the_browse_records(results: Store, tmp_path: Path) -> None:
    ds = sandpic.open_results(results.root)
    listed = command("browse", results.root, "--json", "--sort", "seed", cwd=tmp_path)
    assert listed.returncode == 0, listed.stderr
    records = json.loads(listed.stdout)
    frame = ds.sandpic.runs(sort="seed")
    assert list(frame.index) == [r["id"] for r in records]
    assert list(frame.status) == [r["status"] for r in records]
    assert list(frame["physics.friction"]) == [r["physics.friction"] for r in records]
    done = [r for r in records if r["status"] == "done"]
    assert frame.loc[done[0]["id"], "steps"] == done[0]["steps"]

    kept = ds.sandpic.runs(where={"physics.friction": 0.9, "seed": slice(2, None)})
    where = ["--where", "physics.friction=0.9", "--where", "seed=2.."]
    listed = command("browse", results.root, "--json", *where, cwd=tmp_path)
    assert list(kept.index) == [r["id"] for r in json.loads(listed.stdout)]
    selected = ds.sel(seed=1).sandpic.runs()  # the runs of a selection
    assert len(selected) == 2 and set(selected.seed) == {1}


def test_bad_where_raises_the_command_lines_line(results: Store, tmp_path: Path) -> None:
    ds = sandpic.open_results(results.root)
    for where, flag in (({"physics.friction": 0.5}, "physics.friction=0.5"),
                        ({"Seed": 1}, "Seed=1")):  # fmt: skip
        with pytest.raises(sandpic.SceneError) as raised:
            ds.sandpic.runs(where=where)
        done = command("browse", results.root, "--where", flag, cwd=tmp_path)
        assert done.returncode == 2 and done.stderr == f"sandpic: error: {raised.value}\n"


def test_a_picture_is_its_run_files_picture(results: Store) -> None:
    ds = sandpic.open_results(results.root)
    run_id = str(ds.run_id.sel({"physics.friction": 0.9, "seed": 1}).values)
    with xr.open_dataset(results.run_path(run_id), engine="h5netcdf") as run:
        expected = run.image.values
    for ref in (run_id, run_id[:6], {"physics.friction": 0.9, "seed": 1}):
        picture = ds.sandpic.picture(ref)
        assert isinstance(picture, Image.Image) and picture.mode == "RGB"
        np.testing.assert_array_equal(np.asarray(picture), expected)
    one = ds.sel({"physics.friction": 0.9, "seed": 1})
    np.testing.assert_array_equal(np.asarray(one.sandpic.picture()), expected)
    failed = str(ds.run_id.values[ds.status.values == "failed"][0])
    with pytest.raises(sandpic.SceneError, match=f"run {failed}: failed, no picture"):
        ds.sandpic.picture(failed)
    with pytest.raises(sandpic.SceneError, match="holds 4 runs; pick one"):
        ds.sandpic.picture()


def test_compare_is_the_command_lines_report(results: Store, tmp_path: Path) -> None:
    ds = sandpic.open_results(results.root)
    a, b = (str(ds.run_id.sel({"physics.friction": f, "seed": 1}).values) for f in (0.2, 0.9))
    done = command("compare", a, b, "-o", tmp_path / "cli", "--json", "--results", results.root,
                   cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr
    compared = ds.sandpic.compare(a, {"physics.friction": 0.9, "seed": 1}, out=tmp_path / "api")
    assert compared.report == json.loads(done.stdout)
    for name, picture in (("side-by-side.png", compared.side_by_side),
                          ("difference.png", compared.difference)):  # fmt: skip
        cli = np.asarray(Image.open(tmp_path / "cli" / name).convert("RGB"))
        assert (tmp_path / "api" / name).is_file()
        np.testing.assert_array_equal(np.asarray(picture), cli)
    in_memory = ds.sandpic.compare(a, b)
    assert in_memory.folder is None and in_memory.report == compared.report
    assert "<img" in in_memory._repr_html_() and "B/A" in in_memory._repr_html_()
    with pytest.raises(sandpic.SceneError, match="-o: must be outside the results folder"):
        ds.sandpic.compare(a, b, out=results.root / "inside")


def test_catalog_and_contact_sheet_are_the_command_lines(results: Store, tmp_path: Path) -> None:
    ds = sandpic.open_results(results.root)
    done = command("catalog", results.root, "-o", tmp_path / "cli", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    index = ds.sandpic.catalog(tmp_path / "api")
    assert index == tmp_path / "api" / "index.html" and index.is_file()
    files = sorted(p.relative_to(tmp_path / "cli") for p in (tmp_path / "cli").rglob("*"))
    assert sorted(p.relative_to(tmp_path / "api") for p in (tmp_path / "api").rglob("*")) == files
    sheet = np.asarray(ds.sandpic.contact_sheet())
    cli = np.asarray(Image.open(tmp_path / "cli" / "contact-sheet.png").convert("RGB"))
    assert sheet.shape == cli.shape
    assert np.abs(sheet.astype(int) - cli.astype(int)).mean() < 1.0  # drawn from thumbnails
    with pytest.raises(sandpic.SceneError, match="--rows nope: not an axis of this sweep"):
        ds.sandpic.contact_sheet(rows="nope")


def test_the_display_is_a_grid_of_thumbnails(results: Store) -> None:
    ds = sandpic.open_results(results.root)
    shown = ds.sandpic._repr_html_()
    assert shown.count("<img") == 3 and "failed" in shown  # three done, one failed
    assert ds.sel(seed=2).sandpic._repr_html_().count("<img") == 1
    plain = xr.Dataset({"x": ("a", [1, 2])})
    with pytest.raises(sandpic.SceneError, match="not read from a results folder"):
        plain.sandpic.runs()
