"""The results folder itself (:class:`Store`): where each of its files is, and the
methods that write and read them, each file it writes or removes sent on to the URL
the folder may be the local copy of (:class:`Remote`)."""

from __future__ import annotations

import json
import os
import secrets
from collections.abc import Iterable, Sequence
from dataclasses import replace
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from sandpic.files import write_atomic
from sandpic.scene import SceneError
from sandpic.sweep.plan import Plan, Run
from sandpic.sweep.store.dataset import consolidate
from sandpic.sweep.store.disk import check_disk
from sandpic.sweep.store.index import _Index
from sandpic.sweep.store.plan_file import PlanRuns, _fixed, _plan_problem, plan_text
from sandpic.sweep.store.runs import (
    _ID,
    RunFile,
    Shipped,
    Stored,
    _all_ids,
    _encoding,
    _read_failure,
    _read_run,
    _small,
    _summary,
    netcdf_bytes,
)
from sandpic.sweep.store.status import read_table
from sandpic.sweep.store.table import Table

if TYPE_CHECKING:  # imported where used: browsing reads no dataset
    import xarray as xr


class Remote(Protocol):
    """The results folder at a URL that a store is the local copy of, as the store uses
    it (:class:`sandpic.sweep.remote.Mirror` is one)."""

    url: str
    #: Why the URL could not be written mid-sweep (one line), once it could not.
    lost: str | None

    def put(self, path: Path) -> None:
        """Send the local copy's file ``path`` to the URL, whole."""

    def remove(self, path: Path) -> None:
        """Remove the file ``path`` of the local copy from the URL, if it is there."""

    def close(self) -> None:
        """Leave the local copy: another process may bring it up to date now."""

    def send_unsent(self) -> None:
        """Send the files of the copy that the URL does not hold as they are."""

    def unsent_runs(self) -> int:
        """How many run files the copy holds that the URL does not."""


class Store:
    """A sweep's results folder (:mod:`sandpic.sweep.store`)."""

    def __init__(self, root: str | Path, *, mirror: Remote | None = None) -> None:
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
        text = plan_text(plan, self.root)
        self.runs.mkdir(parents=True, exist_ok=True)
        self._wrote(write_atomic(self.plan_file, lambda tmp: tmp.write_text(text)))

    def write_run(self, ds: xr.Dataset) -> Path:
        """Store a finished run (from :func:`sandpic.sweep.task.execute`); clears its
        failure record."""
        return self._put_run(str(ds.attrs["run_id"]), netcdf_bytes(ds, encoding=_encoding(ds)))

    def _put_run(self, run_id: str, data: bytes) -> Path:
        """Write a run file whole (a temporary name, then renamed); clears its failure
        record. Returns its path."""
        path = self.run_path(run_id)
        write_atomic(path, lambda tmp: tmp.write_bytes(data))
        self.error_path(run_id).unlink(missing_ok=True)
        return path

    def receive(self, result: Stored | Shipped) -> Stored | None:
        """Take in what a worker returned for a run: a run file it shipped
        (:class:`Shipped`) is written here under a temporary name and renamed, its
        failure record cleared; the report of one it wrote (:class:`Stored`) is kept if
        that file is here, as the worker left it; else None (the worker wrote where this
        process does not see it). Either is then sent to the URL of a local copy; where
        another machine had stored the run there first, its file replaces this one, and
        the report returned, of the file as it was, no longer matches the file."""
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
        path = self._put_run(result.run_id, result.data)
        st = os.stat(path)  # before it is sent: another writer's may replace it
        self._wrote(path)
        self._removed(self.error_path(result.run_id))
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
        check_disk(self.root, plan, todo)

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
        data = self._build(planned, reuse=not rebuild, known=known)
        write_atomic(self.dataset, lambda tmp: tmp.write_bytes(data))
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
        import io

        import xarray as xr

        data = self._build(self._plan_keyed(), reuse=False)
        with xr.open_dataset(io.BytesIO(data), engine="h5netcdf") as ds:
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
        return read_table(self.runs, ids, self._index() if reuse else None)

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

    def _build(
        self,
        planned: tuple[tuple[int, int, int], dict[str, Any]],
        *,
        reuse: bool,
        known: dict[str, Stored] | None = None,
    ) -> bytes:
        """The dataset file of the plan ``planned`` (plan.json's key, and the plan as
        :meth:`read_plan` has it), made in memory (:func:`consolidate`), taking what it
        can from the old dataset's index when ``reuse``, and from the writers' reports
        ``known``."""
        old = self._index() if reuse else None
        table = read_table(self.runs, [run["id"] for run in planned[1]["runs"]], old, known)
        return consolidate(planned, table, old, previous=self.dataset, root=self.root)
