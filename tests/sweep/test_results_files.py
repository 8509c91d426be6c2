"""Run files and ``sweep.h5`` as other tools read them: CF attributes, real ``h5ls`` and
``ncdump``, no absolute paths; and one status of a run for ``browse`` and ``sweep status``."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import h5py
import numpy as np
import pytest
import xarray as xr
from PIL import Image

from sandpic.sweep.plan import plan_sweep
from sandpic.sweep.spec import load_sweep
from sandpic.sweep.store import METRICS, Store, key_units
from sandpic.sweep.task import compute
from tests.helpers import sandpic
from tests.sweep.conftest import TINY

H5LS, NCDUMP = shutil.which("h5ls"), shutil.which("ncdump")


@pytest.fixture
def clients() -> tuple[str, str]:
    if H5LS is None or NCDUMP is None:
        pytest.fail("needs Debian's hdf5-tools and netcdf-bin (./test installs them)")
    return H5LS, NCDUMP


def _variables(path: Path) -> dict[str, xr.DataArray]:
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return {str(name): ds[name].load() for name in ds.variables}


def _check_cf(path: Path) -> None:
    """Every netCDF variable of ``path`` has a long_name; every number its units or its
    flag values and meanings, the flag values in the variable's own type."""
    for name, var in _variables(path).items():
        attrs = var.attrs
        assert attrs.get("long_name"), (path.name, name)
        if var.dtype.kind in "iuf":
            if "flag_values" in attrs:
                flags = np.asarray(attrs["flag_values"])
                assert flags.dtype == var.dtype, (name, flags.dtype)
                assert len(attrs["flag_meanings"].split()) == flags.size
                assert np.isin(np.unique(var.values), flags).all(), name
            else:
                assert attrs.get("units"), (path.name, name)


def test_every_variable_has_cf_attributes(results: Store) -> None:
    run_file = results.run_path(results.read_plan()["runs"][0]["id"])
    _check_cf(run_file)
    _check_cf(results.dataset)
    v = _variables(run_file)
    assert (v["grain_x"].attrs["units"], v["surface"].attrs["units"]) == ("px", "px")
    assert v["wall_time"].attrs["units"] == "s" and v["peak_memory_mib"].attrs["units"] == "MiB"
    assert v["grain_class"].attrs["flag_meanings"] == "S1 S2 S3 S4"
    assert v["grain_layer"].attrs["flag_meanings"] == "dynamic static fixed"
    assert v["wall_time"].dtype == np.float64  # "s" is not decoded as a time delta
    d = _variables(results.dataset)
    assert d["physics.friction"].attrs["units"] == "1" and d["seed"].attrs["units"] == "1"
    with h5py.File(results.dataset, "r") as f:  # the index group, which ncdump shows too
        for name, var in f["sandpic_index"].items():
            assert var.attrs.get("long_name"), name
        assert f["sandpic_index/state"].attrs["flag_meanings"] == "missing done failed corrupt"


def test_key_units() -> None:
    assert key_units("segmentation.semi_major") == "px"
    assert key_units("regions.1.x") == "px"
    assert key_units("physics.outlet_width_mm") == "mm"
    assert key_units("physics.static_angle_deg") == "degree"
    assert key_units("physics.friction") == "1"


