"""The results folder of a sweep: run files, failures, the plan and the consolidated dataset.

::

    DIR/plan.json             the sweep's axes and runs (ids, indices, values), JSON
    DIR/runs/<id>.h5          one finished run (netCDF-4/HDF5, written through xarray)
    DIR/runs/<id>.error.json  why the last attempt at a run failed
    DIR/sweep.h5              every run on the sweep's axes, and the index of the runs
    DIR/delivery.json         how the last sweep run's run files came: written by the
                              workers, or shipped back to the sweep's process

Every file has one writer: a run file the worker process that ran it
(:mod:`sandpic.sweep.task`) when that worker shares the folder, else the process running
the sweep, to which the worker ships it whole (:class:`Shipped`); the others the process
running the sweep. Every file is written to a temporary name of its writer's in the same
folder and renamed when complete, so a reader sees a whole file or none, and no HDF5
file is ever open for writing in two processes. A store may be the local copy of a
results folder at a URL (:mod:`sandpic.sweep.remote`): each file it writes or removes is
then written or removed there too. Files here
are data: JSON and HDF5, never unpickled or evaluated; a run id is 16 hex digits, so it
cannot name a path outside the folder.

A run file holds the picture ``image (y, x, rgb)``; the pile height profile
``surface (column)``; the grain states ``grain_x``, ``grain_y``, ``grain_class``,
``grain_colour``, ``grain_layer``, ``release_index`` along ``grain``; ``frames (frame, y,
x, rgb)`` of its formation when the scene records them (``rendering.frame_cycles``; of
every flip in turn, ``frame_flip (frame)`` saying whose); with ``flips`` > 1, every
flip's picture and surface, ``flip_image (flip, y, x, rgb)`` and ``flip_surface (flip,
column)`` (``image``, ``surface`` and the grain states are the last flip's, the times and
steps summed over the flips); the metrics
``wall_time``, ``deposit_time``, ``steps``, ``body_steps``, ``grains``, ``peak_memory_mib``;
and its provenance as attributes (``run_id``, ``values``, ``params``, ``seed``, ``model``,
``keep``, versions, commit, host, start and end times).
A sweep's ``keep`` leaves out the grain states (``surface``) or the surface too
(``image``). Input files are recorded in ``params`` by their path relative to the base
scene file and their content's hash.

The consolidated dataset has one dimension per sweep axis (a grid key, or a zip group
with one coordinate per key), with ``image``, ``surface``, the metrics, ``status``
(``done``, ``failed``, ``corrupt`` or ``missing``), ``error``, ``model`` and ``run_id`` on
them. Missing points are filled (black picture, NaN metrics), not dropped; pictures of
different sizes are padded to the largest. Each run's picture is one compressed chunk
(:meth:`Store.open_dataset` opens it lazily). Beside the netCDF variables, the HDF5 group
:data:`INDEX` (which xarray does not read) holds one row per run in plan order: id,
place, status, error, model, metrics, sizes, and what its status was read from (the run
file or failure record, by inode, size and modification time). Bringing the dataset up
to date (:meth:`Store.write_dataset`) and reading the runs' states (:meth:`Store.table`:
``browse``, ``status``, resuming) list the runs folder once and read only the files that
are not the ones the index records; the rest comes from the index, and the pictures are
copied as their compressed chunks. The index also records the plan it was made from
(plan.json's inode, size and modification time, the axes and the ``set`` values, in its
``plan`` attribute): while plan.json is that file, browsing takes the plan from there and
does not parse plan.json (:meth:`Store.plan_runs`).

Both kinds of file follow the CF conventions that other tools read (``ncdump -h``,
``h5ls -r``): every variable has a ``long_name``, every quantity its ``units`` and every
code its ``flag_values`` and ``flag_meanings`` (:data:`VARIABLES`, the axes by
:func:`key_units`). ``sweep.h5``'s global attributes name the sweep file relative to the
results folder and the base scene relative to the sweep file, with their contents'
hashes (``sweep_sha256``, ``scene_sha256``): no absolute path of the machine that ran it.
"""

from __future__ import annotations

import json
import math
import os
import re
import secrets
import shutil
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

import h5py
import numpy as np

from sandpic.files import write_atomic
from sandpic.scene import SceneError
from sandpic.sweep.plan import Plan, Run
from sandpic.sweep.spec import label_of

if TYPE_CHECKING:  # imported where used: browsing reads no dataset
    import xarray as xr

    from sandpic.sweep.remote import Mirror

__all__ = [
    "METRICS",
    "STATES",
    "VARIABLES",
    "RunFile",
    "Shipped",
    "Store",
    "Stored",
    "Table",
    "describe",
    "disk_bytes",
    "key_units",
    "ship",
    "size_text",
]

#: Scalar metrics of a run, as stored.
METRICS = ("wall_time", "deposit_time", "steps", "body_steps", "grains", "peak_memory_mib")

