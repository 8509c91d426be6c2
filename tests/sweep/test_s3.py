"""A real S3-compatible server on 127.0.0.1: moto's (``moto_server``, from the package
index), reached through s3fs by ``sandpic sweep run --out s3://...`` as any S3 service
would be (credentials and endpoint from the environment); the sweep's process killed
mid-sweep and resumed from another, empty, local copy."""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import xarray as xr

from tests.cluster.test_faults import SCENE, SWEEP
from tests.helpers import same_as_fault_free, sandpic
from tests.s3server import BUCKET, Relay, bucket, objects


def test_a_sweep_into_s3_killed_and_resumed_from_an_empty_copy(
    s3: dict[str, str], tmp_path: Path
) -> None:
    # Runs of about 2 s: once two are stored, the four left need at least two run times
    # more, so the kill below finds the sweep mid-way however fast the bucket is listed.
    (tmp_path / "scene.toml").write_text(SCENE + "substeps = 20\n")
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(SWEEP)
    url = f"s3://{BUCKET}/six"
    command = [sys.executable, "-m", "sandpic", "sweep", "run", str(sweep), "--out", url]
    first = subprocess.Popen(
        [*command, "--workers", "2", "-q"],
        cwd=tmp_path,
        env=s3,
        start_new_session=True,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 300
    while sum(name.startswith("runs/") for name in objects(s3, "six")) < 2:
        assert first.poll() is None, first.communicate()[1]
        assert time.monotonic() < deadline, "no run reached the bucket"
        time.sleep(0.3)
    os.killpg(first.pid, signal.SIGKILL)  # the sweep's process and its workers
    first.communicate(timeout=60)
    stored = [n for n in objects(s3, "six") if n.startswith("runs/")]
    assert 2 <= len(stored) < 6 and "plan.json" in objects(s3, "six")

    elsewhere = {**s3, "SANDPIC_CACHE": str(tmp_path / "cache-2")}  # another machine's copy
    again = sandpic(
        "sweep", "run", sweep, "--out", url, "--workers", "2", cwd=tmp_path, env=elsewhere
    )
    assert again.returncode == 0, again.stderr
    assert f"{len(stored)} of 6 runs already stored; {6 - len(stored)} to run" in again.stderr
    names = objects(s3, "six")
    runs = [n for n in names if n.startswith("runs/")]
    assert len(runs) == 6 and all(n.endswith(".h5") for n in runs)  # no failure records
    assert {"plan.json", "sweep.h5", "delivery.json"} <= set(names)

    copy = tmp_path / "sweep.h5"
    bucket(s3).get_file(f"{BUCKET}/six/sweep.h5", str(copy))  # type: ignore[attr-defined]
    with xr.open_dataset(copy, engine="h5netcdf") as ds:
        assert (ds.status == "done").all() and ds.image.values.any()
    status = sandpic(
        "sweep", "status", url, cwd=tmp_path, env={**s3, "SANDPIC_CACHE": str(tmp_path / "c3")}
    )
    assert "6 runs: 6 done, 0 failed, 0 corrupt, 0 missing" in status.stdout, status.stderr


#: The scene of the tests below: runs of about 2 s (:data:`SCENE` at 20 substeps).
SLOW = SCENE + "substeps = 20\n"


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The sweep of :data:`SLOW` that met no fault, into a local folder."""
    folder = tmp_path_factory.mktemp("reference")
    (folder / "scene.toml").write_text(SLOW)
    (folder / "sweep.toml").write_text(SWEEP)
    done = sandpic("sweep", "run", "sweep.toml", "--out", "out", "--workers", "2", cwd=folder)
    assert done.returncode == 0, done.stderr
    return folder / "out"


def bucket_files(env: dict[str, str], prefix: str) -> dict[str, bytes]:
    """Every file under ``prefix`` in the bucket, by name, with its bytes."""
    fs = bucket(env)
    return {name: fs.cat_file(f"{BUCKET}/{prefix}/{name}") for name in objects(env, prefix)}  # type: ignore[attr-defined]


def copy_files(folder: Path) -> dict[str, bytes]:
    """The run files of a local copy, by name (``runs/<id>.h5``), with their bytes."""
    return {f"runs/{p.name}": p.read_bytes() for p in (folder / "runs").glob("*.h5")}


def digests(files: dict[str, bytes]) -> dict[str, str]:
    """Each file's SHA-256, by name."""
    return {name: hashlib.sha256(data).hexdigest() for name, data in files.items()}


def test_the_url_gone_mid_sweep_then_back(
    s3: dict[str, str], relay: Relay, tmp_path: Path, reference: Path
) -> None:
    """The S3 service goes out of reach once two runs are in the bucket (its relay
    stopped): the sweep goes on into the local copy and ends in one line, exit status 5;
    once the service is back, the same command sends what the bucket lacks and runs
    nothing; the bucket then holds what the fault-free sweep stored."""
    (tmp_path / "scene.toml").write_text(SLOW)
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(SWEEP)
    url = f"s3://{BUCKET}/gone"
    env = {**s3, "AWS_ENDPOINT_URL": relay.endpoint}  # the sweep reaches S3 through the relay
    command = [sys.executable, "-m", "sandpic", "sweep", "run", str(sweep), "--out", url]
    first = subprocess.Popen(
        [*command, "--workers", "2", "-q"], cwd=tmp_path, env=env, stderr=subprocess.PIPE, text=True
    )
    deadline = time.monotonic() + 300
    while sum(name.startswith("runs/") for name in objects(s3, "gone")) < 2:
        assert first.poll() is None, first.communicate()[1]
        assert time.monotonic() < deadline, "no run reached the bucket"
        time.sleep(0.3)
    relay.stop()
    _, err = first.communicate(timeout=300)
    assert first.returncode == 5, err
    line = err.strip()
    assert "\n" not in line and line.startswith(f"sandpic: error: {sweep}: lost {url} mid-sweep")
    assert "6 of 6 runs stored in its local copy" in line and "run the same command again" in line
    sent = [n for n in objects(s3, "gone") if n.startswith("runs/")]
    (copy,) = (tmp_path / "cache-1").iterdir()  # the local copy of the URL
    kept = {p.name: p.stat().st_mtime_ns for p in (copy / "runs").glob("*.h5")}
    assert len(kept) == 6 and 2 <= len(sent) < 6, (kept, sent)
    assert f"{6 - len(sent)} of them not sent there yet" in line

    relay.start()
    again = sandpic("sweep", "run", sweep, "--out", url, "--workers", "2", cwd=tmp_path, env=env)
    assert again.returncode == 0, again.stderr
    assert "6 of 6 runs already stored; 0 to run" in again.stderr
    assert {p.name: p.stat().st_mtime_ns for p in (copy / "runs").glob("*.h5")} == kept
    there = bucket_files(s3, "gone")
    assert {"plan.json", "sweep.h5", "delivery.json"} <= set(there)
    runs = {n: data for n, data in there.items() if n.startswith("runs/")}
    assert digests(runs) == digests(copy_files(copy))  # every run in the bucket, as the copy has it
    (tmp_path / "sweep.h5").write_bytes(there["sweep.h5"])
    same_as_fault_free(
        {n.removeprefix("runs/"): d for n, d in runs.items()}, tmp_path / "sweep.h5", reference
    )


def test_two_machines_resume_one_url_at_once(
    s3: dict[str, str], tmp_path: Path, reference: Path
) -> None:
    """A sweep into the bucket killed once two runs are there; then two machines (two
    processes, each with a local copy of its own) resume it at once: each runs what it
    found missing, and where both ran a run, the file stored first is the one kept. The
    bucket holds every run once, both copies hold each run as the bucket does, and every
    dataset (the bucket's, each copy's) is that of the fault-free sweep, with the timings
    of the run files in the bucket."""
    (tmp_path / "scene.toml").write_text(SLOW)
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(SWEEP)
    url = f"s3://{BUCKET}/both"
    command = [sys.executable, "-m", "sandpic", "sweep", "run", str(sweep), "--out", url, "-q"]
    first = subprocess.Popen(
        [*command, "--workers", "1"], cwd=tmp_path, env=s3, start_new_session=True
    )
    deadline = time.monotonic() + 300
    while sum(name.startswith("runs/") for name in objects(s3, "both")) < 2:
        assert first.poll() is None and time.monotonic() < deadline, "no run reached the bucket"
        time.sleep(0.3)
    os.killpg(first.pid, signal.SIGKILL)  # the sweep's process and its worker
    first.wait(timeout=60)
    assert 2 <= sum(name.startswith("runs/") for name in objects(s3, "both")) < 6

    machines = [
        subprocess.Popen(
            [*command, "--workers", "1"],
            cwd=tmp_path,
            env={**s3, "SANDPIC_CACHE": str(tmp_path / f"machine-{i}")},
            stderr=subprocess.PIPE,
            text=True,
        )
        for i in (1, 2)
    ]
    for machine in machines:
        _, err = machine.communicate(timeout=600)
        assert machine.returncode == 0, err
    there = bucket_files(s3, "both")
    runs = {n: data for n, data in there.items() if n.startswith("runs/")}
    assert len(runs) == 6 and all(n.endswith(".h5") for n in runs)  # no failure records
    by_id = {n.removeprefix("runs/"): data for n, data in runs.items()}
    (tmp_path / "sweep.h5").write_bytes(there["sweep.h5"])
    same_as_fault_free(by_id, tmp_path / "sweep.h5", reference)
    for i in (1, 2):
        (copy,) = (tmp_path / f"machine-{i}").iterdir()
        assert digests(copy_files(copy)) == digests(runs), i  # each run as the bucket holds it
        same_as_fault_free(by_id, copy / "sweep.h5", reference)
