"""``sandpic sweep plan|run|status`` through real subprocesses and an embedded cluster."""

from __future__ import annotations

from pathlib import Path

import h5py
import pytest
import xarray as xr

from sandpic.sweep.plan import plan_sweep
from sandpic.sweep.spec import load_sweep
from sandpic.sweep.store import Store
from tests.helpers import assert_bad_input, sandpic
from tests.sweep.conftest import TINY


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


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--workers", "0"], "--workers: must be >= 1, got 0"),
        (
            ["--workers", "2", "--scheduler", "tcp://127.0.0.1:9"],
            "--workers: the embedded cluster's size; a --scheduler has its own workers",
        ),
        (["--timeout", "0"], "--timeout: must be > 0, got 0"),
        (["--timeout", "nan"], "--timeout: must be > 0, got nan"),
        (["--memory-limit", "-5"], "--memory-limit: must be > 0, got -5"),
        (["--retries", "-1"], "--retries: must be >= 0, got -1"),
    ],
)
def test_sweep_run_flags_are_checked_before_anything_runs(
    sweep_file: Path, tmp_path: Path, flags: list[str], message: str
) -> None:
    """Each of ``sweep run``'s flag checks: exit 2, one line naming the flag, no cluster
    started (the bad ``--scheduler`` address is never dialled) and no results folder."""
    done = sandpic("sweep", "run", sweep_file, "--out", tmp_path / "out", *flags, cwd=tmp_path)
    assert_bad_input(done, message)
    assert not (tmp_path / "out").exists()


def test_sweep_run_out_must_be_a_folder_it_can_write(sweep_file: Path, tmp_path: Path) -> None:
    """``--out`` naming a file, or a folder under a file (a path nothing can create: the
    tests run as root, for whom no permission bit makes a folder read-only), is refused
    before a cluster starts; the file is left as it was."""
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder\n")
    done = sandpic("sweep", "run", sweep_file, "--out", blocker, cwd=tmp_path)
    assert_bad_input(done, f"{blocker}: --out: is not a folder")
    done = sandpic("sweep", "run", sweep_file, "--out", blocker / "out", cwd=tmp_path)
    assert_bad_input(done, f"{blocker / 'out'}: --out: cannot write output: {blocker} is not")
    assert blocker.read_text() == "not a folder\n"


def test_another_sweeps_folder_is_refused_and_left_alone(sweep_file: Path, tmp_path: Path) -> None:
    """A results folder belongs to the sweep file whose plan it holds: running another
    sweep file into it exits 2 naming that sweep, and leaves its plan untouched."""
    store = Store(tmp_path / "out")
    store.write_plan(plan_sweep(load_sweep(sweep_file)))
    plan_bytes = store.plan_file.read_bytes()
    other = tmp_path / "other.toml"
    other.write_text(sweep_file.read_text())  # the same runs, but another sweep file
    done = sandpic("sweep", "run", other, "--out", store.root, cwd=tmp_path)
    assert_bad_input(
        done, f"{store.root}: --out: holds the results of another sweep ({sweep_file})"
    )
    assert store.plan_file.read_bytes() == plan_bytes
    assert sorted(p.name for p in store.root.iterdir()) == ["plan.json", "runs"]
    assert not list(store.runs.iterdir())


def test_an_unreadable_plan_exits_2_and_is_left_alone(sweep_file: Path, tmp_path: Path) -> None:
    """A plan.json that is JSON but not a plan (it gave a traceback): ``sweep status`` and
    ``sweep run`` into its folder exit 2 with one line naming it, and leave it as it was."""
    store = Store(tmp_path / "out")
    store.runs.mkdir(parents=True)
    store.plan_file.write_text("[1, 2]")
    problem = f"{store.plan_file}: unreadable: not a sweep plan: must be an object, got list"
    assert_bad_input(sandpic("sweep", "status", store.root, cwd=tmp_path), problem)
    done = sandpic("sweep", "run", sweep_file, "--out", store.root, cwd=tmp_path)
    assert_bad_input(done, problem)
    assert store.plan_file.read_text() == "[1, 2]" and not list(store.runs.iterdir())


