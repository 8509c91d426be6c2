"""Results folders at fsspec URLs: fsspec's ``memory://`` filesystem (this process's, so
the sweep runs here, on a real scheduler with worker processes), and ``file://`` through
the command line, end to end."""

from __future__ import annotations

import shutil
from pathlib import Path

import fsspec
import pytest
import xarray as xr

from sandpic.sweep.browse import open_results, records
from sandpic.sweep.plan import plan_sweep
from sandpic.sweep.remote import cache_folder, open_store
from sandpic.sweep.runner import run_plan
from sandpic.sweep.spec import load_sweep
from sandpic.sweep.store import Store
from tests.helpers import sandpic


@pytest.fixture(autouse=True)
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """Local copies under the test's folder."""
    folder = tmp_path / "cache"
    monkeypatch.setenv("SANDPIC_CACHE", str(folder))
    return folder


@pytest.fixture
def memory() -> fsspec.AbstractFileSystem:
    fs = fsspec.filesystem("memory")
    yield fs
    fs.store.clear()
    fs.pseudo_dirs[:] = [""]


def at_url(fs: fsspec.AbstractFileSystem, root: str) -> dict[str, bytes]:
    """Every file under ``root``, by name relative to it, with its bytes."""
    return {p.removeprefix(root + "/"): fs.cat_file(p) for p in fs.find(root)}


def in_folder(folder: Path) -> dict[str, bytes]:
    return {
        p.relative_to(folder).as_posix(): p.read_bytes()
        for p in folder.rglob("*")
        if p.is_file() and not p.name.startswith(".")
    }


@pytest.mark.parametrize("ship", [False, True], ids=["written", "shipped"])
def test_a_sweep_into_a_url_stores_everything_there_and_resumes_from_it(
    sweep_file: Path, scheduler: str, memory: fsspec.AbstractFileSystem, ship: bool
) -> None:
    url = "memory://bucket/friction"
    plan = plan_sweep(load_sweep(sweep_file))
    store = open_store(url)
    assert store.root == cache_folder(url) and store.name == url
    outcome = run_plan(plan, store, scheduler=scheduler, ship=ship)
    assert (outcome.done, outcome.failed) == (4, 0)
    there = at_url(memory, "/bucket/friction")
    ids = sorted(r.id for r in plan.runs)
    assert sorted(there) == sorted(
        ["plan.json", "sweep.h5", "delivery.json", *(f"runs/{i}.h5" for i in ids)]
    )
    assert there == in_folder(store.root)  # the URL holds what the local copy holds
    delivery = store.read_delivery()
    assert delivery is not None and delivery["shipped_back"] == (4 if ship else 0)

    # another machine: no local copy; it is brought from the URL, and nothing is run again
    shutil.rmtree(store.root)
    again = open_store(url)
    assert {s for s, _ in again.status().values()} == {"done"}
    resumed = run_plan(plan, again, scheduler=scheduler)
    assert (resumed.done, resumed.skipped) == (0, 4)
    after = at_url(memory, "/bucket/friction")
    assert {k: v for k, v in after.items() if k.startswith("runs/")} == {
        k: v for k, v in there.items() if k.startswith("runs/")
    }

    # a run file lost at the URL is lost in the copy too, and is run again
    again.close()
    memory.rm_file(f"/bucket/friction/runs/{ids[0]}.h5")
    third = open_store(url)
    assert not third.run_path(ids[0]).exists()
    redone = run_plan(plan, third, scheduler=scheduler)
    assert (redone.done, redone.skipped) == (1, 3)
    assert memory.exists(f"/bucket/friction/runs/{ids[0]}.h5")

    third.close()
    rows = records(open_results(url))
    assert [row["status"] for row in rows[:]] == ["done"] * 4
    with xr.open_dataset(third.dataset, engine="h5netcdf") as ds:
        assert (ds.status == "done").all()


def test_failure_records_go_to_the_url_and_leave_it_when_the_run_is_stored(
    sweep_file: Path, scheduler: str, memory: fsspec.AbstractFileSystem
) -> None:
    url = "memory://bucket/failing"
    plan = plan_sweep(load_sweep(sweep_file))
    scene = sweep_file.parent / "tiny.toml"
    original = scene.read_text()
    scene.write_text(original.replace("width = 60", "width = 61"))  # inputs change after planning
    first = open_store(url)
    outcome = run_plan(plan, first, scheduler=scheduler, retries=0)
    first.close()
    assert outcome.failed == 4
    errors = [p for p in memory.find("/bucket/failing") if p.endswith(".error.json")]
    assert len(errors) == 4 and b"inputs changed since planning" in memory.cat_file(errors[0])

    scene.write_text(original)
    retried = run_plan(plan_sweep(load_sweep(sweep_file)), open_store(url), scheduler=scheduler)
    assert (retried.done, retried.failed) == (4, 0)
    assert not [p for p in memory.find("/bucket/failing") if p.endswith(".error.json")]