#: The CF attributes of the variables of run files and of ``sweep.h5``
#: (:func:`describe`): ``long_name`` on every one; ``units`` on every number that is a
#: quantity (px for surfaces and positions, s for times, MiB for memory, 1 for counts
#: and colour values); ``flag_values`` and ``flag_meanings`` on the code variables
#: instead; text variables carry only their ``long_name`` (CF gives text no units).
VARIABLES: dict[str, dict[str, Any]] = {
    "image": {"long_name": "picture of the window, 8-bit red, green, blue", "units": "1"},
    "frames": {"long_name": "the window during the pile's formation, 8-bit RGB", "units": "1"},
    "flip": {"long_name": "pour of the run, 1 the first (the frame turned over between)"},
    "frame_flip": {"long_name": "flip a frame of the formation belongs to", "units": "1"},
    "flip_image": {"long_name": "picture of the window after each flip, 8-bit RGB", "units": "1"},
    "flip_surface": {
        "long_name": "pile surface height per window column after each flip, above the floor",
        "units": "px",
    },
    "y": {"long_name": "window row, down from the top edge", "units": "px"},
    "x": {"long_name": "window column, right from the left edge", "units": "px"},
    "rgb": {"long_name": "colour channel: red, green, blue"},
    "grain_x": {"long_name": "grain centre at rest, from the window's left edge", "units": "px"},
    "grain_y": {
        "long_name": "grain centre at rest, down from the window's top edge",
        "units": "px",
    },
    "grain_class": {
        "long_name": "grain class (size and density, Sec. 4.1)",
        "flag_values": [0, 1, 2, 3],
        "flag_meanings": "S1 S2 S3 S4",
    },
    "grain_colour": {
        "long_name": "grain colour, index into the scene's palette",
        "flag_values": [0, 1, 2, 3],
        "flag_meanings": "C1 C2 C3 C4",
    },
    "grain_layer": {
        "long_name": "layer the grain ended in (Sec. 8)",
        "flag_values": [0, 1, 2],
        "flag_meanings": "dynamic static fixed",
    },
    "release_index": {"long_name": "position of the grain in the release order", "units": "1"},
    "surface": {
        "long_name": "pile surface height per window column, above the floor",
        "units": "px",
    },
    "wall_time": {"long_name": "wall time of the run, initialization to picture", "units": "s"},
    "deposit_time": {"long_name": "wall time of the deposit model alone", "units": "s"},
    "steps": {"long_name": "solver steps", "units": "1"},
    "body_steps": {"long_name": "grains simulated, summed over the solver steps", "units": "1"},
    "grains": {"long_name": "grains in the picture", "units": "1"},
    "peak_memory_mib": {"long_name": "peak resident memory of the run's process", "units": "MiB"},
    "status": {"long_name": "state of the run: done, failed, corrupt or missing"},
    "error": {"long_name": "why the run failed, or why its file is unreadable"},
    "run_id": {"long_name": "run id: hash of the run's resolved scene"},
    "model": {"long_name": "deposit model that made the run"},
}
#: Units of scene keys (the last part of a dotted key) that are not plain numbers; a
#: key ending in ``_mm`` is in mm, one in ``_deg`` in degrees, the rest have units 1.
_KEY_UNITS = {
    **dict.fromkeys(
        ("width", "height", "init_height", "x", "y", "cell_width", "cell_height"), "px"
    ),
    **dict.fromkeys(("semi_major", "min_semi_major", "separator"), "px"),
    "mm_per_px": "mm",
    "density": "g cm-3",
    "gravity": "m s-2",
    "step_seconds": "s",
    "static_speed": "m s-1",
}


def key_units(key: str) -> str:
    """The units of a dotted scene key's values: ``key_units("physics.outlet_width_mm")
    == "mm"``, ``key_units("segmentation.semi_major") == "px"``, and ``"1"`` for plain
    numbers (friction, seed)."""
    last = key.rsplit(".", 1)[-1]
    if last.endswith("_mm"):
        return "mm"
    if last.endswith("_deg"):
        return "degree"
    return _KEY_UNITS.get(last, "1")


def describe(ds: xr.Dataset) -> xr.Dataset:
    """Put the CF attributes of :data:`VARIABLES` on the variables of ``ds`` that it
    names (in place; returns ``ds``), the flag values in each variable's own type."""
    for name, attrs in VARIABLES.items():
        if name in ds.variables:
            var = ds[name]
            var.attrs.update(attrs)
            if "flag_values" in attrs:
                var.attrs["flag_values"] = np.array(attrs["flag_values"], dtype=var.dtype)
    return ds


def metric_text(name: str, v: float | None) -> str:
    """A metric of :data:`METRICS` with its units (:data:`VARIABLES`), rounded as a reader
    wants it: ``metric_text("wall_time", 0.0683) == "0.07 s"``, ``"1,200"`` grains,
    ``"212 MiB"``, ``"-"`` for none."""
    if v is None or not math.isfinite(v):
        return "-"
    units = VARIABLES[name]["units"]
    if units == "1":
        return f"{round(v):,}"
    if units == "s":
        digits = 2 if abs(v) < 10 else 1 if abs(v) < 100 else 0
        return f"{v:,.{digits}f} s"
    return f"{v:,.{1 if abs(v) < 10 else 0}f} {units}"


_ID = re.compile(r"[0-9a-f]{16}")
_IDS = re.compile(r"(?:[0-9a-f]{16}\n)*[0-9a-f]{16}")


def _all_ids(texts: list[str]) -> bool:
    """Whether every text is a run id (:data:`_ID`), checked as one string."""
    joined = "\n".join(texts)
    return not texts or (len(joined) == 17 * len(texts) - 1 and bool(_IDS.fullmatch(joined)))


_COMPRESSED = {"zlib": True, "complevel": 1}


@dataclass(frozen=True)
class RunFile:
    """What the dataset and the run table need from a run file, read without the grains."""

    path: Path
    image_shape: tuple[int, int, int]
    surface: np.ndarray
    metrics: dict[str, float]
    model: str


@dataclass(frozen=True)
class Stored:
    """What the writer of a run file reports of it, so that the process running the
    sweep need not read it back: its summary, its picture when small
    (:data:`SHIPPED_IMAGE_BYTES`), and ``key``, the inode, size and modification time of
    the file as renamed into place (the summary stands for the file while it is that one)."""

    run_id: str
    key: tuple[int, int, int]
    summary: RunFile
    image: np.ndarray | None
    shipped: bool = False  # made by a worker that could not see the folder, stored here


@dataclass(frozen=True)
class Shipped:
    """A run file made by a worker that cannot see the results folder (or cannot write
    it), sent whole to the process running the sweep, which stores it
    (:meth:`Store.receive`); with its summary and small picture, as :class:`Stored`."""

    run_id: str
    data: bytes
    summary: RunFile
    image: np.ndarray | None


def ship(ds: xr.Dataset) -> Shipped:
    """The run file of ``ds``, made in memory, to be sent to the process running the
    sweep: the same file :meth:`Store.write_run` would write."""
    import dask

    with dask.config.set(scheduler="synchronous"):  # as _to_netcdf: no distributed lock
        data = bytes(ds.to_netcdf(engine="h5netcdf", encoding=_encoding(ds)))
    run_id = str(ds.attrs["run_id"])
    return Shipped(run_id, data, _summary(ds, Path(f"{run_id}.h5")), _small(ds))


