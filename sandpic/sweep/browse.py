"""Browsing results: a sweep's runs as records, filtered and sorted; runs found by id prefix.

A record is one planned run: its id, its values by dotted key, ``status`` (done, failed,
corrupt or missing, as :meth:`~sandpic.sweep.store.Store.status` has them), ``error`` (why it
failed), ``model`` and the metrics of :data:`METRICS`
(None where the run is not stored). Reads go through :class:`~sandpic.sweep.store.Store`
and never write.
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sandpic.scene import SceneError
from sandpic.sweep.spec import label_of
from sandpic.sweep.store import METRICS, STATES, Store

__all__ = [
    "Filter",
    "find_run",
    "open_results",
    "parse_filter",
    "records",
    "results_folders",
    "select",
]

_HEX = re.compile(r"[0-9a-f]+")
#: Metrics that count things: whole numbers.
COUNTS = ("steps", "body_steps", "grains")


def open_results(path: str | Path) -> Store:
    """The store of a results folder, or of the folder holding a dataset file."""
    path = Path(path)
    if path.is_file():
        path = path.parent
    store = Store(path)
    store.read_plan()  # one clear line if it is not a results folder
    return store


def records(store: Store) -> list[dict[str, Any]]:
    """Every planned run of ``store`` as a record (module docstring), in plan order.

    Read from the dataset's index and one listing of the runs folder: only the run
    files and failure records that are not the ones the dataset was made from are read
    (:meth:`~sandpic.sweep.store.Store.table`), so a dataset kept up to date makes this
    one file read however many runs there are.
    """
    runs = store.read_plan()["runs"]
    table = store.table([run["id"] for run in runs])
    columns = []  # each metric for every run, as a record has it
    for k, name in enumerate(METRICS):
        column = table.metrics[:, k]
        missing = np.isnan(column)
        whole = np.where(missing, 0, column).astype(np.int64) if name in COUNTS else column
        shown: list[Any] = whole.tolist()
        for i in np.flatnonzero(missing).tolist():
            shown[i] = None
        columns.append(shown)
    states = [STATES[s] for s in table.state.tolist()]
    out = []
    for i, (run, *metrics) in enumerate(zip(runs, *columns, strict=True)):
        values = run["values"]
        record: dict[str, Any] = {"id": run["id"], **values, "status": states[i]}
        record["error"] = table.message(i) if states[i] == "corrupt" else table.error[i]
        record["model"] = table.model[i] or values.get("physics.model", "")
        record.update(zip(METRICS, metrics, strict=True))
        out.append(record)
    return out


@dataclass(frozen=True)
class Filter:
    """``key=value`` (equal), or ``key=lo..hi`` (inclusive; either end may be left out)."""

    key: str
    value: Any = None
    low: float | None = None
    high: float | None = None

    def keeps(self, record: dict[str, Any]) -> bool:
        v = record.get(self.key)
        if self.low is not None or self.high is not None:
            if not isinstance(v, int | float) or isinstance(v, bool):
                return False
            return (self.low is None or v >= self.low) and (self.high is None or v <= self.high)
        if isinstance(v, int | float) and isinstance(self.value, int | float):
            return math.isclose(v, self.value, rel_tol=1e-12, abs_tol=0.0)
        return label_of(v) == label_of(self.value)


def parse_filter(text: str, known: Iterable[str]) -> Filter:
    """A ``--where`` filter; :class:`SceneError` naming it if it is malformed or its key
    is not one of ``known``."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    known = list(known)
    if not sep or not key:
        raise SceneError(f"--where {text}: expected key=value or key=low..high")
    if key not in known:
        raise SceneError(f"--where {text}: unknown key {key!r} (known: {', '.join(known)})")
    if ".." in raw:
        lo, _, hi = raw.partition("..")
        try:
            low = float(lo) if lo.strip() else None
            high = float(hi) if hi.strip() else None
        except ValueError:
            raise SceneError(f"--where {text}: a range needs numbers, low..high") from None
        return Filter(key, low=low, high=high)
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return Filter(key, value)


def select(
    rows: list[dict[str, Any]],
    filters: Sequence[Filter],
    sort: str | None = None,
    *,
    reverse: bool = False,
) -> list[dict[str, Any]]:
    """The records every filter keeps, sorted by the key ``sort`` (runs without a value
    for it last, whichever the direction)."""
    kept = [r for r in rows if all(f.keeps(r) for f in filters)]
    if sort is None:
        return kept
    present = [r for r in kept if r.get(sort) is not None]
    absent = [r for r in kept if r.get(sort) is None]
    present.sort(key=lambda r: _sortable(r[sort]), reverse=reverse)
    return present + absent


def _sortable(v: Any) -> tuple[int, Any]:
    if isinstance(v, int | float) and not isinstance(v, bool):
        return (0, v)
    return (1, label_of(v))


def results_folders(given: Sequence[Path]) -> list[Path]:
    """The results folders to look for runs in: those given, else every folder under
    ``./results`` that holds a sweep's plan (``sweep run``'s default ``--out``)."""
    if given:
        return [open_results(p).root for p in given]
    return sorted(p.parent for p in Path("results").glob("*/plan.json"))


def find_run(prefix: str, roots: Sequence[Path]) -> tuple[Store, str]:
    """The results folder and full id of the one stored run whose id starts with
    ``prefix``; :class:`SceneError` if none or several do."""
    if not _HEX.fullmatch(prefix):
        raise SceneError(f"{prefix}: not a run id or prefix (hex digits)")
    matches = sorted(
        {
            (store.root, path.name[: -len(".h5")])
            for store in map(Store, roots)
            for path in store.runs.glob(f"{prefix}*.h5")
        }
    )
    if not matches:
        where = ", ".join(map(str, roots)) or "no results folder"
        raise SceneError(f"{prefix}: unknown run id (looked in {where})")
    ids = sorted({run_id for _, run_id in matches})
    if len(ids) > 1:
        raise SceneError(f"{prefix}: ambiguous prefix: {', '.join(ids)}")
    return Store(matches[0][0]), ids[0]