def test_plan_lists_the_ends_of_a_large_sweep(tmp_path: Path) -> None:
    (tmp_path / "tiny.toml").write_text(TINY)
    sweep = tmp_path / "big.toml"
    sweep.write_text(f'scene = "tiny.toml"\n[grid]\nseed = {list(range(100))}\n')
    ids = [r.id for r in plan_sweep(load_sweep(sweep)).runs]
    short = sandpic("sweep", "plan", sweep, cwd=tmp_path)
    assert short.returncode == 0, short.stderr
    assert "... 60 more runs (--all lists them)" in short.stdout
    assert ids[19] in short.stdout and ids[80] in short.stdout and ids[50] not in short.stdout
    assert "100 runs; estimated" in short.stdout
    every = sandpic("sweep", "plan", sweep, "--all", cwd=tmp_path)
    assert all(i in every.stdout for i in ids) and "more runs" not in every.stdout


def test_a_sweep_that_would_fill_the_disk_is_refused_before_it_starts(tmp_path: Path) -> None:
    (tmp_path / "tiny.toml").write_text(TINY)
    sweep = tmp_path / "huge.toml"
    sweep.write_text(
        'scene = "tiny.toml"\n[set]\n"window.width" = 20000\n"window.height" = 20000\n'
        f'"window.init_height" = 10000\n[grid]\nseed = {list(range(2000))}\n'
    )
    plan = sandpic("sweep", "plan", sweep, cwd=tmp_path)
    assert plan.returncode == 0, plan.stderr
    assert "2000 runs; estimated" in plan.stdout
    assert 'disk up to 14.0 TB (keep = "grains": run files 11.6 TB, sweep.h5 2.4 TB)' in plan.stdout
    done = sandpic("sweep", "run", sweep, "--out", tmp_path / "out", cwd=tmp_path)
    assert_bad_input(done, f'{tmp_path / "out"}: not enough disk: 2,000 runs (keep = "grains")')
    assert "free on" in done.stderr and 'keep = "image" would need' in done.stderr
    assert not (tmp_path / "out").exists()


def test_a_sampled_sweep_runs_resumes_and_consolidates(tmp_path: Path) -> None:
    """Five Latin-hypercube points of friction and restitution, kept as pictures only:
    run, run again (nothing to do), and the rebuilt dataset is the one the run left."""
    (tmp_path / "tiny.toml").write_text(TINY)
    sweep = tmp_path / "sampled.toml"
    sweep.write_text(
        'scene = "tiny.toml"\nkeep = "image"\n[sample]\nmethod = "latin"\ncount = 5\nseed = 7\n'
        '[sample.ranges]\n"physics.friction" = [0.1, 0.9]\n"physics.restitution" = [0.0, 0.5]\n'
    )
    out = tmp_path / "out"
    done = sandpic("sweep", "run", sweep, "--out", out, "--workers", "2", "-q", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    again = sandpic("sweep", "run", sweep, "--out", out, cwd=tmp_path)
    assert again.returncode == 0 and "5 of 5 runs already stored; 0 to run" in again.stderr
    made = xr.open_dataset(out / "sweep.h5", engine="h5netcdf").load()
    assert made.status.dims == ("sample",) and set(made.status.values) == {"done"}
    friction = made["physics.friction"].values
    assert sorted((friction - 0.1) // 0.16) == [0, 1, 2, 3, 4]  # one point per stratum
    rebuilt = sandpic("sweep", "consolidate", out, cwd=tmp_path)
    assert rebuilt.returncode == 0 and "rebuilt in" in rebuilt.stderr
    assert xr.open_dataset(out / "sweep.h5", engine="h5netcdf").load().identical(made)
    browse = sandpic("browse", out, "--sort", "physics.friction", cwd=tmp_path)
    assert browse.returncode == 0 and "5 runs" in browse.stdout
