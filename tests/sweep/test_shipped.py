"""The shipped sweeps plan, and the README's main command leaves a dataset."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import h5py
import pytest
import xarray as xr

from sandpic.sweep.plan import plan_sweep
from sandpic.sweep.spec import load_sweep
from tests.helpers import sandpic

ROOT = Path(__file__).parents[2]
SWEEPS = sorted((ROOT / "sweeps").glob("*.toml"))


def test_the_issue_asks_for_these_sweeps() -> None:
    names = {p.stem for p in SWEEPS}
    assert {"demo", "friction", "eccentricity", "cell-size", "palette", "models"} <= names


@pytest.mark.parametrize("path", SWEEPS, ids=lambda p: p.stem)
def test_shipped_sweep_plans(path: Path) -> None:
    plan = plan_sweep(load_sweep(path))
    assert len(plan.runs) >= 3 and len({r.id for r in plan.runs}) == len(plan.runs)


def test_readme_main_command_leaves_a_dataset(tmp_path: Path) -> None:
    readme = (ROOT / "README.md").read_text()
    command = re.search(r"\.venv/bin/sandpic (sweep run \S+)\n", readme)
    assert command is not None, "README's quick start names the demo sweep"
    shutil.copytree(ROOT / "sweeps", tmp_path / "sweeps")
    done = sandpic(*command.group(1).split(), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    dataset = tmp_path / "results" / "demo" / "sweep.h5"
    ds = xr.open_dataset(dataset, engine="h5netcdf")
    assert (ds.status == "done").all() and ds.sizes["physics.friction"] == 3
    picture = ds.image.sel({"physics.friction": 0.4, "colours": "sunset"})
    assert picture.shape == (700, 1000, 3) and picture.values.any()
    with h5py.File(dataset, "r") as f:
        assert f["image"].shape == (3, 3, 700, 1000, 3)
    # the two commands after it: browse, then a catalog
    for line in re.findall(r"\.venv/bin/sandpic ((?:browse|catalog) [^\n]+)\n", readme):
        done = sandpic(*line.split(), cwd=tmp_path)
        assert done.returncode == 0, (line, done.stderr)
    assert "9 runs" in sandpic("browse", "results/demo", cwd=tmp_path).stdout
    catalog = tmp_path / "catalog" / "demo"
    assert (catalog / "index.html").is_file() and len(list((catalog / "thumbs").glob("*"))) == 9
