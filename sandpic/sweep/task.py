"""What a Dask worker does for one run: resolve its scene, simulate, measure, store.

:func:`compute` makes the run's :class:`xarray.Dataset` (the layout of
:mod:`sandpic.sweep.store`); :func:`execute`, the task, also makes it the run's file.
A worker that shares the results folder with the process running the sweep (it finds
that process's probe file there, :func:`sees`, and can write the folder) writes the file
itself, under a temporary name of its own, renamed when complete, and returns only a
small report: run files are then written in parallel on the workers, where the process
running the sweep measured 0.1 s of its CPU per 56,000-grain run when it made them
itself (a third of a short run's time, taken from the workers on a 2-core machine). A
worker that does not share it makes the file in memory and returns it whole
(:class:`~sandpic.sweep.store.Shipped`), for the process running the sweep to store.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import threading
import time
from datetime import UTC, datetime
from functools import cache
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import psutil
import xarray as xr

from sandpic.pipeline import run_scene
from sandpic.scene import scene_tree
from sandpic.scene_file import resolve_scene
from sandpic.sweep.allocator import unpin
from sandpic.sweep.plan import file_digest, run_id
from sandpic.sweep.store import Shipped, Store, Stored, describe, ship
from sandpic.version import PACKAGE, __version__

__all__ = ["LIBRARIES", "compute", "execute", "provenance", "sees"]

#: Libraries whose versions every run records.
LIBRARIES = (
    "numpy",
    "scipy",
    "pymunk",
    "pillow",
    "xarray",
    "h5netcdf",
    "h5py",
    "dask",
    "distributed",
)


def execute(
    results: str,
    scene_path: str,
    values: dict[str, Any],
    expected_id: str,
    *,
    timeout: float | None = None,
    memory_mib: float | None = None,
    keep: str = "grains",
    probe: str | None = None,
) -> Stored | Shipped:
    """The task of one run: compute it, keeping what ``keep`` says
    (:data:`~sandpic.sweep.spec.KEEP`), and store it in the results folder ``results``;
    returns its report (:class:`~sandpic.sweep.store.Stored`: the summary and a small
    picture, not the run). With ``probe``, the token of the sweep's probe file: if this
    worker does not see that file (:func:`sees`), the run file is returned whole instead
    (:class:`~sandpic.sweep.store.Shipped`). With a ``timeout`` or ``memory_mib``, the run
    has a process of its own that enforces them (:mod:`sandpic.sweep.limits`)."""
    args = (results, scene_path, values, expected_id, keep, probe)
    if timeout is None and memory_mib is None:
        return _store(*args)
    from sandpic.sweep.limits import run_limited

    done: Stored | Shipped = run_limited(_store, args, timeout=timeout, memory_mib=memory_mib)
    return done


def _store(
    results: str,
    scene_path: str,
    values: dict[str, Any],
    expected_id: str,
    keep: str,
    probe: str | None,
) -> Stored | Shipped:
    ds = compute(scene_path, values, expected_id, keep=keep)
    if probe is not None and not sees(results, probe):
        return ship(ds)
    store = Store(results)
    return store.report(ds, store.write_run(ds))


@cache
def sees(results: str, token: str) -> bool:
    """Whether this process shares the results folder ``results`` with the process
    running the sweep whose probe file holds ``token`` (:meth:`Store.open_probe`): it
    finds that file with that token in it, and can write the runs folder. A folder of the
    same path on another machine has no such file."""
    store = Store(results)
    try:
        found = store.probe_path(token).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return False
    return found == token and os.access(store.runs, os.W_OK | os.X_OK)


#: The variables of a run's grain states, kept with ``keep = "grains"``.
GRAIN_VARIABLES = (
    "grain_x",
    "grain_y",
    "grain_class",
    "grain_colour",
    "grain_layer",
    "release_index",
)


def compute(
    scene_path: str, values: dict[str, Any], expected_id: str, *, keep: str = "grains"
) -> xr.Dataset:
    """Run one point of a sweep and return its dataset, less what ``keep`` leaves out:
    ``image`` keeps the picture, the metrics and the provenance (and any frames);
    ``surface`` also the pile surface; ``grains`` also every grain's state.

    The scene is resolved again here from the base scene file and the run's values, and
    its id checked against the plan's: a run whose inputs changed since planning fails
    rather than being stored under the wrong id.
    """
    unpin()  # a worker's allocator, as a process alone has it (sandpic.sweep.allocator)
    path = Path(scene_path)
    scene = resolve_scene(path, values, label=f"{path} (run {expected_id})")
    actual = run_id(scene)
    if actual != expected_id:
        raise RuntimeError(
            f"run {expected_id}: its inputs changed since planning (now {actual}); plan again"
        )
    start = datetime.now(UTC)
    with _PeakMemory() as memory:
        t0 = time.perf_counter()
        result = run_scene(scene)
        wall = time.perf_counter() - t0
    end = datetime.now(UTC)
    d, g = result.deposit, result.grains
    flips = result.flips
    height, width = result.picture.shape[:2]
    ds = xr.Dataset(
        {
            "image": (("y", "x", "rgb"), result.picture),
            "grain_x": ("grain", d.x),
            "grain_y": ("grain", d.y),
            "grain_class": ("grain", g.cls),
            "grain_colour": ("grain", g.colour),
            "grain_layer": ("grain", d.layer),
            "release_index": ("grain", d.release_index.astype(np.int32)),
            "surface": ("column", d.surface),
            "wall_time": ((), wall),
            "deposit_time": ((), sum(f.deposit.wall_time for f in flips)),
            "steps": ((), np.int64(sum(f.deposit.steps for f in flips))),
            "body_steps": ((), np.int64(sum(f.deposit.body_steps for f in flips))),
            "grains": ((), np.int64(len(g))),
            "peak_memory_mib": ((), memory.peak / 2**20),
        },
        coords={"y": np.arange(height), "x": np.arange(width), "rgb": ["r", "g", "b"]},
        attrs={
            "run_id": expected_id,
            "values": json.dumps(values, sort_keys=True),
            "params": json.dumps(
                scene_tree(scene, path=lambda p: _described(p, path.parent)), sort_keys=True
            ),
            "seed": scene.seed,
            "model": d.model,
            "start_time": start.isoformat(),
            "end_time": end.isoformat(),
            **provenance(),
        },
    )
    films = [f.deposit.frames for f in flips if f.deposit.frames is not None]
    if films:  # every flip's, in turn
        ds["frames"] = (("frame", "y", "x", "rgb"), np.concatenate(films))
    if films and len(flips) > 1:
        ds["frame_flip"] = (
            ("frame",),
            np.repeat(np.arange(1, len(flips) + 1), [len(film) for film in films]),
        )
    if len(flips) > 1:
        ds["flip_image"] = (("flip", "y", "x", "rgb"), np.stack([f.picture for f in flips]))
        ds["flip_surface"] = (("flip", "column"), np.stack([f.deposit.surface for f in flips]))
        ds = ds.assign_coords(flip=np.arange(1, len(flips) + 1))
    ds.attrs["keep"] = keep
    describe(ds)
    if keep != "grains":
        ds = ds.drop_vars(GRAIN_VARIABLES)
    if keep == "image":
        ds = ds.drop_vars([v for v in ("surface", "flip_surface") if v in ds])
    return ds


def _described(path: Path, base: Path) -> dict[str, str]:
    """An input file as the run records it: its path relative to the folder of the base
    scene file (no path of the machine that ran it), and its content's hash."""
    return {"path": os.path.relpath(path, base.absolute()), "sha256": file_digest(path)}