#: Pictures up to this size travel with a run's report (a 40 x 30 picture is 3,600 bytes);
#: larger ones are read from the run file.
SHIPPED_IMAGE_BYTES = 64 * 1024


@dataclass(frozen=True)
class PlanRuns:
    """What browsing needs of a plan: its axes (as plan.json has them), and its runs'
    ids and places on the axes (``places[i, k]``: run ``i``'s point on axis ``k``), in
    plan order."""

    axes: list[dict[str, Any]]
    ids: list[str]
    places: np.ndarray
    fixed: dict[str, Any]  # the sweep's ``set`` values, which every run has

    def values(self, i: int) -> dict[str, Any]:
        """Run ``i``'s values, as plan.json has them: the set ones, then each axis's."""
        values = dict(self.fixed)
        for axis, at in zip(self.axes, self.places[i].tolist(), strict=True):
            values.update(zip(axis["keys"], axis["values"][at], strict=True))
        return values


def _fixed(doc: dict[str, Any]) -> dict[str, Any]:
    """The values every run of plan ``doc`` has beside its axes' (the sweep's ``set``:
    a key is set once, in ``set`` or on one axis), in plan.json's order."""
    runs = doc["runs"]
    keys = {key for axis in doc["axes"] for key in axis["keys"]}
    return {k: v for k, v in runs[0]["values"].items() if k not in keys} if runs else {}


