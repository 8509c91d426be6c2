"""``sandpic.plan_sweep`` and ``sandpic.run_sweep`` against the command line: the same runs
and the same dataset, on a ``LocalCluster`` the test made and on ``cluster/local.sh``'s
scheduler, with real worker processes and real HDF5 files; bad input refused with the
command line's one line."""

from __future__ import annotations

import json
import threading
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from distributed import Client, LocalCluster

import sandpic
from sandpic.sweep.runner import SchedulerLost
from sandpic.sweep.store import METRICS, Store
from tests.cluster.test_faults import SCENE, SWEEP, DaskCluster, wait_for_runs
from tests.cluster.test_local import LocalSh
from tests.helpers import TIMINGS
from tests.helpers import sandpic as command
from tests.sweep.conftest import TINY


@pytest.fixture(scope="module")
def cluster() -> Iterator[LocalCluster]:
    """A LocalCluster of two single-threaded worker processes, made here."""
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=None,
    ) as made:  # fmt: skip
        yield made


def same_dataset(a: xr.Dataset, b: xr.Dataset) -> None:
    """The same runs at the same places, with the same pictures, surfaces and counts."""
    assert a.sizes == b.sizes
    for name in ["run_id", "status", "error", "model", "image", "surface", *METRICS]:
        if name in TIMINGS:
            continue
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
    for coord in a.coords:
        np.testing.assert_array_equal(a[coord].values, b[coord].values, err_msg=str(coord))


