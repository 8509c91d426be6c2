"""The results folder of a sweep: run files, failures, the plan and the consolidated dataset.

::

    DIR/plan.json             the sweep's axes and runs (ids, indices, values), JSON
    DIR/runs/<id>.h5          one finished run (netCDF-4/HDF5, written through xarray)
    DIR/runs/<id>.error.json  why the last attempt at a run failed
    DIR/sweep.h5              every run on the sweep's axes, rebuilt from the run files

Every file has one writer: a run file the worker process that ran it
(:mod:`sandpic.sweep.task`), the others the process running the sweep. Every file is
written to a temporary name of its writer's in the same folder and renamed when
complete, so a reader sees a whole file or none, and no HDF5 file is ever open for
writing in two processes. Files here
are data: JSON and HDF5, never unpickled or evaluated; a run id is 16 hex digits, so it
cannot name a path outside the folder.

A run file holds the picture ``image (y, x, rgb)``; the grain states ``grain_x``,
``grain_y``, ``grain_class``, ``grain_colour``, ``grain_layer``, ``release_index`` along
``grain``; the pile height profile ``surface (column)``; ``frames (frame, y, x, rgb)`` of
its formation when the scene records them (``rendering.frame_cycles``); the metrics ``wall_time``,
``deposit_time``, ``steps``, ``body_steps``, ``grains``, ``peak_memory_mib``; and its
provenance as attributes (``run_id``, ``values``, ``params``, ``seed``, ``model``,
versions, commit, host, start and end times).

The consolidated dataset has one dimension per sweep axis (a grid key, or a zip group
with one coordinate per key), with ``image``, ``surface``, the metrics, ``status``
(``done``, ``failed``, ``corrupt`` or ``missing``), ``error`` and ``run_id`` on them. Missing points
are filled (black picture, NaN metrics), not dropped; pictures of different sizes are
padded to the largest.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Iterable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

import h5py
import numpy as np

from sandpic.files import write_atomic
from sandpic.scene import SceneError
from sandpic.sweep.plan import Plan
from sandpic.sweep.spec import label_of

if TYPE_CHECKING:  # imported where used: browsing reads no dataset
    import dask.array as da
    import xarray as xr

__all__ = ["METRICS", "RunFile", "Store"]

#: Scalar metrics of a run, as stored.
METRICS = ("wall_time", "deposit_time", "steps", "body_steps", "grains", "peak_memory_mib")
_ID = re.compile(r"[0-9a-f]{16}")
_COMPRESSED = {"zlib": True, "complevel": 1}


@dataclass(frozen=True)
class RunFile:
    """What the dataset and the run table need from a run file, read without the grains."""

    path: Path
    image_shape: tuple[int, int, int]
    surface: np.ndarray
    metrics: dict[str, float]
    model: str


class Store:
    """A sweep's results folder (module docstring)."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.runs = self.root / "runs"
        self.dataset = self.root / "sweep.h5"
        self.plan_file = self.root / "plan.json"

    # ------------------------------------------------------------------ writing

    def write_plan(self, plan: Plan) -> None:
        """Record the plan (axes and runs) that the dataset and ``status`` lay out."""
        sweep = plan.sweep
        doc = {
            "sweep": str(sweep.path),
            "scene": str(sweep.scene),
            "description": sweep.description,
            "axes": [
                {
                    "name": a.name,
                    "keys": list(a.keys),
                    "values": [list(v) for v in a.values],
                    "zipped": a.zipped,
                }
                for a in sweep.axes
            ],
        }
        runs = (
            json.dumps({"id": r.id, "index": list(r.index), "values": r.values}) for r in plan.runs
        )
        # one line a run: readable, and written by the C encoder (100,000 runs in about 1 s)
        text = (
            "{\n"
            + "".join(f" {json.dumps(k)}: {json.dumps(v)},\n" for k, v in doc.items())
            + ' "runs": [\n  '
            + ",\n  ".join(runs)
            + "\n ]\n}\n"
        )
        self.runs.mkdir(parents=True, exist_ok=True)
        write_atomic(self.plan_file, lambda tmp: tmp.write_text(text))

    def write_run(self, ds: xr.Dataset) -> Path:
        """Store a finished run (from :func:`sandpic.sweep.task.execute`); clears its
        failure record."""
        run_id = str(ds.attrs["run_id"])
        path = self.run_path(run_id)
        encoding = {name: _COMPRESSED for name in ds.data_vars if ds[name].ndim}
        write_atomic(path, lambda tmp: ds.to_netcdf(tmp, engine="h5netcdf", encoding=encoding))
        self.error_path(run_id).unlink(missing_ok=True)
        return path

    def write_failure(self, run_id: str, error: str) -> None:
        """Record why a run failed (it is tried again on the next ``sweep run``)."""
        doc = {"id": run_id, "error": error, "time": datetime.now(UTC).isoformat()}
        write_atomic(self.error_path(run_id), lambda tmp: tmp.write_text(json.dumps(doc)))

    def write_dataset(self) -> Path:
        """Rebuild the consolidated dataset from the plan and the run files."""
        import dask

        ds = self.build_dataset()
        encoding = (
            {
                "image": {
                    **_COMPRESSED,
                    "chunksizes": (1,) * (ds.image.ndim - 3) + ds.image.shape[-3:],
                }
            }
            if ds.image.size
            else {}
        )
        with dask.config.set(scheduler="synchronous"):  # not onto the sweep's cluster
            write_atomic(
                self.dataset, lambda tmp: ds.to_netcdf(tmp, engine="h5netcdf", encoding=encoding)
            )
        return self.dataset

    # ------------------------------------------------------------------ reading

    def run_path(self, run_id: str) -> Path:
        if not _ID.fullmatch(run_id):
            raise SceneError(f"{self.plan_file}: not a run id: {run_id!r}")
        return self.runs / f"{run_id}.h5"

    def error_path(self, run_id: str) -> Path:
        return self.run_path(run_id).with_suffix(".error.json")

    def read_plan(self) -> dict[str, Any]:
        """The recorded plan; :class:`SceneError` if the folder holds none."""
        try:
            doc: dict[str, Any] = json.loads(self.plan_file.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise SceneError(f"{self.root}: not a sweep results folder (no plan.json)") from None
        except (OSError, ValueError) as exc:
            raise SceneError(f"{self.plan_file}: unreadable: {exc}") from None
        problem = _plan_problem(doc)
        if problem is not None:
            raise SceneError(f"{self.plan_file}: unreadable: not a sweep plan: {problem}")
        for run in doc["runs"]:
            self.run_path(run["id"])  # every id must be one
        return doc

    def read_run(self, run_id: str) -> RunFile | None:
        """The summary of a run file, or None if it is missing or not a whole, valid run
        file of that id (a truncated or foreign file counts as missing)."""
        path = self.run_path(run_id)
        try:
            with h5py.File(path, "r") as f:
                if _text(f.attrs.get("run_id")) != run_id:
                    return None
                shape = f["image"].shape
                surface = f["surface"][()]
                metrics = {name: float(f[name][()]) for name in METRICS}
                model = _text(f.attrs.get("model")) or ""
        except (OSError, KeyError, ValueError):
            return None
        return RunFile(path, (shape[0], shape[1], shape[2]), surface, metrics, model)

    def failures(self) -> dict[str, str]:
        """The recorded error of every failed run, by id. A record that is not one (not
        JSON, no error, or the id of another run than its file's name) is left out: that
        run counts as missing, and is run again like a failed one."""
        out = {}
        for path in sorted(self.runs.glob("*.error.json")):
            run_id = path.name.removesuffix(".error.json")
            try:
                doc = json.loads(path.read_text(encoding="utf-8"))
                if doc["id"] == run_id:
                    out[run_id] = str(doc["error"])
            except (OSError, ValueError, KeyError, TypeError):
                continue
        return out

    def status(self) -> dict[str, tuple[str, str]]:
        """``(status, error)`` of every planned run, by id: done, failed, corrupt (a run
        file that is not a whole, valid one: it is run again) or missing."""
        failed = self.failures()
        out = {}
        for run in self.read_plan()["runs"]:
            run_id = run["id"]
            status, _ = self._look_up(run_id, failed)
            if status == "corrupt":
                out[run_id] = (status, f"unreadable run file {self.run_path(run_id)}")
            else:
                out[run_id] = (status, failed[run_id] if status == "failed" else "")
        return out

    def _look_up(self, run_id: str, failed: dict[str, str]) -> tuple[str, RunFile | None]:
        """A run's status (done, corrupt, failed or missing) and its run file's summary.
        Whether the file exists is asked before it is read: a run file renamed into place
        in between is then missing (or done), never taken for an unreadable one."""
        existed = self.run_path(run_id).exists()
        found = self.read_run(run_id)
        if found is not None:
            return "done", found
        if existed:
            return "corrupt", None
        return ("failed" if run_id in failed else "missing"), None

    def remove_leftovers(self, run_ids: Iterable[str]) -> int:
        """Delete the temporary files of these runs (their writer died before renaming:
        a worker killed mid-write); returns how many there were. Call only for runs that
        no process is writing any more."""
        ids = set(run_ids)
        removed = 0
        for entry in os.scandir(self.runs):  # one listing, however many runs
            name = entry.name
            if name.startswith(".") and name.endswith(".tmp") and name[1:17] in ids:
                if name[17:21] == ".h5.":
                    Path(entry.path).unlink(missing_ok=True)
                    removed += 1
        return removed

    def build_dataset(self) -> xr.Dataset:
        """The consolidated dataset (module docstring); pictures are read lazily."""
        import dask
        import dask.array as da
        import xarray as xr

        doc = self.read_plan()
        axes = doc["axes"]
        shape = tuple(len(a["values"]) for a in axes)
        dims = tuple(a["name"] for a in axes)
        failed = self.failures()
        looked_up = {r["id"]: self._look_up(r["id"], failed) for r in doc["runs"]}
        done = [f for _, f in looked_up.values() if f is not None]
        height = max((f.image_shape[0] for f in done), default=0)
        width = max((f.image_shape[1] for f in done), default=0)
        columns = max((f.surface.shape[0] for f in done), default=0)
        status = np.full(shape, "missing", dtype=object)
        error = np.full(shape, "", dtype=object)
        run_ids = np.full(shape, "", dtype=object)
        metrics = {name: np.full(shape, np.nan) for name in METRICS}
        surface = np.full((*shape, columns), np.nan)
        images = []
        for run in doc["runs"]:
            at, run_id = tuple(run["index"]), run["id"]
            state, f = looked_up[run_id]
            run_ids[at] = run_id
            if f is None:
                if state == "corrupt":
                    status[at], error[at] = "corrupt", "unreadable run file"
                elif state == "failed":
                    status[at], error[at] = "failed", failed[run_id]
                images.append(da.zeros((1,) * len(shape) + (height, width, 3), dtype=np.uint8))
                continue
            status[at] = "done"
            for name in METRICS:
                metrics[name][at] = f.metrics[name]
            surface[at][: f.surface.shape[0]] = f.surface
            block = dask.delayed(_read_image)(f.path, height, width, len(shape))
            images.append(
                da.from_delayed(block, (1,) * len(shape) + (height, width, 3), dtype=np.uint8)
            )
        order = (
            np.ravel_multi_index(np.array([r["index"] for r in doc["runs"]]).T, shape)
            if shape
            else np.zeros(1, np.int64)
        )
        ordered = [images[i] for i in np.argsort(order)]
        image = _grid(ordered, shape) if ordered else da.zeros((*shape, height, width, 3), np.uint8)
        data: dict[str, Any] = {
            "image": ((*dims, "y", "x", "rgb"), image),
            "surface": ((*dims, "column"), surface),
            "status": (dims, status),
            "error": (dims, error),
            "run_id": (dims, run_ids),
            **{name: (dims, values) for name, values in metrics.items()},
        }
        coords: dict[str, Any] = {"rgb": ["r", "g", "b"]}
        for axis in axes:
            coords.update(_axis_coords(axis))
        return xr.Dataset(
            data,
            coords=coords,
            attrs={"sweep": doc["sweep"], "scene": doc["scene"], "description": doc["description"]},
        )


#: What :meth:`Store.write_plan` writes: the plan's fields, an axis's, a run's, and their types.
_PLAN: dict[str, type] = {
    "sweep": str,
    "scene": str,
    "description": str,
    "axes": list,
    "runs": list,
}
_AXIS: dict[str, type] = {"name": str, "keys": list, "values": list, "zipped": bool}
_RUN: dict[str, type] = {"id": str, "index": list, "values": dict}
_JSON_NAMES = {str: "a string", list: "a list", dict: "an object", bool: "true or false"}


def _plan_problem(doc: Any) -> str | None:
    """What keeps ``doc`` (a parsed plan.json) from being a plan as written, or None."""
    if not isinstance(doc, dict):
        return f"must be an object, got {type(doc).__name__}"
    for key, kind in _PLAN.items():
        if not isinstance(doc.get(key), kind):
            return f"{key}: must be {_JSON_NAMES[kind]}"
    for name, fields in (("axes", _AXIS), ("runs", _RUN)):
        for i, item in enumerate(doc[name]):
            for key, kind in fields.items():
                if not isinstance(item, dict) or not isinstance(item.get(key), kind):
                    return f"{name}[{i}].{key}: must be {_JSON_NAMES[kind]}"
    sizes = [len(axis["values"]) for axis in doc["axes"]]
    for i, run in enumerate(doc["runs"]):
        index = run["index"]
        if len(index) != len(sizes) or not all(
            type(k) is int and 0 <= k < n for k, n in zip(index, sizes, strict=True)
        ):
            return f"runs[{i}].index: must be a place on the axes, got {index}"
    return None


def _axis_coords(axis: dict[str, Any]) -> dict[str, Any]:
    """Coordinates of one axis: a grid axis is indexed by its values; a zip axis by
    point number, with one coordinate per key."""
    name, keys, points = axis["name"], axis["keys"], axis["values"]
    columns = {key: _coordinate([p[k] for p in points]) for k, key in enumerate(keys)}
    if not axis["zipped"]:
        return {name: columns[keys[0]]}
    return {name: np.arange(len(points)), **{key: (name, v) for key, v in columns.items()}}


def _coordinate(values: list[Any]) -> np.ndarray:
    """Numbers and strings as they are (ints with floats become floats); lists and
    tables (ranges, colours) as their canonical JSON text, ``[0.45,0.65]``."""
    if all(isinstance(v, bool) for v in values):
        return np.array(values, dtype=bool)
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
        return np.array(values, dtype=float if any(isinstance(v, float) for v in values) else int)
    return np.array([v if isinstance(v, str) else label_of(v) for v in values], dtype=object)


def _grid(blocks: list[da.Array], shape: tuple[int, ...], axis: int = 0) -> da.Array:
    """Concatenate row-major ``blocks`` (each 1 long on the axes) into ``shape``."""
    import dask.array as da

    if axis == len(shape):
        return blocks[0]
    step = math.prod(shape[axis + 1 :])
    parts = [_grid(blocks[i * step : (i + 1) * step], shape, axis + 1) for i in range(shape[axis])]
    return da.concatenate(parts, axis=axis)


def _read_image(path: Path, height: int, width: int, leading: int) -> np.ndarray:
    """A run's picture, padded with black to ``height x width``."""
    out = np.zeros((height, width, 3), dtype=np.uint8)
    with h5py.File(path, "r") as f:
        image = f["image"][()]
    out[: image.shape[0], : image.shape[1]] = image
    return out.reshape((1,) * leading + out.shape)


def _text(v: Any) -> str | None:
    if isinstance(v, bytes):
        return v.decode()
    return None if v is None else str(v)