def test_the_command_line_takes_a_file_url_end_to_end(sweep_file: Path, tmp_path: Path) -> None:
    remote = tmp_path / "remote" / "friction"
    url = remote.as_uri()
    done = sandpic("sweep", "run", sweep_file, "--out", url, "--workers", "2", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert f"{url}: 4 of 4 runs stored, 0 failed; dataset {url}/sweep.h5" in done.stderr
    assert sorted(in_folder(remote)) == sorted(in_folder(cache_folder(url)))
    assert len(list((remote / "runs").glob("*.h5"))) == 4
    assert not list(remote.rglob(".*"))  # no temporary files left there
    assert Store(remote).status() == Store(cache_folder(url)).status()

    shutil.rmtree(cache_folder(url))
    status = sandpic("sweep", "status", url, cwd=tmp_path)
    assert status.returncode == 0, status.stderr
    assert "4 runs: 4 done, 0 failed, 0 corrupt, 0 missing" in status.stdout
    browse = sandpic("browse", url, "--sort", "seed", cwd=tmp_path)
    assert browse.returncode == 0 and browse.stdout.count("done") == 4, browse.stderr
    again = sandpic("sweep", "run", sweep_file, "--out", url, "--workers", "2", cwd=tmp_path)
    assert again.returncode == 0 and "4 of 4 runs already stored" in again.stderr


def test_a_copy_changed_after_its_last_update_is_kept_and_sent_by_the_next_sweep(
    sweep_file: Path, scheduler: str, memory: fsspec.AbstractFileSystem
) -> None:
    """A write to the copy that never reached the URL (its process killed before, or the
    URL out of reach) is kept by the next update, and sent by the next sweep's; where the
    URL's file changed since too (another machine's), the URL's is taken."""
    url = "memory://bucket/stale"
    store = open_store(url)
    run_plan(plan_sweep(load_sweep(sweep_file)), store, scheduler=scheduler)
    store.close()
    there = memory.cat_file("/bucket/stale/sweep.h5")
    store.dataset.write_bytes(b"a dataset that was never sent")
    open_store(url).close()  # a reader's update: kept, not sent
    assert store.dataset.read_bytes() == b"a dataset that was never sent"
    assert memory.cat_file("/bucket/stale/sweep.h5") == there
    open_store(url, sweep=True).close()
    assert memory.cat_file("/bucket/stale/sweep.h5") == b"a dataset that was never sent"

    store.plan_file.write_bytes(b"never sent")
    memory.pipe_file("/bucket/stale/plan.json", b"changed there")
    open_store(url, sweep=True).close()
    assert store.plan_file.read_bytes() == b"changed there"
    assert memory.cat_file("/bucket/stale/plan.json") == b"changed there"


def test_a_copy_in_use_is_not_updated_under_its_user(
    sweep_file: Path, scheduler: str, memory: fsspec.AbstractFileSystem
) -> None:
    """While a process uses the copy (a sweep, whose workers write run files into it
    before they are sent on), another one reads it as it is and removes nothing."""
    url = "memory://bucket/busy"
    store = open_store(url)
    run_plan(plan_sweep(load_sweep(sweep_file)), store, scheduler=scheduler)
    run_id = next(iter(store.status()))
    unsent = store.runs / f"{'0' * 16}.h5"  # a file there that the URL does not have yet
    unsent.write_bytes(store.run_path(run_id).read_bytes())
    reader = open_store(url)
    assert unsent.exists() and reader.status() == store.status()
    reader.close()
    store.close()
    open_store(url).close()  # nobody uses it now: brought up to date, the file kept
    assert unsent.exists() and not memory.exists(f"/bucket/busy/runs/{unsent.name}")
    open_store(url, sweep=True).close()  # a sweep's: sent
    assert memory.cat_file(f"/bucket/busy/runs/{unsent.name}") == unsent.read_bytes()


def test_a_run_file_the_sweep_does_not_see_is_not_counted_stored(tmp_path: Path) -> None:
    """A worker that saw the probe file but wrote where this process does not see (its
    report is of a file that is not here, or not that file): receive refuses it."""
    from sandpic.scene_file import resolve_scene
    from sandpic.sweep.plan import run_id
    from sandpic.sweep.task import compute
    from tests.sweep.conftest import TINY

    (tmp_path / "tiny.toml").write_text(TINY)
    scene = tmp_path / "tiny.toml"
    ds = compute(str(scene), {}, run_id(resolve_scene(scene, {})))
    theirs, ours = Store(tmp_path / "theirs"), Store(tmp_path / "ours")
    report = theirs.report(ds, theirs.write_run(ds))
    assert ours.receive(report) is None  # no such file here
    ours.write_run(ds)
    assert ours.receive(report) is None  # a file of that name, but another one
    assert theirs.receive(report) == report


@pytest.mark.parametrize(
    ("url", "says"),
    [
        ("nosuchprotocol://bucket/x", "nosuchprotocol://bucket/x: cannot open: "),
        ("memory://bucket/none", "memory://bucket/none: not a sweep results folder (no plan.json)"),
    ],
)
def test_a_url_that_is_not_a_results_folder_is_one_line(
    url: str, says: str, tmp_path: Path
) -> None:
    done = sandpic("sweep", "status", url, cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and says in done.stderr, done.stderr