def test_the_api_and_the_command_line_give_the_same_sweep(
    sweep_file: Path, tmp_path: Path, cluster: LocalCluster, capsys: pytest.CaptureFixture[str]
) -> None:
    plan = sandpic.plan_sweep(sweep_file)
    listed = command("sweep", "plan", sweep_file, cwd=tmp_path)
    assert listed.returncode == 0, listed.stderr
    ids = [line.split()[0] for line in listed.stdout.splitlines()[1:-1]]
    assert plan.ids == ids and len(plan) == 4
    assert plan.summary() == listed.stdout.splitlines()[-1]
    assert all(f"<td>{i}</td>" in plan._repr_html_() for i in ids)

    done = command("sweep", "run", sweep_file, "--out", tmp_path / "cli", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    with Client(cluster) as client:
        ds = sandpic.run_sweep(plan, out=tmp_path / "api", client=client)
        assert client.status == "running"  # the caller's client is left open
        first = {p: p.stat().st_mtime_ns for p in (tmp_path / "api" / "runs").glob("*.h5")}
        again = sandpic.run_sweep(sweep_file, out=tmp_path / "api", client=client)
    assert "4 of 4 runs already stored; 0 to run" in capsys.readouterr().err  # resumed
    assert {p: p.stat().st_mtime_ns for p in first} == first and len(first) == 4
    cli = sandpic.open_results(tmp_path / "cli")
    assert isinstance(ds.image.data, type(cli.image.data))  # lazily, as dask arrays
    same_dataset(ds, cli)
    same_dataset(again, cli)
    assert sorted(ds.run_id.values.ravel()) == sorted(ids)


def test_a_sweep_given_as_a_dict_runs_as_its_file_would(
    sweep_file: Path, tmp_path: Path, cluster: LocalCluster
) -> None:
    tables = {"scene": str(sweep_file.parent / "tiny.toml"), "grid": {"seed": [1, 2]}}
    plan = sandpic.plan_sweep(tables, **{"physics.friction": 0.9})
    from_file = sandpic.plan_sweep(sweep_file)
    assert plan.ids == [r.id for r in from_file.runs if r.values["physics.friction"] == 0.9]
    with Client(cluster) as client:
        ds = sandpic.run_sweep(plan, out=tmp_path / "dict", client=client, progress=False)
    written = tmp_path / "dict" / "sweep.toml"
    assert sandpic.plan_sweep(written).ids == plan.ids  # the folder records a sweep file
    assert list(ds.status.values) == ["done", "done"]
    with pytest.raises(sandpic.SceneError, match="a sweep given as a dict or with values set"):
        sandpic.run_sweep(plan)
    with_set = sandpic.plan_sweep(sweep_file, **{"physics.restitution": 0.2})  # as tables
    assert with_set.path == sweep_file and with_set.tables is not None
    assert with_set.tables["set"] == {"physics.restitution": 0.2}
    assert with_set.tables["scene"] == str(sweep_file.parent / "tiny.toml")
    assert set(with_set.ids).isdisjoint(from_file.ids) and len(with_set) == len(from_file)


def test_a_dict_sweep_into_another_sweeps_folder_is_refused_and_left_alone(
    results: Store, tmp_path: Path
) -> None:
    before = sorted(p.name for p in results.root.iterdir())
    plan = sandpic.plan_sweep({"scene": str(tmp_path / "tiny.toml"), "grid": {"seed": [7, 8]}})
    with pytest.raises(sandpic.SceneError, match="--out: holds the results of another sweep"):
        sandpic.run_sweep(plan, out=results.root)
    assert sorted(p.name for p in results.root.iterdir()) == before  # no sweep.toml


@pytest.mark.parametrize(
    ("options", "flags"),
    [
        ({"workers": 0}, ["--workers", "0"]),
        ({"timeout": 0.0}, ["--timeout", "0"]),
        ({"memory_limit": -5.0}, ["--memory-limit", "-5"]),
        ({"retries": -1}, ["--retries", "-1"]),
        (
            {"workers": 2, "client": "tcp://127.0.0.1:9"},
            ["--workers", "2", "--scheduler", "tcp://127.0.0.1:9"],
        ),
    ],
)
def test_bad_options_raise_the_command_lines_line(
    sweep_file: Path, tmp_path: Path, options: dict[str, object], flags: list[str]
) -> None:
    out = tmp_path / "out"
    with pytest.raises(sandpic.SceneError) as raised:
        sandpic.run_sweep(sweep_file, out=out, **options)  # type: ignore[arg-type]
    done = command("sweep", "run", sweep_file, "--out", out, *flags, cwd=tmp_path)
    assert done.returncode == 2 and done.stderr == f"sandpic: error: {raised.value}\n"
    assert not out.exists()


def test_a_bad_sweep_raises_the_command_lines_line(sweep_file: Path, tmp_path: Path) -> None:
    sweep_file.write_text('scene = "tiny.toml"\n[grid]\n"physics.friction" = [0.2, -0.1]\n')
    with pytest.raises(sandpic.SceneError) as raised:
        sandpic.plan_sweep(sweep_file)
    done = command("sweep", "plan", sweep_file, cwd=tmp_path)
    assert done.returncode == 2 and done.stderr == f"sandpic: error: {raised.value}\n"
    with pytest.raises(sandpic.SceneError, match=r"grid\.physics\.friction: also in set"):
        sandpic.plan_sweep(sweep_file, **{"physics.friction": 0.3})


def test_run_sweep_on_the_scheduler_of_cluster_local_sh(tmp_path: Path) -> None:
    with LocalSh(tmp_path / "state") as cluster:
        port = cluster.port
        (tmp_path / "tiny.toml").write_text(TINY)
        (tmp_path / "s.toml").write_text('scene = "tiny.toml"\n[grid]\nseed = [1, 2]\n')
        with Client(f"tcp://127.0.0.1:{port}", timeout=30) as client:
            client.wait_for_workers(1, timeout=60)
            ds = sandpic.run_sweep(tmp_path / "s.toml", out=tmp_path / "r", client=client)
            workers = {w["name"] for w in client.scheduler_info()["workers"].values()}
        assert list(ds.status.values) == ["done", "done"] and workers == {"local-1"}
        delivery = json.loads((tmp_path / "r" / "delivery.json").read_text())
        assert delivery["written_by_workers"] == 2  # local.sh's worker shares the folder


def test_a_scheduler_lost_mid_sweep_raises_the_command_lines_sweep_error(tmp_path: Path) -> None:
    """The scheduler of the caller's client killed mid-sweep: a SweepError whose message is
    the command line's line (what is stored, how to go on), every stored run kept."""
    (tmp_path / "scene.toml").write_text(SCENE)
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(SWEEP)
    out = tmp_path / "out"
    (tmp_path / "cluster").mkdir()
    cluster = DaskCluster(tmp_path / "cluster", workers=2)
    killer = threading.Thread(
        target=lambda: (wait_for_runs(Store(out), 2), cluster.scheduler.send_signal(9))
    )
    try:
        # the client gives up reconnecting after its timeout: short, for a short test
        with Client(cluster.address, timeout=5) as client:
            killer.start()
            with pytest.raises(sandpic.SweepError) as raised:
                sandpic.run_sweep(sweep, out=out, client=client, progress=False)
            killer.join()
    finally:
        cluster.close()
    line = str(raised.value)
    assert isinstance(raised.value, SchedulerLost) and "\n" not in line
    assert line.startswith(f"{sweep}: lost the scheduler at {cluster.address} mid-sweep")
    assert "runs stored in" in line and "run the same command again" in line
    stored = Store(out).status()
    assert {s for s, _ in stored.values()} <= {"done", "missing"}
    assert sum(s == "done" for s, _ in stored.values()) >= 2