def test_h5ls_and_ncdump_read_both_files_and_find_no_absolute_path(
    results: Store, tmp_path: Path, clients: tuple[str, str]
) -> None:
    """The real clients read a run file and ``sweep.h5``; their headers hold the units,
    flags and relative paths, and nothing of the folder the sweep ran in."""
    h5ls, ncdump = clients
    run_file = results.run_path(results.read_plan()["runs"][0]["id"])
    for path, names in (
        (run_file, ["/image", "/grain_class", "/surface", "/wall_time"]),
        (results.dataset, ["/image", "/status", "/sandpic_index/state"]),
    ):
        listing = subprocess.run(
            [h5ls, "-r", path], capture_output=True, text=True, timeout=60, check=True
        ).stdout
        for name in names:
            assert re.search(rf"^{re.escape(name)}\s+Dataset", listing, re.M), (name, listing)
        header = subprocess.run(
            [ncdump, "-h", path], capture_output=True, text=True, timeout=60, check=True
        ).stdout
        assert str(tmp_path) not in header and str(tmp_path.resolve()) not in header
        assert 'wall_time:units = "s"' in header and 'surface:units = "px"' in header
        assert 'peak_memory_mib:units = "MiB"' in header
        if path == run_file:
            assert 'grain_class:flag_meanings = "S1 S2 S3 S4"' in header
            assert 'grain_layer:flag_meanings = "dynamic static fixed"' in header
            assert re.search(r"grain_x:units = \"px\"", header)
    header = subprocess.run([ncdump, "-h", results.dataset], capture_output=True, text=True)
    assert ':sweep = "../../sweep.toml"' in header.stdout  # relative to the results folder
    assert ':scene = "tiny.toml"' in header.stdout  # relative to the sweep file
    assert re.search(r':scene_sha256 = "[0-9a-f]{64}"', header.stdout)
    # what they say is so: the paths lead to the files, the hashes are theirs
    attrs = xr.open_dataset(results.dataset, engine="h5netcdf").attrs
    sweep = (results.root / attrs["sweep"]).resolve()
    assert sweep == (tmp_path / "sweep.toml").resolve()
    assert (sweep.parent / attrs["scene"]).read_text() == TINY


def test_input_files_are_recorded_relative_to_the_base_scene(tmp_path: Path) -> None:
    """A run's ``params`` name its input image relative to the base scene, with its hash;
    the stored picture and the run id do not depend on where the files are."""
    images = tmp_path / "scenes" / "assets"
    images.mkdir(parents=True)
    Image.fromarray(np.tile(np.arange(60, dtype=np.uint8) * 4, (20, 1))).save(images / "g.png")
    scene = TINY.replace(
        "[initialization]", '[initialization]\nmethod = "halftone"\nimage = "assets/g.png"'
    )
    (tmp_path / "scenes" / "tiny.toml").write_text(scene)
    (tmp_path / "sweep.toml").write_text('scene = "scenes/tiny.toml"\n[grid]\nseed = [1]\n')
    run = plan_sweep(load_sweep(tmp_path / "sweep.toml")).runs[0]
    ds = compute(str(run.scene.source), run.values, run.id)
    params = json.loads(ds.attrs["params"])
    image = params["regions"][0]["initialization"]["image"]
    assert image["path"] == "assets/g.png" and len(image["sha256"]) == 64
    assert str(tmp_path) not in ds.attrs["params"]


def test_browse_and_status_agree_on_a_truncated_run_file(results: Store, tmp_path: Path) -> None:
    """One status for both: a truncated run file is corrupt in ``browse`` and in
    ``sweep status``, with the same message; a failed run failed, with its error."""
    ids = [r["id"] for r in results.read_plan()["runs"]]
    path = results.run_path(ids[0])
    path.write_bytes(path.read_bytes()[:5000])
    browse = sandpic("browse", results.root, "--json", cwd=tmp_path)
    status = sandpic("sweep", "status", results.root, cwd=tmp_path)
    assert browse.returncode == 0 and status.returncode == 0, (browse.stderr, status.stderr)
    shown = {r["id"]: (r["status"], r["error"]) for r in json.loads(browse.stdout)}
    listed = {}
    for line in status.stdout.splitlines()[1:-1]:
        run_id, _friction, _seed, state, *error = line.split(maxsplit=4)
        listed[run_id] = (state, " ".join(error))
    assert shown == listed
    assert shown[ids[0]] == ("corrupt", f"unreadable run file {path}")
    assert shown[ids[3]] == ("failed", "RuntimeError: boom")
    assert "2 done, 1 failed, 1 corrupt, 0 missing" in status.stdout
    table = sandpic("browse", results.root, cwd=tmp_path)
    assert re.search(rf"^{ids[0]}\s.*\bcorrupt\b", table.stdout, re.M), table.stdout
    assert [m for m in METRICS if m in json.loads(browse.stdout)[0]] == list(METRICS)
