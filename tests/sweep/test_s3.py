"""A real S3-compatible server on 127.0.0.1: moto's (``moto_server``, from the package
index), reached through s3fs by ``sandpic sweep run --out s3://...`` as any S3 service
would be (credentials and endpoint from the environment); the sweep's process killed
mid-sweep and resumed from another, empty, local copy."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import xarray as xr

from tests.cluster.test_faults import SCENE, SWEEP
from tests.helpers import sandpic
from tests.s3server import BUCKET, bucket, objects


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
