"""Reading the states of runs (:class:`Table`) from one listing of the runs folder: what
the dataset's index says of the files it was made from, the rest read from the files."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sandpic.sweep.store.index import _Index
from sandpic.sweep.store.runs import _ID, RunFile, Stored, _all_ids, _read_failure, _read_run
from sandpic.sweep.store.table import CORRUPT, DONE, FAILED, Table
from sandpic.sweep.store.variables import METRICS

#: What decided a run's status: nothing, its run file, its failure record.
_NONE, _RUN_FILE, _ERROR_FILE = range(3)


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


def read_table(
    runs: Path, ids: list[str], old: _Index | None, known: dict[str, Stored] | None = None
) -> Table:
    """The state of the runs ``ids`` of the runs folder ``runs`` (:class:`Table`), from one
    listing of it: a run whose file or failure record is the one the index ``old`` was made
    from is taken from there, a run file of which ``known`` holds its writer's report
    (:class:`Stored`) from that report, the others are read (:meth:`Store.table`)."""
    listing = _Listing.of(runs)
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
        root=runs,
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
                found = _read_run(runs / f"{run_id}.h5", run_id)
            if found is None:
                table.state[i], table.error[i] = CORRUPT, "unreadable run file"
            else:
                table.state[i], table.model[i] = DONE, found.model
                table.metrics[i] = [found.metrics[name] for name in METRICS]
                table.shape[i] = (*found.image_shape[:2], found.surface.shape[0])
                table.fresh[i] = found
        elif key[0] == _ERROR_FILE:
            error = _read_failure(runs / f"{run_id}.error.json", run_id)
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
