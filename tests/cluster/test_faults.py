"""Faults with real processes: a scheduler and workers started with the ``dask`` command
line on 127.0.0.1 (configured by cluster/dask.yaml), and ``sandpic sweep run`` as its own
process; processes are killed with SIGKILL."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from sandpic.sweep.store import Store
from tests.helpers import sandpic

CLUSTER = Path(__file__).parents[2] / "cluster"
#: Runs of a second or so each (three_layer, 2,000 grains), so that a kill lands mid-sweep.
SCENE = """
seed = 5
[window]
width = 80
height = 60
init_height = 25
[initialization]
cell_width = [8, 20]
cell_height = [3, 8]
[segmentation]
semi_major = [10, 20]
[physics]
model = "three_layer"
"""
SWEEP = 'scene = "scene.toml"\n[grid]\nseed = [1, 2, 3, 4, 5, 6]\n'
#: Metrics that depend on the machine, not on the run.
TIMINGS = ["wall_time", "deposit_time", "peak_memory_mib"]
#: The ``dask`` command of this environment.
DASK = str(Path(sys.executable).parent / "dask")


class DaskCluster:
    """A scheduler and ``workers`` worker processes (no nanny: a killed worker stays dead)."""

    def __init__(self, folder: Path, workers: int) -> None:
        self.env = {**os.environ, "DASK_CONFIG": str(CLUSTER / "dask.yaml")}
        file = folder / "scheduler.json"
        self.scheduler = self._start(
            [
                DASK,
                "scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                "0",
                "--dashboard-address",
                "127.0.0.1:0",
                "--scheduler-file",
                str(file),
            ],
            folder / "scheduler.log",
        )
        deadline = time.monotonic() + 60
        while not file.exists() or not file.read_text().strip():
            assert time.monotonic() < deadline, "the scheduler did not start"
            time.sleep(0.2)
        self.address = json.loads(file.read_text())["address"]
        assert self.address.startswith("tcp://127.0.0.1:")
        self.workers = [
            self._start(
                [
                    DASK,
                    "worker",
                    self.address,
                    "--host",
                    "127.0.0.1",
                    "--nthreads",
                    "1",
                    "--no-nanny",
                    "--name",
                    f"w{i}",
                ],
                folder / f"worker-{i}.log",
            )
            for i in range(workers)
        ]
        self.wait_for_workers(workers)

    def _start(self, command: list[str], log: Path) -> subprocess.Popen[bytes]:
        return subprocess.Popen(
            command, stdout=log.open("wb"), stderr=subprocess.STDOUT, env=self.env
        )

    def wait_for_workers(self, n: int) -> None:
        from distributed import Client

        with Client(self.address, timeout=30) as client:
            client.wait_for_workers(n, timeout=60)

    def close(self) -> None:
        for p in [*self.workers, self.scheduler]:
            if p.poll() is None:
                p.terminate()
        for p in [*self.workers, self.scheduler]:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


@pytest.fixture
def cluster(tmp_path: Path) -> Iterator[DaskCluster]:
    c = DaskCluster(tmp_path, workers=2)
    yield c
    c.close()


@pytest.fixture
def sweep(tmp_path: Path) -> Path:
    (tmp_path / "scene.toml").write_text(SCENE)
    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP)
    return path


def start_sweep(sweep: Path, out: Path, address: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "sandpic",
            "sweep",
            "run",
            str(sweep),
            "--out",
            str(out),
            "--scheduler",
            address,
            "-q",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=sweep.parent,
    )


def wait_for_runs(store: Store, n: int, timeout: float = 300) -> None:
    deadline = time.monotonic() + timeout
    while len(list(store.runs.glob("*.h5"))) < n:
        assert time.monotonic() < deadline, f"fewer than {n} runs stored"
        time.sleep(0.1)


def settle(store: Store, quiet: float = 12.0) -> None:
    """Wait until no run file has appeared for ``quiet`` seconds (several times a run's
    length on a loaded machine: a run still going would be stored after the count)."""
    seen, since = -1, time.monotonic()
    while time.monotonic() - since < quiet:
        now = len(list(store.runs.iterdir()))
        if now != seen:
            seen, since = now, time.monotonic()
        time.sleep(0.2)


def every_visible_file_is_whole(store: Store) -> bool:
    return all(store.read_run(p.stem) is not None for p in store.runs.glob("*.h5"))


def stable(ds: xr.Dataset) -> xr.Dataset:
    return ds.drop_vars(TIMINGS)


def test_a_worker_killed_mid_sweep(cluster: DaskCluster, sweep: Path, tmp_path: Path) -> None:
    store = Store(tmp_path / "out")
    process = start_sweep(sweep, store.root, cluster.address)
    wait_for_runs(store, 1)
    cluster.workers[0].send_signal(signal.SIGKILL)
    _, err = process.communicate(timeout=600)
    assert process.returncode == 0, err
    assert every_visible_file_is_whole(store)
    status = store.status()
    assert len(status) == 6 and {s for s, _ in status.values()} == {"done"}
    assert sorted(p.name for p in store.runs.iterdir()) == sorted(f"{i}.h5" for i in status)


def test_the_sweep_process_killed_then_run_again(
    cluster: DaskCluster, sweep: Path, tmp_path: Path
) -> None:
    sweep.write_text(SWEEP.replace("[1, 2, 3, 4, 5, 6]", str(list(range(1, 11)))))
    store = Store(tmp_path / "out")
    process = start_sweep(sweep, store.root, cluster.address)
    wait_for_runs(store, 2)
    process.send_signal(signal.SIGKILL)
    process.communicate(timeout=60)
    assert every_visible_file_is_whole(store)
    settle(store)  # the workers finish and store the runs they had started
    assert every_visible_file_is_whole(store)
    before = {p.name: p.stat().st_mtime_ns for p in store.runs.glob("*.h5")}
    assert 2 <= len(before) < 10  # the scheduler dropped the dead client's queued runs

    again = sandpic(
        "sweep", "run", sweep, "--out", store.root, "--scheduler", cluster.address, cwd=tmp_path
    )
    assert again.returncode == 0, again.stderr
    assert f"{len(before)} of 10 runs already stored" in again.stderr
    assert {
        k: v
        for k, v in ((p.name, p.stat().st_mtime_ns) for p in store.runs.glob("*.h5"))
        if k in before
    } == before  # what was stored was not run again

    reference = Store(tmp_path / "reference")
    whole = sandpic(
        "sweep", "run", sweep, "--out", reference.root, "--scheduler", cluster.address, cwd=tmp_path
    )
    assert whole.returncode == 0, whole.stderr
    resumed = stable(xr.open_dataset(store.dataset, engine="h5netcdf").load())
    uninterrupted = stable(xr.open_dataset(reference.dataset, engine="h5netcdf").load())
    assert resumed.identical(uninterrupted)


def test_two_sweeps_into_one_folder_at_once(
    cluster: DaskCluster, sweep: Path, tmp_path: Path
) -> None:
    store = Store(tmp_path / "out")
    first = start_sweep(sweep, store.root, cluster.address)
    second = start_sweep(sweep, store.root, cluster.address)
    for p in (first, second):
        _, err = p.communicate(timeout=600)
        assert p.returncode == 0, err
    status = store.status()
    assert {s for s, _ in status.values()} == {"done"} and len(status) == 6
    assert sorted(p.name for p in store.runs.iterdir()) == sorted(f"{i}.h5" for i in status)
    ds = xr.open_dataset(store.dataset, engine="h5netcdf")
    assert (ds.status == "done").all() and ds.image.values.any()


def test_corrupt_run_files_are_reported_and_redone(
    cluster: DaskCluster, sweep: Path, tmp_path: Path
) -> None:
    store = Store(tmp_path / "out")
    done = sandpic(
        "sweep", "run", sweep, "--out", store.root, "--scheduler", cluster.address, cwd=tmp_path
    )
    assert done.returncode == 0, done.stderr
    ids = [r["id"] for r in store.read_plan()["runs"]]
    images = {i: xr.open_dataset(store.run_path(i), engine="h5netcdf").image.values for i in ids}
    truncated, garbage = store.run_path(ids[0]), store.run_path(ids[1])
    truncated.write_bytes(truncated.read_bytes()[:4000])
    garbage.write_bytes(b"\x89HDF\r\n\x1a\n" + os.urandom(3000))
    status = sandpic("sweep", "status", store.root, cwd=tmp_path)
    assert "4 done, 0 failed, 2 corrupt, 0 missing" in status.stdout
    again = sandpic(
        "sweep", "run", sweep, "--out", store.root, "--scheduler", cluster.address, cwd=tmp_path
    )
    assert again.returncode == 0, again.stderr
    assert f"2 unreadable run files, run again: {ids[0]}, {ids[1]}" in again.stderr
    assert {s for s, _ in store.status().values()} == {"done"}
    for i in ids[:2]:  # redone, the same picture as before
        assert np.array_equal(
            xr.open_dataset(store.run_path(i), engine="h5netcdf").image.values, images[i]
        )


def test_runs_that_raise_exceed_memory_or_hang_fail_alone(
    cluster: DaskCluster, tmp_path: Path
) -> None:
    from PIL import Image

    from sandpic.sweep.plan import plan_sweep
    from sandpic.sweep.runner import run_plan
    from sandpic.sweep.spec import load_sweep

    for name, grey in (("a.png", 90), ("b.png", 160)):
        Image.new("RGB", (60, 40), (grey, grey, grey)).save(tmp_path / name)
    (tmp_path / "scene.toml").write_text(SCENE.replace("width = 80", "width = 60"))
    (tmp_path / "sweep.toml").write_text(  # fine, fine too, raises, hangs, too big
        'scene = "scene.toml"\n[zip.case]\n'
        "seed = [1, 2, 3, 4, 5]\n"
        '"window.width" = [60, 60, 60, 480, 4000]\n'
        '"window.height" = [60, 60, 60, 360, 3000]\n'
        '"window.init_height" = [25, 25, 25, 180, 1500]\n'
        '"physics.model" = ["three_layer", "three_layer", "three_layer", "three_layer", '
        '"heightfield"]\n'
        '"rendering.background_image" = ["a.png", "a.png", "b.png", "a.png", "a.png"]\n'
    )
    plan = plan_sweep(load_sweep(tmp_path / "sweep.toml"))
    Image.new("RGB", (60, 40), (200, 0, 0)).save(tmp_path / "b.png")  # changes after planning
    store = Store(tmp_path / "out")
    outcome = run_plan(
        plan, store, scheduler=cluster.address, retries=0, timeout=30, memory_mib=400
    )
    assert (outcome.done, outcome.failed) == (2, 3)
    status = [store.status()[r.id] for r in plan.runs]
    assert [s for s, _ in status] == ["done", "done", "failed", "failed", "failed"]
    assert "inputs changed since planning" in status[2][1]
    assert "exceeded its timeout of 30 s" in status[3][1]
    assert "MemoryError: the run exceeded its memory limit of 400 MiB" in status[4][1]
    assert every_visible_file_is_whole(store)
