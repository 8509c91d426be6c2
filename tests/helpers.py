"""Helpers shared by the test modules (importable: pytest puts the repository on the path)."""

from __future__ import annotations

import io
import subprocess
import sys
from pathlib import Path

import xarray as xr

#: Metrics that depend on the machine, not on the run.
TIMINGS = ["wall_time", "deposit_time", "peak_memory_mib"]


def sandpic(
    *args: str | Path, cwd: Path, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess[str]:
    """The ``sandpic`` command in a real subprocess (in ``env``, else this one's)."""
    return subprocess.run(
        [sys.executable, "-m", "sandpic", *map(str, args)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
    )


def assert_bad_input(done: subprocess.CompletedProcess[str], *fragments: str) -> None:
    """The command refused its input: exit status 2 and one line ``sandpic: error: ...``
    on standard error holding every fragment, no traceback, nothing on standard output."""
    assert done.returncode == 2, (done.returncode, done.stderr)
    assert done.stderr.startswith("sandpic: error: ") and done.stderr.count("\n") == 1, done.stderr
    assert "Traceback" not in done.stderr and done.stdout == ""
    for fragment in fragments:
        assert fragment in done.stderr, (fragment, done.stderr)


def run_files(folder: Path) -> dict[str, bytes]:
    """The run files of a results folder, by name (``<id>.h5``), with their bytes."""
    return {p.name: p.read_bytes() for p in (folder / "runs").glob("*.h5")}


def same_as_fault_free(runs: dict[str, bytes], dataset: Path | None, reference: Path) -> None:
    """The run files ``runs`` (by name, their bytes) and the dataset at ``dataset`` hold
    what the sweep that met no fault stored in the results folder ``reference``: the same
    run ids, the same values but the machine's timings; the dataset's timings are those of
    the run files beside it. ``dataset`` None: the run files alone."""
    assert sorted(runs) == sorted(p.name for p in (reference / "runs").glob("*.h5"))
    for name, data in runs.items():
        with (
            xr.open_dataset(io.BytesIO(data), engine="h5netcdf") as ours,
            xr.open_dataset(reference / "runs" / name, engine="h5netcdf") as theirs,
        ):
            assert ours.drop_vars(TIMINGS).load().equals(theirs.drop_vars(TIMINGS).load()), name
    if dataset is None:
        return
    with (
        xr.open_dataset(dataset, engine="h5netcdf") as ours,
        xr.open_dataset(reference / "sweep.h5", engine="h5netcdf") as theirs,
    ):
        ours, theirs = ours.load(), theirs.load()
        assert ours.drop_vars(TIMINGS).equals(theirs.drop_vars(TIMINGS))
        for name, data in runs.items():
            with xr.open_dataset(io.BytesIO(data), engine="h5netcdf") as run:
                at = ours.run_id.values == name.removesuffix(".h5")
                for timing in TIMINGS:
                    assert ours[timing].values[at] == run[timing].values, (name, timing)
