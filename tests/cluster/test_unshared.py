"""Workers that do not share the results folder: real ``dask worker`` processes, each in
a mount namespace of its own (``unshare --mount``, as root) with an empty tmpfs over the
results' parent folder, so that the folder's path names another, empty folder there (as
on another machine). They find no probe file, so they ship their run files back and
``sandpic sweep run`` stores them."""

from __future__ import annotations

import os
import shutil
import signal
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
import xarray as xr

from sandpic.sweep.store import Store
from tests.cluster.test_faults import (
    QUICK,
    SCENE,
    SWEEP,
    DaskCluster,
    every_visible_file_is_whole,
    stable,
    start_sweep,
    wait_for_runs,
)
from tests.helpers import sandpic
from tests.s3server import BUCKET, objects

pytestmark = pytest.mark.skipif(sys.platform != "linux", reason="mount namespaces are Linux's")


def own_tmpfs_over(folder: Path) -> tuple[str, ...]:
    """The command that runs what follows it in a mount namespace of its own, with an
    empty tmpfs mounted over ``folder`` there."""
    unshare = shutil.which("unshare")
    assert unshare is not None, "unshare (util-linux) is needed"
    if os.geteuid() != 0:
        pytest.fail("workers in mount namespaces of their own need root")
    mount = 'mount -t tmpfs sandpic-test "$0" && exec "$@"'
    return (unshare, "--mount", "--propagation", "private", "--", "sh", "-c", mount, str(folder))


def write_sweep(tmp_path: Path, scene: str) -> Path:
    """The sweep's files, which the workers can read; the results go under ``results/``."""
    inputs = tmp_path / "inputs"
    inputs.mkdir()
    (inputs / "scene.toml").write_text(scene)
    (inputs / "sweep.toml").write_text(SWEEP)
    return inputs / "sweep.toml"


@pytest.fixture
def sweep(tmp_path: Path) -> Path:
    """Six runs of a second or so (three_layer): a kill lands mid-sweep."""
    return write_sweep(tmp_path, SCENE)


@pytest.fixture
def quick(tmp_path: Path) -> Path:
    """Six runs of a fraction of a second (heightfield)."""
    return write_sweep(tmp_path, QUICK)


@pytest.fixture
def unshared(tmp_path: Path) -> Iterator[DaskCluster]:
    """Two workers that see an empty folder at ``results/``."""
    (tmp_path / "results").mkdir()
    c = DaskCluster(tmp_path, workers=2, worker_prefix=own_tmpfs_over(tmp_path / "results"))
    yield c
    c.close()


def test_workers_that_cannot_see_the_folder_ship_every_run_back(
    unshared: DaskCluster, quick: Path, tmp_path: Path
) -> None:
    sweep = quick
    store = Store(tmp_path / "results" / "out")
    done = sandpic(
        "sweep", "run", sweep, "--out", store.root, "--scheduler", unshared.address, cwd=tmp_path
    )
    assert done.returncode == 0, done.stderr
    assert "shipped back (the workers do not share the results folder)" in done.stderr
    ids = sorted(store.status())
    assert {s for s, _ in store.status().values()} == {"done"} and len(ids) == 6
    assert sorted(p.name for p in store.runs.iterdir()) == [f"{i}.h5" for i in ids]
    assert every_visible_file_is_whole(store)
    status = sandpic("sweep", "status", store.root, cwd=tmp_path)
    assert "run files shipped back (the workers do not share the results folder)" in status.stdout

    # the same dataset as workers that write the files themselves (an embedded cluster)
    shared = Store(tmp_path / "results" / "shared")
    reference = sandpic("sweep", "run", sweep, "--out", shared.root, "--workers", "2", cwd=tmp_path)
    assert reference.returncode == 0, reference.stderr
    assert "written by the workers (shared results folder)" in reference.stderr
    ours = stable(xr.open_dataset(store.dataset, engine="h5netcdf").load())
    theirs = stable(xr.open_dataset(shared.dataset, engine="h5netcdf").load())
    assert ours.identical(theirs)

    # resume: two runs lost, the four others kept as they are
    for run_id in ids[:2]:
        store.run_path(run_id).unlink()
    kept = {i: store.run_path(i).stat().st_mtime_ns for i in ids[2:]}
    again = sandpic(
        "sweep", "run", sweep, "--out", store.root, "--scheduler", unshared.address, cwd=tmp_path
    )
    assert again.returncode == 0, again.stderr
    assert "4 of 6 runs already stored; 2 to run" in again.stderr
    assert {i: store.run_path(i).stat().st_mtime_ns for i in ids[2:]} == kept
    assert sorted(p.name for p in store.runs.iterdir()) == [f"{i}.h5" for i in ids]
    resumed = stable(xr.open_dataset(store.dataset, engine="h5netcdf").load())
    assert resumed.identical(theirs)


def test_a_worker_killed_mid_sweep_loses_and_doubles_nothing(
    unshared: DaskCluster, sweep: Path, tmp_path: Path
) -> None:
    store = Store(tmp_path / "results" / "out")
    process = start_sweep(sweep, store.root, unshared.address)
    wait_for_runs(store, 1)
    unshared.workers[0].send_signal(signal.SIGKILL)
    _, err = process.communicate(timeout=600)
    assert process.returncode == 0, (err, store.failures())
    status = store.status()
    assert len(status) == 6 and {s for s, _ in status.values()} == {"done"}
    # each run stored once: its file and nothing else (no second copy, no leftovers)
    assert sorted(p.name for p in store.runs.iterdir()) == sorted(f"{i}.h5" for i in status)
    assert every_visible_file_is_whole(store)
    delivery = store.read_delivery()
    assert delivery is not None
    assert (delivery["written_by_workers"], delivery["shipped_back"]) == (0, 6)


def test_workers_without_the_folder_and_results_in_s3(
    unshared: DaskCluster, quick: Path, tmp_path: Path, s3: dict[str, str]
) -> None:
    """The Kubernetes way: the workers see neither the local copy nor the bucket; they ship
    their run files back, and the sweep's process puts them in the bucket."""
    env = {**s3, "SANDPIC_CACHE": str(tmp_path / "results" / "cache")}  # hidden from workers
    url = f"s3://{BUCKET}/unshared"
    done = sandpic(
        "sweep", "run", quick, "--out", url, "--scheduler", unshared.address, cwd=tmp_path, env=env
    )
    assert done.returncode == 0, done.stderr
    assert "shipped back (the workers do not share the results folder)" in done.stderr
    names = objects(s3, "unshared")
    assert len([n for n in names if n.startswith("runs/")]) == 6
    assert {"plan.json", "sweep.h5", "delivery.json"} <= set(names)
    status = sandpic("sweep", "status", url, cwd=tmp_path, env={**env, "SANDPIC_CACHE": "c2"})
    assert "6 runs: 6 done, 0 failed, 0 corrupt, 0 missing" in status.stdout, status.stderr
    assert "run files shipped back" in status.stdout
