"""Faults with real processes: a scheduler and workers started with the ``dask`` command
line on 127.0.0.1 (configured by cluster/dask.yaml), and ``sandpic sweep run`` as its own
process; processes are killed with SIGKILL."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

import dask
import numpy as np
import psutil
import pytest
import xarray as xr

from sandpic.sweep.plan import plan_sweep
from sandpic.sweep.spec import load_sweep
from sandpic.sweep.store import Store
from tests.helpers import TIMINGS, run_files, same_as_fault_free, sandpic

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


def seeds(n: int) -> str:
    """:data:`SWEEP` over the seeds 1 to ``n``."""
    return SWEEP.replace("[1, 2, 3, 4, 5, 6]", str(list(range(1, n + 1))))


#: The ``dask`` command of this environment.
DASK = str(Path(sys.executable).parent / "dask")


class DaskCluster:
    """A scheduler and ``workers`` worker processes (no nanny: a killed worker stays dead;
    ``nanny``: each under a nanny, as ``dask worker`` starts them by default), listening on
    127.0.0.1 only (their dashboards too), with ``env`` added to their environment,
    ``worker_args`` to each worker's command and ``worker_prefix`` before it (a command that
    runs the worker); ``protocol``: the scheduler's (``tls``: with the TLS config in ``env``)."""

    def __init__(
        self,
        folder: Path,
        workers: int,
        *,
        env: dict[str, str] | None = None,
        worker_args: tuple[str, ...] = (),
        worker_prefix: tuple[str, ...] = (),
        protocol: str = "tcp",
        nanny: bool = False,
    ) -> None:
        self.env = {**os.environ, "DASK_CONFIG": str(CLUSTER / "dask.yaml"), **(env or {})}
        #: What a client of this process needs to connect (the TLS config's keys, dotted).
        self.client_config = dict(_dotted(_config(self.env))) if protocol == "tls" else {}
        file = folder / "scheduler.json"
        self.scheduler = self._start(
            [
                DASK,
                "scheduler",
                "--protocol",
                protocol,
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
        assert self.address.startswith(f"{protocol}://127.0.0.1:")
        self.workers: list[subprocess.Popen[bytes]] = []
        try:
            self._start_workers(folder, workers, worker_args, worker_prefix, nanny)
        except BaseException:  # a worker that does not start: stop what did
            self.close()
            raise

    def _start_workers(
        self,
        folder: Path,
        workers: int,
        worker_args: tuple[str, ...],
        worker_prefix: tuple[str, ...],
        nanny: bool,
    ) -> None:
        self.workers = [
            self._start(
                [
                    *worker_prefix,
                    DASK,
                    "worker",
                    self.address,
                    "--host",
                    "127.0.0.1",
                    "--dashboard-address",
                    "127.0.0.1:0",
                    "--nthreads",
                    "1",
                    "--nanny" if nanny else "--no-nanny",
                    "--name",
                    f"w{i}",
                    *worker_args,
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

        with dask.config.set(self.client_config), Client(self.address, timeout=30) as client:
            client.wait_for_workers(n, timeout=60)

    def pids(self) -> list[int]:
        """The scheduler's, the workers' and every process they started."""
        top = [self.scheduler.pid, *(w.pid for w in self.workers)]
        return top + [p.pid for pid in top for p in _descendants(pid)]

    def close(self) -> None:
        """SIGTERM to every process; one still running after a few seconds (a worker
        waiting on a run that hangs) is killed with what it started (a run's process)."""
        everyone = [*self.workers, self.scheduler]
        started = {p.pid: _descendants(p.pid) for p in everyone}
        for p in everyone:
            if p.poll() is None:
                p.terminate()
        deadline = time.monotonic() + 5
        for p in everyone:
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                for child in started[p.pid]:
                    with contextlib.suppress(psutil.NoSuchProcess):
                        child.kill()
                p.kill()
                p.wait()


def _config(env: dict[str, str]) -> dict[str, Any]:
    """The Dask configuration that the files of ``env``'s ``DASK_CONFIG`` give."""
    import yaml

    path = env.get("DASK_CONFIG")
    return yaml.safe_load(Path(path).read_text()) if path else {}


def _dotted(tree: dict[str, Any], prefix: str = "") -> Iterator[tuple[str, Any]]:
    """The leaves of a configuration tree by their dotted keys (``dask.config.set`` sets
    each, where a nested dict would replace the whole of its first key)."""
    for key, value in tree.items():
        if isinstance(value, dict) and value:
            yield from _dotted(value, f"{prefix}{key}.")
        else:
            yield f"{prefix}{key}", value


def _descendants(pid: int) -> list[psutil.Process]:
    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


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


@pytest.fixture(scope="module")
def fault_free(tmp_path_factory: pytest.TempPathFactory) -> Callable[[str, str], Path]:
    """The results folder of a sweep that met no fault: ``fault_free(scene, sweep)`` runs
    the sweep file ``sweep`` of the scene file ``scene`` (their texts) on an embedded
    cluster of two workers, once a module for each pair."""
    made: dict[tuple[str, str], Path] = {}

    def get(scene: str, sweep: str) -> Path:
        if (scene, sweep) not in made:
            folder = tmp_path_factory.mktemp("fault-free")
            (folder / "scene.toml").write_text(scene)
            (folder / "sweep.toml").write_text(sweep)
            done = sandpic(
                "sweep", "run", "sweep.toml", "--out", "out", "--workers", "2", cwd=folder
            )
            assert done.returncode == 0, done.stderr
            made[(scene, sweep)] = folder / "out"
        return made[(scene, sweep)]

    return get


def nothing_lost(store: Store, fault_free: Callable[[str, str], Path], sweep: Path) -> None:
    """The runs stored in ``store`` and its ``sweep.h5`` are those of the same sweep (the
    sweep file ``sweep`` and the scene beside it) met with no fault."""
    reference = fault_free((sweep.parent / "scene.toml").read_text(), sweep.read_text())
    same_as_fault_free(run_files(store.root), store.dataset, reference)


def start_sweep(
    sweep: Path, out: Path, address: str | None, *, session: bool = False
) -> subprocess.Popen[str]:
    """``sandpic sweep run`` on the scheduler at ``address`` (None: an embedded cluster of
    two workers); ``session``: in a process group of its own, as a terminal's job."""
    where = ["--scheduler", address] if address is not None else ["--workers", "2"]
    command = [sys.executable, "-m", "sandpic", "sweep", "run", str(sweep), "--out", str(out)]
    return subprocess.Popen(
        [*command, *where, "-q"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=sweep.parent,
        start_new_session=session,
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


def test_a_worker_killed_mid_sweep(
    cluster: DaskCluster, sweep: Path, tmp_path: Path, fault_free: Callable[[str, str], Path]
) -> None:
    store = Store(tmp_path / "out")
    process = start_sweep(sweep, store.root, cluster.address)
    wait_for_runs(store, 1)
    cluster.workers[0].send_signal(signal.SIGKILL)
    _, err = process.communicate(timeout=600)
    assert process.returncode == 0, (err, store.failures())
    assert every_visible_file_is_whole(store)
    status = store.status()
    assert len(status) == 6 and {s for s, _ in status.values()} == {"done"}
    assert sorted(p.name for p in store.runs.iterdir()) == sorted(f"{i}.h5" for i in status)
    nothing_lost(store, fault_free, sweep)


def test_the_sweep_process_killed_then_run_again(
    cluster: DaskCluster, sweep: Path, tmp_path: Path, fault_free: Callable[[str, str], Path]
) -> None:
    sweep.write_text(seeds(10))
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
    nothing_lost(store, fault_free, sweep)


def test_two_sweeps_into_one_folder_at_once(
    cluster: DaskCluster, sweep: Path, tmp_path: Path, fault_free: Callable[[str, str], Path]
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
    with xr.open_dataset(store.dataset, engine="h5netcdf") as ds:
        assert (ds.status == "done").all() and ds.image.values.any()
    nothing_lost(store, fault_free, sweep)


def test_corrupt_run_files_are_reported_and_redone(
    cluster: DaskCluster, sweep: Path, tmp_path: Path, fault_free: Callable[[str, str], Path]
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
    nothing_lost(store, fault_free, sweep)


def test_runs_that_raise_exceed_memory_or_hang_fail_alone(
    cluster: DaskCluster, tmp_path: Path
) -> None:
    from PIL import Image

    from sandpic.sweep.runner import run_plan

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
        # the run that hangs on pymunk, minutes long (on numba it may end within the timeout)
        '"physics.engine" = ["numba", "numba", "numba", "pymunk", "numba"]\n'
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
    # the two that ran: as the same two runs in a sweep of their own, which met no fault
    fine = plan_sweep(load_sweep(tmp_path / "sweep.toml"))
    fine = replace(fine, runs=fine.runs[:2])
    clean = Store(tmp_path / "fault-free")
    assert run_plan(fine, clean, scheduler=cluster.address).done == 2
    same_as_fault_free(run_files(store.root), None, clean.root)


#: The worker preload that makes a run raise once (see its docstring).
PRELOAD = Path(__file__).with_name("faults_preload.py")
#: Runs of a fraction of a second (heightfield): the retry test waits for them.
QUICK = SCENE.replace('model = "three_layer"', 'model = "heightfield"')
#: One run of a minute or more (three_layer on pymunk, 30,000 grains): killed twice, it
#: never ends.
LONG = SCENE.replace("width = 80", "width = 300").replace("height = 60", "height = 200")
LONG = LONG.replace("init_height = 25", "init_height = 100")
LONG = LONG.replace('model = "three_layer"', 'model = "three_layer"\nengine = "pymunk"')


@pytest.fixture
def faulty_cluster(tmp_path: Path) -> Iterator[tuple[DaskCluster, Path]]:
    """Two workers with the fault preload, and the folder of its fault files."""
    faults = tmp_path / "faults"
    faults.mkdir()
    c = DaskCluster(
        tmp_path,
        workers=2,
        env={"SANDPIC_FAULTS": str(faults)},
        worker_args=("--preload", str(PRELOAD)),
    )
    yield c, faults
    c.close()


def test_a_run_that_raised_once_is_stored_on_retry(
    faulty_cluster: tuple[DaskCluster, Path],
    tmp_path: Path,
    fault_free: Callable[[str, str], Path],
) -> None:
    """A run that raises on its first attempt: with ``--retries 0`` it is recorded as
    failed with its exception and ``sweep run`` exits 1; run again with ``--retries 1``
    (it raises once more, then succeeds) it is stored, its failure record is gone and the
    exit status is 0. The attempt log shows each fault was made: raised, raised, computed."""
    cluster, faults = faulty_cluster
    (tmp_path / "scene.toml").write_text(QUICK)
    sweep = tmp_path / "sweep.toml"
    sweep.write_text('scene = "scene.toml"\n[grid]\nseed = [1, 2]\n')
    flaky, fine = (r.id for r in plan_sweep(load_sweep(sweep)).runs)
    store = Store(tmp_path / "out")

    def sweep_run(retries: int) -> subprocess.CompletedProcess[str]:
        (faults / flaky).touch()  # its next attempt raises
        done = sandpic(
            "sweep",
            "run",
            sweep,
            "--out",
            store.root,
            "--scheduler",
            cluster.address,
            "--retries",
            str(retries),
            "-q",
            cwd=tmp_path,
        )
        assert not (faults / flaky).exists()  # the fault was made
        return done

    once = sweep_run(0)
    assert once.returncode == 1, once.stderr
    assert "1 of 2 runs stored, 1 failed" in once.stderr
    error = f"RuntimeError: injected fault: run {flaky} raised once"
    assert store.status() == {flaky: ("failed", error), fine: ("done", "")}
    assert store.error_path(flaky).is_file()

    again = sweep_run(1)
    assert again.returncode == 0, again.stderr
    assert "2 of 2 runs stored, 0 failed" in again.stderr
    assert store.status() == {flaky: ("done", ""), fine: ("done", "")}
    assert not store.error_path(flaky).exists()
    attempts = (faults / "attempts.log").read_text().splitlines()
    assert [a.split()[2] for a in attempts if a.startswith(flaky)] == [
        "raised",
        "raised",
        "computed",
    ]
    assert [a.split()[2] for a in attempts if a.startswith(fine)] == ["computed"]
    nothing_lost(store, fault_free, sweep)


def running_on(client: Any, key: str, besides: str | None = None, timeout: float = 120) -> str:
    """The address of the worker executing ``key`` (from the workers' own call stacks:
    executing, not queued), waiting until one other than ``besides`` does."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            stacks = client.call_stack(keys=[key])
        except Exception:  # the task is not submitted yet, or a worker has just died
            stacks = {}
        where = [w for w, keys in stacks.items() if key in keys and w != besides]
        if where:
            return str(where[0])
        assert time.monotonic() < deadline, f"{key} did not run (besides on {besides})"
        time.sleep(0.1)


def test_a_run_whose_workers_die_moves_then_fails_as_worker_died(tmp_path: Path) -> None:
    """Dask's ``allowed-failures`` set to 1: the worker running the run is killed, the run
    goes on another worker; that one killed too, the run has killed one worker more than
    allowed and is recorded as failed, "worker died", and ``sweep run`` exits 1."""
    cluster = DaskCluster(
        tmp_path, workers=2, env={"DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "1"}
    )
    try:
        (tmp_path / "scene.toml").write_text(LONG)
        sweep = tmp_path / "sweep.toml"
        sweep.write_text('scene = "scene.toml"\n[grid]\nseed = [1]\n')
        (run,) = plan_sweep(load_sweep(sweep)).runs
        key = f"sandpic-run-{run.id}"
        store = Store(tmp_path / "out")
        process = start_sweep(sweep, store.root, cluster.address)
        from distributed import Client

        with Client(cluster.address, timeout=30) as client:
            names = {a: w["name"] for a, w in client.scheduler_info()["workers"].items()}
            first = running_on(client, key)
            cluster.workers[int(names[first][1:])].kill()
            second = running_on(client, key, besides=first)
            assert second != first and second in names
            cluster.workers[int(names[second][1:])].kill()
        _, err = process.communicate(timeout=300)
    finally:
        cluster.close()
    assert process.returncode == 1, err
    assert "0 of 1 runs stored, 1 failed" in err
    assert store.status()[run.id] == (
        "failed",
        "worker died: 2 workers died running it "
        "(Dask's distributed.scheduler.allowed-failures is 1)",
    )
    assert sorted(p.name for p in store.runs.iterdir()) == [f"{run.id}.error.json"]


def live_processes_in_group(pgid: int) -> list[psutil.Process]:
    """Processes of the process group ``pgid`` that are still running (not zombies)."""
    out = []
    for p in psutil.process_iter():
        try:
            if os.getpgid(p.pid) == pgid and p.status() != psutil.STATUS_ZOMBIE:
                out.append(p)
        except (ProcessLookupError, psutil.NoSuchProcess):
            continue
    return out


def test_ctrl_c_during_a_sweep_then_resume(
    sweep: Path, tmp_path: Path, fault_free: Callable[[str, str], Path]
) -> None:
    """Ctrl-C (SIGINT to the job's whole process group, as a terminal sends it) during
    ``sweep run`` on its embedded cluster: exit 130, "sandpic: interrupted" last, no worker
    left running; every visible file whole (the run files, the plan, and the dataset laid
    out on the way out with only whole runs done); a second ``sweep run`` keeps what was
    stored, runs the rest and leaves no temporary file."""
    store = Store(tmp_path / "out")
    process = start_sweep(sweep, store.root, None, session=True)
    wait_for_runs(store, 1)
    os.killpg(process.pid, signal.SIGINT)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 130, err
    assert err.rstrip().endswith("sandpic: interrupted")
    deadline = time.monotonic() + 60
    while live_processes_in_group(process.pid):
        assert time.monotonic() < deadline, live_processes_in_group(process.pid)
        time.sleep(0.2)

    assert every_visible_file_is_whole(store)
    stored = {p.stem for p in store.runs.glob("*.h5")}
    assert 1 <= len(stored) < 6
    assert len(json.loads(store.plan_file.read_text())["runs"]) == 6
    with xr.open_dataset(store.dataset, engine="h5netcdf") as ds:
        done = set(ds.run_id.values[ds.status.values == "done"].tolist())
    assert done and done <= stored

    before = {p.name: p.stat().st_mtime_ns for p in store.runs.glob("*.h5")}
    again = sandpic("sweep", "run", sweep, "--out", store.root, "--workers", "2", cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    assert f"{len(before)} of 6 runs already stored; {6 - len(before)} to run" in again.stderr
    status = store.status()
    assert {s for s, _ in status.values()} == {"done"}
    after = {p.name: p.stat().st_mtime_ns for p in store.runs.glob("*.h5")}
    assert {k: v for k, v in after.items() if k in before} == before
    assert sorted(p.name for p in store.runs.iterdir()) == sorted(f"{i}.h5" for i in status)
    nothing_lost(store, fault_free, sweep)


def test_the_scheduler_killed_mid_sweep_then_a_new_one(
    sweep: Path, tmp_path: Path, fault_free: Callable[[str, str], Path]
) -> None:
    """The sweep ends with one line that says what is stored and how to go on, exit status
    3; every stored run is kept, and a rerun against a new scheduler runs only the rest."""
    store = Store(tmp_path / "out")
    (tmp_path / "first").mkdir()
    first = DaskCluster(tmp_path / "first", workers=2)
    try:
        process = start_sweep(sweep, store.root, first.address)
        wait_for_runs(store, 2)
        first.scheduler.send_signal(signal.SIGKILL)
        _, err = process.communicate(timeout=300)
    finally:
        first.close()  # the workers, which outlive their scheduler for a while
    assert process.returncode == 3, err
    line = err.strip()
    assert "\n" not in line and "Traceback" not in err, err
    assert line.startswith(f"sandpic: error: {sweep}: lost the scheduler at tcp://")
    assert "runs stored in" in line and "run the same command again" in line
    settle(store)
    assert every_visible_file_is_whole(store)
    kept = {p.name: p.stat().st_mtime_ns for p in store.runs.glob("*.h5")}
    assert 2 <= len(kept) < 6
    (tmp_path / "second").mkdir()
    second = DaskCluster(tmp_path / "second", workers=2)
    try:
        rerun = start_sweep(sweep, store.root, second.address)
        _, err = rerun.communicate(timeout=600)
    finally:
        second.close()
    assert rerun.returncode == 0, err
    assert {s for s, _ in store.status().values()} == {"done"} and len(store.status()) == 6
    assert {p: store.runs.joinpath(p).stat().st_mtime_ns for p in kept} == kept  # not redone
    nothing_lost(store, fault_free, sweep)


@pytest.fixture
def small_disk(tmp_path: Path) -> Iterator[Path]:
    """A 12 MiB tmpfs, mounted for the test (as root, as ./test runs in CI)."""
    if os.geteuid() != 0:
        pytest.fail("a disk to fill needs root to mount a tmpfs (./test runs as root in CI)")
    disk = tmp_path / "disk"
    disk.mkdir()
    subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=12m", "sandpic-test", str(disk)], check=True
    )
    yield disk
    subprocess.run(["umount", "-l", str(disk)], check=True)


def fill(disk: Path) -> Path:
    """Write a file on ``disk`` until it is full; returns it."""
    filler = disk / "filler"
    with filler.open("wb") as f:
        with contextlib.suppress(OSError):
            while True:
                f.write(b"\0" * (1 << 20))
                f.flush()
    return filler


def test_the_disk_filled_mid_sweep_then_room_made(
    small_disk: Path, sweep: Path, tmp_path: Path, fault_free: Callable[[str, str], Path]
) -> None:
    """The sweep stops in one line of its own, exit status 4: the runs stored are kept and
    whole, none is left half-written under its name; ``sweep consolidate`` on the full disk
    says so in one line too, exit status 4, the dataset as it was; a rerun once there is
    room runs only the rest; the dataset is rebuilt from the run files."""
    sweep.write_text(seeds(12))
    store = Store(small_disk / "out")
    process = start_sweep(sweep, store.root, None)
    wait_for_runs(store, 2)
    filler = fill(small_disk)
    _, err = process.communicate(timeout=300)
    assert process.returncode == 4, err
    line = err.strip()  # the workers' logs and h5py's tracebacks of the failed writes too
    assert "\n" not in line and line.startswith(f"sandpic: error: {sweep}: "), err
    assert f"the disk of {store.root} is full" in line and "run the same command again" in line
    assert every_visible_file_is_whole(store)
    kept = {p.name: p.stat().st_mtime_ns for p in store.runs.glob("*.h5")}
    assert 2 <= len(kept) < 12 and not list(store.runs.glob(".*.tmp"))
    if store.dataset.exists():
        with xr.open_dataset(store.dataset, engine="h5netcdf") as ds:
            ds.load()
    before = store.dataset.read_bytes() if store.dataset.exists() else None
    fill(small_disk)  # what the sweep removed on its way out taken up again
    full = sandpic("sweep", "consolidate", str(store.root), cwd=tmp_path)
    assert full.returncode == 4 and "Traceback" not in full.stderr, full.stderr
    line = full.stderr.strip()
    assert "\n" not in line and line.startswith(f"sandpic: error: {store.dataset}: "), line
    assert "the disk is full" in line and "the one before is kept whole" in line
    assert (store.dataset.read_bytes() if store.dataset.exists() else None) == before
    assert not list(store.root.rglob(".*.tmp"))
    filler.unlink()
    rerun = start_sweep(sweep, store.root, None)
    _, err = rerun.communicate(timeout=600)
    assert rerun.returncode == 0, err
    assert len(store.status()) == 12 and {s for s, _ in store.status().values()} == {"done"}
    assert {p: store.runs.joinpath(p).stat().st_mtime_ns for p in kept} == kept
    nothing_lost(store, fault_free, sweep)
    rebuilt = sandpic("sweep", "consolidate", str(store.root), cwd=tmp_path)
    assert rebuilt.returncode == 0, rebuilt.stderr
    nothing_lost(store, fault_free, sweep)


#: Run in a process of its own on a disk (``argv[2]``): the sweep ``argv[1]``'s first run
#: stored, then its second run's file and the dataset each written on the disk filled
#: but for a page; prints the errno of each failed write, once what is left of them is
#: collected.
FULL_WRITES = """
import gc, json, os, sys
from pathlib import Path
from sandpic.sweep.plan import plan_sweep
from sandpic.sweep.spec import load_sweep
from sandpic.sweep.store import Store
from sandpic.sweep.task import compute
from tests.cluster.test_faults import fill

plan = plan_sweep(load_sweep(Path(sys.argv[1])))
first, second = (compute(str(r.scene.source), r.values, r.id) for r in plan.runs)
store = Store(Path(sys.argv[2]) / "out")
store.write_plan(plan)
store.write_run(first)
filler = fill(Path(sys.argv[2]))
failed = []
for write in (lambda: store.write_run(second), store.write_dataset):
    os.truncate(filler, filler.stat().st_size - 4096)  # room for a page of a file
    try:
        write()
    except OSError as exc:
        failed.append(exc.errno)
    fill(Path(sys.argv[2]))
gc.collect()
print(json.dumps(failed))
"""


def test_a_write_on_a_full_disk_fails_as_an_oserror_and_the_process_lives(
    small_disk: Path, sweep: Path
) -> None:
    """A run file and the dataset written on a full disk: each write fails as an OSError
    with errno ENOSPC and leaves no file behind, and the process that wrote them goes on
    (where HDF5 writes to the disk itself, its failed write crashes the process, a
    segmentation fault, once the file's objects are collected)."""
    sweep.write_text(seeds(2))
    done = subprocess.run(
        [sys.executable, "-c", FULL_WRITES, str(sweep), str(small_disk)],
        capture_output=True,
        text=True,
        cwd=Path(__file__).parents[2],
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout) == [28, 28], done.stderr
    store = Store(small_disk / "out")
    assert len(list(store.runs.glob("*.h5"))) == 1 and not list(store.root.rglob(".*.tmp"))
    assert not store.dataset.exists()
