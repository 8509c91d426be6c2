"""``sandpic sweep plan|run|status`` through real subprocesses and an embedded cluster."""

from __future__ import annotations

from pathlib import Path

import h5py
import pytest
import xarray as xr

from tests.helpers import sandpic


def test_plan_run_status(sweep_file: Path, tmp_path: Path) -> None:
    sweep_file.write_text(
        sweep_file.read_text().replace("seed = [1, 2]", '"physics.model" = ["heightfield", "bcre"]')
    )
    plan = sandpic("sweep", "plan", sweep_file, cwd=tmp_path)
    assert plan.returncode == 0, plan.stderr
    assert "4 runs; estimated" in plan.stdout and '"bcre"' in plan.stdout
    assert not (tmp_path / "results").exists()  # planning runs and writes nothing

    run = sandpic("sweep", "run", sweep_file, "--workers", "2", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert "Dask dashboard: http://127.0.0.1:" in run.stderr
    assert "4 done, 0 failed, 0 running, 0 remaining" in run.stderr
    dataset = tmp_path / "results" / "sweep" / "sweep.h5"
    ds = xr.open_dataset(dataset, engine="h5netcdf")
    assert ds.image.sel({"physics.friction": 0.9, "physics.model": "bcre"}).values.any()
    assert float(ds.body_steps.sel({"physics.model": "bcre"}).min()) > 0  # pymunk ran
    with h5py.File(dataset, "r") as f:
        assert f["image"].shape == (2, 2, 40, 60, 3)

    status = sandpic("sweep", "status", tmp_path / "results" / "sweep", cwd=tmp_path)
    assert status.returncode == 0, status.stderr
    assert "4 runs: 4 done, 0 failed, 0 corrupt, 0 missing" in status.stdout


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('scene = "tiny.toml"\n[grid]\n"physics.friction" = [0.2, -0.1]\n', "must be >= 0.0"),
        ('scene = "tiny.toml"\n[grid]\n"physics.friction" = [0.2, 0.2]\n', "duplicate value"),
        ('scene = "missing.toml"\n', "scene: file not found"),
    ],
)
def test_bad_sweep_exits_2_with_one_line_and_writes_nothing(
    sweep_file: Path, tmp_path: Path, text: str, message: str
) -> None:
    sweep_file.write_text(text)
    for command in (("plan",), ("run", "--out", tmp_path / "out")):
        done = sandpic("sweep", *command, sweep_file, cwd=tmp_path)
        assert done.returncode == 2
        assert done.stderr.count("\n") == 1 and message in done.stderr
        assert done.stderr.startswith(f"sandpic: error: {sweep_file}: ")
        assert "Traceback" not in done.stderr
    assert not (tmp_path / "out").exists()


def test_status_of_a_folder_that_is_not_a_sweep(tmp_path: Path) -> None:
    done = sandpic("sweep", "status", tmp_path, cwd=tmp_path)
    assert done.returncode == 2
    assert "not a sweep results folder" in done.stderr and done.stderr.count("\n") == 1


def test_an_unreachable_scheduler_exits_2_and_writes_nothing(
    sweep_file: Path, tmp_path: Path
) -> None:
    done = sandpic(
        "sweep",
        "run",
        sweep_file,
        "--out",
        tmp_path / "out",
        "--scheduler",
        "tcp://127.0.0.1:9",
        cwd=tmp_path,
    )
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "--scheduler tcp://127.0.0.1:9: cannot connect" in (
        done.stderr
    )
    assert not (tmp_path / "out").exists()