@cache
def provenance() -> dict[str, str]:
    """Version, commit, libraries and host of this process (the same for all its runs)."""
    return {
        "sandpic_version": __version__,
        "git_commit": _git_commit(),
        "libraries": json.dumps({name: _version(name) for name in LIBRARIES}),
        "python": platform.python_version(),
        "host": platform.node(),
    }


def _version(name: str) -> str:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "not installed"


def _git_commit() -> str:
    """Commit of the sandpic checkout in use, ``+dirty`` with uncommitted changes;
    ``unknown`` outside a git checkout."""
    where = Path(PACKAGE)
    try:
        head = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=where, capture_output=True, text=True, timeout=10
        )
        if head.returncode != 0:
            return "unknown"
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--", "."],
            cwd=where,
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")


class _PeakMemory:
    """Samples this process's resident memory every few ms while the block runs."""

    INTERVAL = 0.02

    def __init__(self) -> None:
        self.process = psutil.Process()
        self.peak = self.process.memory_info().rss
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._sample, daemon=True)

    def _sample(self) -> None:
        while not self._stop.wait(self.INTERVAL):
            self.peak = max(self.peak, self.process.memory_info().rss)

    def __enter__(self) -> _PeakMemory:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()
        self.peak = max(self.peak, self.process.memory_info().rss)