class Store:
    """A sweep's results folder (module docstring)."""

    def __init__(self, root: str | Path, *, mirror: Mirror | None = None) -> None:
        self.root = Path(root)
        self.mirror = mirror  # the URL this folder is the local copy of
        self.runs = self.root / "runs"
        self.dataset = self.root / "sweep.h5"
        self.plan_file = self.root / "plan.json"
        self.delivery_file = self.root / "delivery.json"
        self._plan: tuple[tuple[int, int, int], dict[str, Any]] | None = None
        self._indexed: tuple[tuple[int, int, int], _Index | None] | None = None

    # ------------------------------------------------------------------ writing

    def write_plan(self, plan: Plan) -> None:
        """Record the plan (axes and runs) that the dataset and ``status`` lay out."""
        from sandpic.sweep.plan import file_digest

        sweep = plan.sweep
        doc = {
            "sweep": str(sweep.path),
            "scene": str(sweep.scene),
            "description": sweep.description,
            "files": _portable_files(self.root, sweep.path, sweep.scene, file_digest),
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
        self._wrote(write_atomic(self.plan_file, lambda tmp: tmp.write_text(text)))

    def write_run(self, ds: xr.Dataset) -> Path:
        """Store a finished run (from :func:`sandpic.sweep.task.execute`); clears its
        failure record."""
        run_id = str(ds.attrs["run_id"])
        path = self.run_path(run_id)
        write_atomic(path, lambda tmp: _to_netcdf(ds, tmp, encoding=_encoding(ds)))
        self.error_path(run_id).unlink(missing_ok=True)
        return path

    def receive(self, result: Stored | Shipped) -> Stored | None:
        """Take in what a worker returned for a run: a run file it shipped
        (:class:`Shipped`) is written here under a temporary name and renamed, its
        failure record cleared; the report of one it wrote (:class:`Stored`) is kept if
        that file is here, as the worker left it; else None (the worker wrote where this
        process does not see it)."""
        if isinstance(result, Stored):
            path = self.run_path(result.run_id)
            try:
                st = os.stat(path)
            except OSError:
                return None
            if (st.st_ino, st.st_size, st.st_mtime_ns) != result.key:
                return None
            self._wrote(path)
            self._removed(self.error_path(result.run_id))
            return result
        path = self.run_path(result.run_id)
        write_atomic(path, lambda tmp: tmp.write_bytes(result.data))
        self.error_path(result.run_id).unlink(missing_ok=True)
        self._wrote(path)
        self._removed(self.error_path(result.run_id))
        st = os.stat(path)
        summary = replace(result.summary, path=path)
        key = (st.st_ino, st.st_size, st.st_mtime_ns)
        return Stored(result.run_id, key, summary, result.image, shipped=True)

    def open_probe(self) -> str:
        """Write a probe file into the runs folder and return its token: a worker that
        finds the file with that token in it (:func:`sandpic.sweep.task.sees`) shares the
        folder with this process and writes its run files there; one that does not
        ships them back (:class:`Shipped`)."""
        token = secrets.token_hex(8)
        write_atomic(self.probe_path(token), lambda tmp: tmp.write_text(token))
        return token

    def probe_path(self, token: str) -> Path:
        return self.runs / f".probe-{token}"

    def write_delivery(self, written: int, shipped: int) -> None:
        """Record how the last ``sweep run``'s run files reached this folder: ``written``
        by the workers, ``shipped`` back to the process running the sweep."""
        doc = {
            "written_by_workers": written,
            "shipped_back": shipped,
            "time": datetime.now(UTC).isoformat(timespec="seconds"),
        }
        self._wrote(
            write_atomic(self.delivery_file, lambda tmp: tmp.write_text(json.dumps(doc) + "\n"))
        )

    def read_delivery(self) -> dict[str, Any] | None:
        """What :meth:`write_delivery` recorded, or None (no sweep run here, or not a
        record of one)."""
        try:
            doc = json.loads(self.delivery_file.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        ok = isinstance(doc, dict) and all(
            isinstance(doc.get(k), int) for k in ("written_by_workers", "shipped_back")
        )
        return doc if ok else None

    def check_room(self, plan: Plan, todo: Sequence[Run]) -> None:
        """Refuse (:class:`SceneError`, one line) a sweep whose ``todo`` runs and dataset
        would not fit in the free space of the results folder's disk (:func:`disk_bytes`;
        the dataset counts twice: a new one is written beside the old, then renamed)."""
        files, _ = disk_bytes(todo, plan.sweep.keep)
        _, whole = disk_bytes(plan.runs, plan.sweep.keep)
        need = files + 2 * whole
        here = next(p for p in (self.root, *self.root.absolute().parents) if p.exists())
        free = shutil.disk_usage(here).free
        if need > free:
            smaller = ""
            if plan.sweep.keep != "image":
                least, _ = disk_bytes(todo, "image")
                smaller = f'; keep = "image" would need {size_text(least + 2 * whole)}'
            raise SceneError(
                f"{self.root}: not enough disk: {len(todo):,} runs (keep = "
                f'"{plan.sweep.keep}") need up to {size_text(need)}, {size_text(free)} free on '
                f"{here}{smaller}"
            )

    def report(self, ds: xr.Dataset, path: Path) -> Stored:
        """The report of the run file at ``path``, just written from ``ds``."""
        st = os.stat(path)
        key = (st.st_ino, st.st_size, st.st_mtime_ns)
        return Stored(str(ds.attrs["run_id"]), key, _summary(ds, path), _small(ds))

    def write_failure(self, run_id: str, error: str) -> None:
        """Record why a run failed (it is tried again on the next ``sweep run``)."""
        doc = {"id": run_id, "error": error, "time": datetime.now(UTC).isoformat()}
        path = self.error_path(run_id)
        self._wrote(write_atomic(path, lambda tmp: tmp.write_text(json.dumps(doc))))

    def write_dataset(
        self, *, rebuild: bool = False, known: dict[str, Stored] | None = None
    ) -> Path:
        """Bring the consolidated dataset up to date with the run files and failure
        records; returns its path.

        Incremental: a run whose file (or failure record) is the one the dataset was
        made from (the same inode, size and modification time, from one listing of the
        runs folder) is copied from the old dataset, its picture as its compressed chunk;
        only the others are read, or taken from ``known``, the reports of their writers
        (:class:`Stored`) when they are of the same files. ``rebuild`` reads every run
        file instead (``sweep consolidate``); both give the same dataset.
        """
        planned = self._plan_keyed()
        write_atomic(
            self.dataset, lambda tmp: self._write(planned, tmp, reuse=not rebuild, known=known)
        )
        self._wrote(self.dataset)
        return self.dataset

    def _wrote(self, path: Path) -> None:
        """A file of this folder is in place: send it to the URL this is a copy of."""
        if self.mirror is not None:
            self.mirror.put(path)

    def _removed(self, path: Path) -> None:
        """A file of this folder is gone: remove it at the URL this is a copy of."""
        if self.mirror is not None:
            self.mirror.remove(path)

    def close(self) -> None:
        """Done with the folder: a local copy of a URL's is left to other processes
        (:meth:`sandpic.sweep.remote.Mirror.close`)."""
        if self.mirror is not None:
            self.mirror.close()

    @property
    def name(self) -> str:
        """The folder, as the user named it: the URL of a local copy."""
        return self.mirror.url if self.mirror is not None else str(self.root)

    @property
    def dataset_name(self) -> str:
        """The dataset, as the user would find it: at the URL of a local copy."""
        return f"{self.mirror.url}/sweep.h5" if self.mirror is not None else str(self.dataset)

    def build_dataset(self) -> xr.Dataset:
        """The dataset as :meth:`write_dataset` would write it, rebuilt, in memory (the
        results folder is not written)."""
        import tempfile

        import xarray as xr

        planned = self._plan_keyed()
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "sweep.h5"
            self._write(planned, path, reuse=False)
            with xr.open_dataset(path, engine="h5netcdf") as ds:
                return ds.load()

    def open_dataset(self) -> xr.Dataset:
        """The consolidated dataset, lazily: dask arrays chunked as stored, one chunk per
        run's picture, so that ``ds.image.sel(...)`` of one run reads one chunk."""
        import xarray as xr

        if not self.dataset.exists():
            raise SceneError(f"{self.dataset}: no dataset yet (sandpic sweep consolidate makes it)")
        return xr.open_dataset(self.dataset, engine="h5netcdf", chunks={})

    # ------------------------------------------------------------------ reading

    def run_path(self, run_id: str) -> Path:
        if not _ID.fullmatch(run_id):
            raise SceneError(f"{self.plan_file}: not a run id: {run_id!r}")
        return self.runs / f"{run_id}.h5"

    def error_path(self, run_id: str) -> Path:
        return self.run_path(run_id).with_suffix(".error.json")

    def read_plan(self) -> dict[str, Any]:
        """The recorded plan; :class:`SceneError` if the folder holds none. Read once
        while plan.json stays the same file (by inode, size and modification time): the
        readers of a large sweep ask for it several times. Do not change what it returns."""
        return self._plan_keyed()[1]

    def _plan_keyed(self) -> tuple[tuple[int, int, int], dict[str, Any]]:
        """plan.json's inode, size and modification time, and the plan (:meth:`read_plan`)."""
        try:
            st = os.stat(self.plan_file)
            key = (st.st_ino, st.st_size, st.st_mtime_ns)
            if self._plan is not None and self._plan[0] == key:
                return self._plan
            doc: dict[str, Any] = json.loads(self.plan_file.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise SceneError(f"{self.name}: not a sweep results folder (no plan.json)") from None
        except (OSError, ValueError) as exc:
            raise SceneError(f"{self.plan_file}: unreadable: {exc}") from None
        problem = _plan_problem(doc)
        if problem is not None:
            raise SceneError(f"{self.plan_file}: unreadable: not a sweep plan: {problem}")
        ids = [run["id"] for run in doc["runs"]]
        if not _all_ids(ids):
            for run_id in ids:
                self.run_path(run_id)  # names the first that is not
        self._plan = (key, doc)
        return self._plan

    def plan_runs(self) -> PlanRuns:
        """The plan's axes and its runs' ids and places (:class:`PlanRuns`): from the
        dataset's index while plan.json is the file the dataset was made from (by inode,
        size and modification time), so that 100,000 runs are browsed without parsing
        plan.json; else from plan.json (:meth:`read_plan`)."""
        try:
            st = os.stat(self.plan_file)
        except FileNotFoundError:
            raise SceneError(f"{self.name}: not a sweep results folder (no plan.json)") from None
        except OSError as exc:
            raise SceneError(f"{self.plan_file}: unreadable: {exc}") from None
        index = self._index()
        if index is not None and index.axes is not None and index.fixed is not None:
            if index.plan_key == (st.st_ino, st.st_size, st.st_mtime_ns):
                shape = tuple(len(axis["values"]) for axis in index.axes)
                places = (
                    np.stack(np.unravel_index(index.grid, shape), axis=1)
                    if shape
                    else np.zeros((len(index.ids), 0), np.int64)
                )
                return PlanRuns(index.axes, index.ids, places.astype(np.int64), index.fixed)
        doc = self.read_plan()
        runs = doc["runs"]
        ids = [run["id"] for run in runs]
        places = np.array([run["index"] for run in runs], dtype=np.int64)
        places = places.reshape(len(runs), len(doc["axes"]))
        return PlanRuns(doc["axes"], ids, places, _fixed(doc))

    def _index(self) -> _Index | None:
        """The dataset's index (:class:`_Index`), read once while sweep.h5 stays the same
        file (by inode, size and modification time); None without one."""
        try:
            st = os.stat(self.dataset)
        except OSError:
            return None
        key = (st.st_ino, st.st_size, st.st_mtime_ns)
        if self._indexed is None or self._indexed[0] != key:
            self._indexed = (key, _Index.read(self.dataset))
        return self._indexed[1]

    def read_run(self, run_id: str) -> RunFile | None:
        """The summary of a run file, or None if it is missing or not a whole, valid run
        file of that id (a truncated or foreign file counts as missing)."""
        return _read_run(self.run_path(run_id), run_id)

    def failures(self) -> dict[str, str]:
        """The recorded error of every failed run, by id. A record that is not one (not
        JSON, no error, or the id of another run than its file's name) is left out: that
        run counts as missing, and is run again like a failed one."""
        out = {}
        for path in sorted(self.runs.glob("*.error.json")):
            run_id = path.name.removesuffix(".error.json")
            error = _read_failure(path, run_id)
            if error is not None:
                out[run_id] = error
        return out

    def status(self) -> dict[str, tuple[str, str]]:
        """``(status, error)`` of every planned run, by id: done, failed, corrupt (a run
        file that is not a whole, valid one: it is run again) or missing."""
        ids = [run["id"] for run in self.read_plan()["runs"]]
        table = self.table(ids)
        return {run_id: (table.status(i), table.message(i)) for i, run_id in enumerate(ids)}

    def table(self, ids: list[str], *, reuse: bool = True) -> Table:
        """The state of the runs ``ids`` (:class:`Table`), from one listing of the runs
        folder: a run whose file or failure record is the one the dataset was made from
        is taken from the dataset's index, the others are read (``reuse=False``: all)."""
        return self._table(ids, self._index() if reuse else None)

    def _table(
        self, ids: list[str], old: _Index | None, known: dict[str, Stored] | None = None
    ) -> Table:
        listing = _Listing.of(self.runs)
        known = known or {}
        n = len(ids)
        table = Table(
            ids=ids,
            state=np.zeros(n, np.int8),
            error=[""] * n,
            model=[""] * n,
            metrics=np.full((n, len(METRICS)), np.nan),
            key=np.zeros((n, 4), np.int64),
            shape=np.zeros((n, 3), np.int64),
            reused=np.full(n, -1, np.int64),
            fresh={},
            images={},
            root=self.runs,
        )
        table.key[:] = listing.keys(ids)
        if old is not None and old.position:  # the dataset's entry is of the same file: reused
            at = np.array([old.position.get(i, -1) for i in ids], dtype=np.int64)
            same = (at >= 0) & (old.key[np.maximum(at, 0)] == table.key).all(axis=1)
            table.reused[same] = at[same]
        for i in np.flatnonzero(table.reused < 0).tolist():
            run_id, key = ids[i], tuple(table.key[i].tolist())
            if key[0] == _RUN_FILE:
                report = known.get(run_id)
                if report is not None and report.key == key[1:]:
                    found: RunFile | None = report.summary
                    if report.image is not None:
                        table.images[i] = report.image
                else:
                    found = _read_run(self.runs / f"{run_id}.h5", run_id)
                if found is None:
                    table.state[i], table.error[i] = CORRUPT, "unreadable run file"
                else:
                    table.state[i], table.model[i] = DONE, found.model
                    table.metrics[i] = [found.metrics[name] for name in METRICS]
                    table.shape[i] = (*found.image_shape[:2], found.surface.shape[0])
                    table.fresh[i] = found
            elif key[0] == _ERROR_FILE:
                error = _read_failure(self.error_path(run_id), run_id)
                if error is not None:
                    table.state[i], table.error[i] = FAILED, error
        if old is not None:
            took = np.flatnonzero(table.reused >= 0)
            rows = table.reused[took]
            table.state[took] = old.state[rows]
            table.metrics[took] = old.metrics[rows]
            table.shape[took] = old.shape[rows]
            for i, j in zip(took.tolist(), rows.tolist(), strict=True):
                table.error[i], table.model[i] = old.error[j], old.model[j]
        return table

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

    def _write(
        self,
        planned: tuple[tuple[int, int, int], dict[str, Any]],
        path: Path,
        *,
        reuse: bool,
        known: dict[str, Stored] | None = None,
    ) -> None:
        """Write the dataset of the plan ``planned`` (plan.json's key, and the plan as
        :meth:`read_plan` has it) to ``path`` (module docstring): the small
        variables through xarray, then each done run's picture as one chunk, copied
        compressed from the old dataset when it is the same run in the same layout."""
        import h5netcdf

        plan_key, doc = planned
        runs = doc["runs"]
        ids = [run["id"] for run in runs]
        old = self._index() if reuse else None
        table = self._table(ids, old, known)
        axes = doc["axes"]
        shape = tuple(len(a["values"]) for a in axes)
        dims = tuple(a["name"] for a in axes)
        places = [tuple(run["index"]) for run in runs]
        flat: np.ndarray = (
            np.asarray(np.ravel_multi_index(np.array(places, dtype=np.int64).T, shape))
            if shape
            else np.zeros(len(runs), np.int64)
        )
        done = table.state == DONE
        largest = table.shape[done].max(axis=0) if done.any() else (0, 0, 0)
        height, width, columns = (int(v) for v in largest)
        size = math.prod(shape)

        def on_grid(values: Any, fill: Any, dtype: Any) -> np.ndarray:
            out = np.full(size, fill, dtype=dtype)
            out[flat] = values
            return out.reshape(shape)

        surface = np.full((size, columns), np.nan)
        reused = np.flatnonzero(done & (table.reused >= 0))
        if old is not None and reused.size:
            with h5py.File(self.dataset, "r") as f:
                before = f["surface"]
                stored = before[()].reshape(math.prod(before.shape[:-1]), before.shape[-1])
            rows = stored[old.grid[table.reused[reused]]]
            keep = min(columns, rows.shape[1])
            surface[flat[reused], :keep] = rows[:, :keep]
        for i, found in table.fresh.items():
            surface[flat[i], : found.surface.shape[0]] = found.surface
        names = np.array(STATES, dtype=object)
        data: dict[str, Any] = {
            "surface": ((*dims, "column"), surface.reshape((*shape, columns))),
            "status": (dims, on_grid(names[table.state], "missing", object)),
            "error": (dims, on_grid(np.array(table.error, dtype=object), "", object)),
            "run_id": (dims, on_grid(np.array(ids, dtype=object), "", object)),
            "model": (dims, on_grid(np.array(table.model, dtype=object), "", object)),
            **{
                name: (dims, on_grid(table.metrics[:, k], np.nan, float))
                for k, name in enumerate(METRICS)
            },
        }
        import xarray as xr

        coords: dict[str, Any] = {"rgb": ["r", "g", "b"]}
        for axis in axes:
            coords.update(_axis_coords(axis))
        files = doc.get("files")
        if not isinstance(files, dict):  # a plan written before it recorded them
            files = _portable_files(self.root, Path(doc["sweep"]), Path(doc["scene"]))
        attrs = {
            "Conventions": "CF-1.8",
            "title": f"sandpic sweep {Path(doc['sweep']).stem}",
            "description": doc["description"],
            **files,
        }
        dataset = describe(xr.Dataset(data, coords=coords, attrs=attrs))
        for axis in axes:
            for key in axis["keys"]:
                coord = dataset[key]
                coord.attrs["long_name"] = f"scene key {key} (sweep axis {axis['name']})"
                if coord.dtype.kind in "iuf":
                    coord.attrs["units"] = key_units(key)
            if axis["zipped"]:
                dataset[axis["name"]].attrs.update(
                    long_name=f"point of the zipped axis {axis['name']}", units="1"
                )
        _to_netcdf(dataset, path)
        chunk = (1,) * len(shape) + (height, width, 3)
        with h5netcdf.File(path, "a") as f:
            f.dimensions["y"], f.dimensions["x"] = height, width
            layout: dict[str, Any] = (
                {"chunks": chunk, "compression": "gzip", "compression_opts": 1}
                if height and width
                else {}
            )
            made = f.create_variable("image", (*dims, "y", "x", "rgb"), dtype=np.uint8, **layout)
            made.attrs.update(VARIABLES["image"])
        with h5py.File(path, "a") as f:
            image = f["image"]
            if old is not None and reused.size:
                with h5py.File(self.dataset, "r") as g:
                    before = g["image"]
                    same = before.chunks == chunk
                    old_shape = g["status"].shape
                    for i in reused.tolist():
                        at = np.unravel_index(old.grid[table.reused[i]], old_shape)
                        place = places[i]
                        if same:
                            mask, raw = before.id.read_direct_chunk((*at, 0, 0, 0))
                            image.id.write_direct_chunk((*place, 0, 0, 0), raw, mask)
                        else:
                            picture = before[tuple(at)]
                            h, w = (int(v) for v in table.shape[i, :2])
                            image[place] = _padded(picture[:h, :w], height, width)
            for i, found in table.fresh.items():
                picture = table.images.get(i)
                if picture is None:
                    with h5py.File(found.path, "r") as run:
                        picture = run["image"][()]
                image[places[i]] = _padded(picture, height, width)
            _Index.write(f, table, flat, plan_key, doc)


#: Bytes a grain's state takes in a run file: x, y (float64); class, colour, layer (uint8);
#: release index (int32).
GRAIN_BYTES = 8 + 8 + 1 + 1 + 1 + 4
#: Bytes of a run file besides its arrays: HDF5 and netCDF structure, provenance.
RUN_FILE_BYTES = 48 * 1024
#: Bytes of a run in the dataset besides its picture and surface: status, error, id,
#: model, metrics and the index.
DATASET_RUN_BYTES = 8 * len(METRICS) + 200


def disk_bytes(runs: Sequence[Run], keep: str) -> tuple[int, int]:
    """Upper bounds of the disk that ``runs`` take, kept as ``keep`` says: their run
    files, and the dataset (pictures padded to the largest). Arrays count uncompressed
    (zlib usually stores pictures and grain classes in less); frames are not counted, every
    flip's picture and surface are."""
    files = dataset_pixels = 0
    height = width = 0
    for run in runs:
        w, h = run.scene.window.width, run.scene.window.height
        flips = run.scene.flip_count
        copies = 1 + flips if flips > 1 else 1  # the last flip's, and every flip's
        size = RUN_FILE_BYTES + 3 * h * w * copies
        if keep != "image":
            size += 8 * w * copies
        if keep == "grains":
            size += GRAIN_BYTES * run.grains
        files += size
        height, width = max(height, h), max(width, w)
    dataset_pixels = len(runs) * (3 * height * width + (8 * width if keep != "image" else 0))
    return files, dataset_pixels + len(runs) * DATASET_RUN_BYTES


def size_text(n: float) -> str:
    """Bytes for people: ``1.4 GB``."""
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if n < 1000 or unit == "TB":
            return f"{n:,.0f} {unit}" if unit == "B" else f"{n:,.1f} {unit}"
        n /= 1000
    raise AssertionError  # unreachable


#: A run's status in the dataset and its index, by code.
STATES = ("missing", "done", "failed", "corrupt")
MISSING, DONE, FAILED, CORRUPT = range(4)
#: What decided a run's status: nothing, its run file, its failure record.
_NONE, _RUN_FILE, _ERROR_FILE = range(3)


@dataclass
class Table:
    """The state of some runs, in the order asked: status code (:data:`STATES`), error,
    model, metrics (:data:`METRICS` columns), image height and width and surface columns
    of a done run; ``key``, what decided it (nothing, the run file or the failure
    record, with that file's inode, size and modification time); ``reused``, its
    position in the old dataset's index when taken from there (-1 when read now);
    ``fresh``, the run files read now (or taken from their writers' reports), by
    position, and ``images``, the pictures that came with those reports."""

    ids: list[str]
    state: np.ndarray
    error: list[str]
    model: list[str]
    metrics: np.ndarray
    key: np.ndarray
    shape: np.ndarray
    reused: np.ndarray
    fresh: dict[int, RunFile]
    images: dict[int, np.ndarray]
    root: Path

    def status(self, i: int) -> str:
        return STATES[int(self.state[i])]

    def message(self, i: int) -> str:
        """The error of run ``i`` as ``status`` shows it (a corrupt run names its file)."""
        if self.state[i] == CORRUPT:
            return f"unreadable run file {self.root / (self.ids[i] + '.h5')}"
        return self.error[i]


@dataclass(frozen=True)
class _Listing:
    """One listing of a runs folder: what decides each run's status, by run id: its run
    file if there is one, else its failure record; as a row of :attr:`Table.key` (kind,
    with that file's inode, size and modification time)."""

    position: dict[str, int]
    key: np.ndarray

    @classmethod
    def of(cls, folder: Path) -> _Listing:
        ids: list[str] = []
        rows: list[tuple[int, int, int, int]] = []
        try:
            fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
        except (FileNotFoundError, NotADirectoryError):
            fd = -1
        if fd >= 0:
            try:
                stat = os.stat
                for name in os.listdir(fd):
                    if len(name) == 19 and name.endswith(".h5"):
                        kind = _RUN_FILE
                    elif len(name) == 27 and name.endswith(".error.json"):
                        kind = _ERROR_FILE
                    else:
                        continue
                    try:
                        st = stat(name, dir_fd=fd)
                    except FileNotFoundError:
                        continue
                    ids.append(name[:16])
                    rows.append((kind, st.st_ino, st.st_size, st.st_mtime_ns))
            finally:
                os.close(fd)
        if not _all_ids(ids):  # names that only look like ours
            keep = [i for i, run_id in enumerate(ids) if _ID.fullmatch(run_id)]
            ids, rows = [ids[i] for i in keep], [rows[i] for i in keep]
        rows.append((_NONE, 0, 0, 0))  # the last row: no file
        key = np.array(rows, dtype=np.int64).reshape(-1, 4)
        # a run file decides over a failure record of the same run: its row comes last
        order = np.argsort(key[:-1, 0] == _RUN_FILE, kind="stable").tolist()
        return cls({ids[i]: i for i in order}, key)

    def keys(self, run_ids: list[str]) -> np.ndarray:
        """The :attr:`Table.key` rows of ``run_ids``."""
        get, none = self.position.get, len(self.key) - 1
        return self.key[np.array([get(i, none) for i in run_ids], dtype=np.int64)]


#: The group of ``sweep.h5`` holding its index (not a netCDF group: xarray ignores it).
INDEX = "sandpic_index"
#: The attributes of its variables, as :data:`VARIABLES` has them for the dataset's; a
#: table of several units names them column by column (``column_units``).
_INDEX_ATTRS: dict[str, dict[str, Any]] = {
    "id": {"long_name": "run id, in plan order"},
    "grid": {"long_name": "flat place of the run on the sweep's axes", "units": "1"},
    "state": {"long_name": "state of the run", "flag_meanings": " ".join(STATES)},
    "error": {"long_name": "why the run failed"},
    "model": {"long_name": "deposit model that made the run"},
    "metrics": {
        "long_name": "metrics of the run: " + " ".join(METRICS),
        "units": "1",
        "column_units": [VARIABLES[m]["units"] for m in METRICS],
    },
    "key": {
        "long_name": "what decided the status (0 nothing, 1 run file, 2 failure record), "
        "with that file's inode, size and modification time",
        "units": "1",
        "column_units": ["1", "1", "byte", "ns"],
    },
    "shape": {
        "long_name": "picture height and width and surface columns of the run",
        "units": "px",
    },
}


@dataclass(frozen=True)
class _Index:
    """The index of a dataset: every run's id, place on the grid (flat) and the columns
    of its :class:`Table` row, in the plan's order."""

    position: dict[str, int]
    grid: np.ndarray
    state: np.ndarray
    error: list[str]
    model: list[str]
    metrics: np.ndarray
    key: np.ndarray
    shape: np.ndarray
    ids: list[str]
    #: the plan the dataset was made from: plan.json's inode, size and modification time,
    #: and its axes (None in an index that does not record them)
    plan_key: tuple[int, int, int] | None = None
    axes: list[dict[str, Any]] | None = None
    fixed: dict[str, Any] | None = None

    @classmethod
    def read(cls, path: Path) -> _Index | None:
        """The index of the dataset at ``path``; None if there is none or it is not one
        (the dataset is then rebuilt from the run files)."""
        try:
            with h5py.File(path, "r") as f:
                g = f[INDEX]
                ids = g["id"][()].astype("U16").tolist()
                plan = g.attrs.get("plan")
                plan_key = axes = fixed = None
                if plan is not None:
                    recorded = json.loads(plan)
                    plan_key, axes = tuple(recorded["key"]), recorded["axes"]
                    fixed = recorded["fixed"]
                index = cls(
                    position=dict(zip(ids, range(len(ids)), strict=True)),
                    grid=g["grid"][()],
                    state=g["state"][()],
                    error=list(g["error"].asstr()[()]),
                    model=list(g["model"].asstr()[()]),
                    metrics=g["metrics"][()],
                    key=g["key"][()],
                    shape=g["shape"][()],
                    ids=ids,
                    plan_key=plan_key,
                    axes=axes,
                    fixed=fixed,
                )
        except (OSError, KeyError, ValueError, TypeError):
            return None
        n = len(index.position)
        sizes = {len(index.grid), len(index.state), len(index.error), len(index.key)}
        return index if sizes == {n} else None

    @staticmethod
    def write(
        f: h5py.File,
        table: Table,
        flat: np.ndarray,
        plan_key: tuple[int, int, int],
        doc: dict[str, Any],
    ) -> None:
        g = f.create_group(INDEX)
        # browsing reads the plan from here (Store.plan_runs)
        plan = {"key": list(plan_key), "axes": doc["axes"], "fixed": _fixed(doc)}
        g.attrs["plan"] = json.dumps(plan)
        g["id"] = np.array(table.ids, dtype="S16")
        g["grid"] = flat
        g["state"] = table.state
        g.create_dataset("error", data=table.error, dtype=h5py.string_dtype())
        g.create_dataset("model", data=table.model, dtype=h5py.string_dtype())
        g["metrics"] = table.metrics
        g["key"] = table.key
        g["shape"] = table.shape
        g.attrs["metrics"] = list(METRICS)
        for name, attrs in _INDEX_ATTRS.items():
            g[name].attrs.update(attrs)
        g["state"].attrs["flag_values"] = np.arange(len(STATES), dtype=table.state.dtype)


def _encoding(ds: xr.Dataset) -> dict[str, dict[str, Any]]:
    """How a run file stores its variables: every array compressed."""
    return {str(name): _COMPRESSED for name in ds.data_vars if ds[name].ndim}


def _summary(ds: xr.Dataset, path: Path) -> RunFile:
    """The summary of the run file at ``path`` made from ``ds``."""
    shape = ds.image.shape
    return RunFile(
        path,
        (shape[0], shape[1], shape[2]),
        ds.surface.values if "surface" in ds else np.zeros(0),
        {name: float(ds[name].item()) for name in METRICS},
        str(ds.attrs.get("model", "")),
    )


def _small(ds: xr.Dataset) -> np.ndarray | None:
    """A run's picture, if small enough to travel with its report."""
    return ds.image.values if ds.image.nbytes <= SHIPPED_IMAGE_BYTES else None


def _to_netcdf(ds: xr.Dataset, path: Path, **kwargs: Any) -> None:
    """Write ``ds`` to ``path`` (h5netcdf) under xarray's lock of this process.

    Where a Dask client is active (a worker, or the process running a sweep), xarray
    would take a ``distributed.Lock`` named after the file: a round trip to the scheduler
    for every write, and a semaphore the scheduler keeps for every file ever written.
    Every file here has one writer (a temporary name, then renamed), so HDF5's lock of
    this process, which xarray takes in any case, is all a write needs.
    """
    import dask

    with dask.config.set(scheduler="synchronous"):  # xarray's lock: a threading one
        ds.to_netcdf(path, engine="h5netcdf", **kwargs)


def _portable_files(
    root: Path, sweep: Path, scene: Path, digest: Callable[[Path], str] | None = None
) -> dict[str, str]:
    """Where a sweep's files are, with no path of the machine that ran it: the sweep file
    relative to the results folder ``root``, the base scene relative to the sweep file,
    and (with ``digest``, while the files are there) their contents' hashes."""
    out = {
        "sweep": os.path.relpath(sweep.absolute(), root.absolute()),
        "scene": os.path.relpath(scene.absolute(), sweep.absolute().parent),
    }
    if digest is not None:
        out["sweep_sha256"], out["scene_sha256"] = digest(sweep), digest(scene)
    return out


def _read_run(path: Path, run_id: str) -> RunFile | None:
    """The summary of the run file at ``path`` (:meth:`Store.read_run`)."""
    try:
        with h5py.File(path, "r") as f:
            if _text(f.attrs.get("run_id")) != run_id:
                return None
            shape = f["image"].shape
            surface = f["surface"][()] if "surface" in f else np.zeros(0)
            metrics = {name: float(f[name][()]) for name in METRICS}
            model = _text(f.attrs.get("model")) or ""
    except (OSError, KeyError, ValueError):
        return None
    return RunFile(path, (shape[0], shape[1], shape[2]), surface, metrics, model)


def _read_failure(path: Path, run_id: str) -> str | None:
    """The error recorded at ``path`` for ``run_id``, or None if it is not a record of
    that run (:meth:`Store.failures`)."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        if doc["id"] == run_id:
            return str(doc["error"])
    except (OSError, ValueError, KeyError, TypeError):
        pass
    return None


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
    if _indices_fit(doc["runs"], sizes):
        return None
    for i, run in enumerate(doc["runs"]):
        index = run["index"]
        if len(index) != len(sizes) or not all(
            type(k) is int and 0 <= k < n for k, n in zip(index, sizes, strict=True)
        ):
            return f"runs[{i}].index: must be a place on the axes, got {index}"
    return None


def _indices_fit(runs: list[dict[str, Any]], sizes: list[int]) -> bool:
    """Whether every run's index is a place on axes of ``sizes`` (whole numbers, one an
    axis, in range), checked as one array; :func:`_plan_problem` names the first that is
    not."""
    if not runs or not sizes:
        return all(r["index"] == [] for r in runs)
    try:
        index = np.array([r["index"] for r in runs])
    except ValueError:  # ragged
        return False
    if index.dtype.kind != "i" or index.shape != (len(runs), len(sizes)):
        return False
    return bool(((index >= 0) & (index < np.array(sizes))).all())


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


def _padded(picture: np.ndarray, height: int, width: int) -> np.ndarray:
    """A picture at the top left of a black ``height x width`` one."""
    out = np.zeros((height, width, 3), dtype=np.uint8)
    out[: picture.shape[0], : picture.shape[1]] = picture
    return out


def _text(v: Any) -> str | None:
    if isinstance(v, bytes):
        return v.decode()
    return None if v is None else str(v)
