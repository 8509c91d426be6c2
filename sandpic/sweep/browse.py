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
from typing import Any, overload

import numpy as np

from sandpic.scene import SceneError
from sandpic.sweep.spec import label_of, palette_name, value_text
from sandpic.sweep.store import METRICS, STATES, PlanRuns, Store, Table

__all__ = [
    "Filter",
    "Records",
    "case_hint",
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
    """The store of a results folder, or of the folder holding a dataset file, or of the
    local copy of the one at an fsspec URL, brought up to date
    (:func:`sandpic.sweep.remote.open_store`); a sweep or scene file (TOML) given instead
    is refused with one line saying where its results are (:class:`SceneError`)."""
    from sandpic.sweep.remote import is_url, open_store

    if is_url(path):
        remote: Store = open_store(str(path))
        remote.plan_runs()
        return remote
    path = Path(path)
    if path.is_file() and path.suffix.lower() == ".toml":
        raise SceneError(_not_results(path))
    if path.is_file():
        path = path.parent
    store = Store(path)
    store.plan_runs()  # one clear line if it is not a results folder
    return store


def _not_results(path: Path) -> str:
    """What to say of a TOML file given where a results folder is expected."""
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        doc = {}
    if "scene" not in doc:
        return (
            f"{path}: is a scene file, not a results folder "
            f"(sandpic render {path} -o PICTURE.png renders it)"
        )
    made = Path("results") / path.stem  # where ``sweep run`` puts them by default
    if (made / "plan.json").is_file():
        return f"{path}: is a sweep file, not a results folder; its results are in {made}"
    return (
        f"{path}: is a sweep file, not a results folder; sandpic sweep run {path} writes "
        f"its results to {made} (or --out DIR), then browse that folder"
    )


def records(store: Store) -> Records:
    """Every planned run of ``store`` as a record (module docstring), in plan order.

    Read from the dataset's index and one listing of the runs folder: only the run
    files and failure records that are not the ones the dataset was made from are read
    (:meth:`~sandpic.sweep.store.Store.table`), so a dataset kept up to date makes this
    one file read however many runs there are.
    """
    plan = store.plan_runs()
    return Records(plan, store.table(plan.ids))


class Records(Sequence[dict[str, Any]]):
    """The records of a sweep's planned runs, in plan order, each made when it is first
    asked for. :func:`select` tests a filter on a column (:meth:`keeps`) rather than on
    every record: an axis's key through each run's place on the axes (the plan's
    ``index``), a metric as an array. So a filtered browse of a large sweep makes only
    the records it keeps."""

    def __init__(self, plan: PlanRuns, table: Table) -> None:
        self._plan = plan
        self._table = table
        #: by axis key: the axis's place, the key's place in its points, and the points
        self._axes = {
            key: (k, j, axis["values"])
            for k, axis in enumerate(plan.axes)
            for j, key in enumerate(axis["keys"])
        }
        self._states = [STATES[s] for s in table.state.tolist()]
        self._metrics: list[list[Any]] | None = None
        self._made: dict[int, dict[str, Any]] = {}

    def __len__(self) -> int:
        return len(self._plan.ids)

    @overload
    def __getitem__(self, i: int) -> dict[str, Any]: ...

    @overload
    def __getitem__(self, i: slice) -> list[dict[str, Any]]: ...

    def __getitem__(self, i: int | slice) -> dict[str, Any] | list[dict[str, Any]]:
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(len(self)))]
        if not -len(self) <= i < len(self):
            raise IndexError(i)
        i %= len(self)
        record = self._made.get(i)
        if record is None:
            record = self._made[i] = self._record(i)
        return record

    def _record(self, i: int) -> dict[str, Any]:
        status, table = self._states[i], self._table
        values = self._plan.values(i)
        record: dict[str, Any] = {"id": self._plan.ids[i], **values, "status": status}
        record["error"] = table.message(i) if status == "corrupt" else table.error[i]
        record["model"] = table.model[i] or values.get("physics.model", "")
        record.update(zip(METRICS, (column[i] for column in self._metric_columns()), strict=True))
        return record

    def _metric_columns(self) -> list[list[Any]]:
        """Each metric of every run, as a record has it (None where not stored)."""
        if self._metrics is None:
            self._metrics = []
            for k, name in enumerate(METRICS):
                column = self._table.metrics[:, k]
                missing = np.isnan(column)
                whole = np.where(missing, 0, column).astype(np.int64)
                shown: list[Any] = (whole if name in COUNTS else column).tolist()
                for i in np.flatnonzero(missing).tolist():
                    shown[i] = None
                self._metrics.append(shown)
        return self._metrics

    def _places(self, k: int) -> np.ndarray:
        """The place of every run on axis ``k``."""
        return self._plan.places[:, k]

    def taken(self, key: str) -> list[Any]:
        """The values that ``key`` takes in the records, each once (None included where
        a record has none)."""
        if key in self._axes:
            _, j, points = self._axes[key]
            return [point[j] for point in points]
        column = self._column(key)
        try:
            return list(dict.fromkeys(column))
        except TypeError:  # lists (palettes): one of each by their canonical text
            return list({label_of(v): v for v in column}.values())

    @property
    def axis_keys(self) -> list[str]:
        """The keys of the sweep's axes, in the plan's order."""
        return list(self._axes)

    def keys(self) -> list[str]:
        """The keys of a record, as every record has them."""
        return list(self[0]) if self else []

    def _column(self, key: str) -> list[Any]:
        if key in METRICS:
            return self._metric_columns()[METRICS.index(key)]
        if key == "id":
            return list(self._plan.ids)
        if key == "status":
            return self._states
        if key in ("error", "model"):
            return [self[i][key] for i in range(len(self))]
        return [self._plan.values(i).get(key) for i in range(len(self))]

    def keeps(self, f: Filter) -> np.ndarray:
        """Whether ``f`` keeps each record (booleans, in plan order)."""
        if f.key in self._axes:  # each point tested once
            k, j, points = self._axes[f.key]
            kept = np.array([f.keeps_value(point[j]) for point in points], dtype=bool)
            return kept[self._places(k)] if len(self) else np.zeros(0, dtype=bool)
        if f.key in METRICS and f.numeric():
            return f.keeps_numbers(self._table.metrics[:, METRICS.index(f.key)])
        return np.fromiter(map(f.keeps_value, self._column(f.key)), dtype=bool, count=len(self))


@dataclass(frozen=True)
class Filter:
    """``key=value`` (equal), or ``key=lo..hi`` (inclusive; either end may be left out)."""

    key: str
    value: Any = None
    low: float | None = None
    high: float | None = None

    def keeps(self, record: dict[str, Any]) -> bool:
        return self.keeps_value(record.get(self.key))

    def keeps_value(self, v: Any) -> bool:
        """Whether a record whose value of the key is ``v`` is kept."""
        if self.low is not None or self.high is not None:
            if not isinstance(v, int | float) or isinstance(v, bool):
                return False
            return (self.low is None or v >= self.low) and (self.high is None or v <= self.high)
        if isinstance(v, int | float) and isinstance(self.value, int | float):
            return math.isclose(v, self.value, rel_tol=1e-12, abs_tol=0.0)
        if isinstance(self.value, str) and not isinstance(v, str) and v is not None:
            return palette_name(v) == self.value  # a palette by its short name
        return label_of(v) == label_of(self.value)

    def numeric(self) -> bool:
        """Whether this filter is a range or a number (:meth:`keeps_numbers` applies)."""
        return self.low is not None or self.high is not None or isinstance(self.value, int | float)

    def keeps_numbers(self, column: np.ndarray) -> np.ndarray:
        """:meth:`keeps_value` of each number of ``column`` (NaN: no value, not kept),
        for a :meth:`numeric` filter."""
        present = ~np.isnan(column)
        if self.low is not None or self.high is not None:
            low = -np.inf if self.low is None else self.low
            high = np.inf if self.high is None else self.high
            return present & (column >= low) & (column <= high)
        value = float(self.value)  # math.isclose(v, value, rel_tol=1e-12, abs_tol=0)
        near = np.abs(column - value) <= 1e-12 * np.maximum(np.abs(column), abs(value))
        return present & ((column == value) | near)


def parse_filter(
    text: str,
    known: Iterable[str],
    *,
    rows: Sequence[dict[str, Any]] | None = None,
    axes: Iterable[str] = (),
) -> Filter:
    """A ``--where`` filter; :class:`SceneError` naming it if it is malformed or its key
    is not one of ``known``.

    With the records ``rows`` it is also checked against the values its key takes:
    a range needs numbers on both sides, low <= high and a key whose values are numbers;
    a value must be a number where the key's values are; and a value that no run has is
    refused when the key is an axis of ``axes`` or ``status`` (naming the values it
    takes), or when it differs from one only in case (naming that one)."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    known = list(known)
    if not sep or not key:
        raise SceneError(f"--where {text}: expected key=value or key=low..high")
    if key not in known:
        hint = case_hint(key, known)
        raise SceneError(f"--where {text}: unknown key {key!r}{hint} (known: {', '.join(known)})")
    taken = _taken(rows, key)
    present = [v for v in taken if v is not None]
    numbers = bool(present) and all(_is_number(v) for v in present)
    if ".." in raw:
        lo, _, hi = raw.partition("..")
        try:
            low = float(lo) if lo.strip() else None
            high = float(hi) if hi.strip() else None
        except ValueError:
            raise SceneError(f"--where {text}: a range needs numbers, low..high") from None
        if low is None and high is None:
            raise SceneError(f"--where {text}: a range needs at least one end, low..high")
        if low is not None and high is not None and low > high:
            raise SceneError(
                f"--where {text}: empty range, {lo.strip()} > {hi.strip()} "
                f"(low..high: {hi.strip()}..{lo.strip()})"
            )
        if present and not numbers:
            raise SceneError(
                f"--where {text}: {key} is not a number; a range needs one "
                f"(values: {_listed(present)})"
            )
        return Filter(key, low=low, high=high)
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    found = Filter(key, value)
    if rows is None or any(map(found.keeps_value, taken)):
        return found
    if numbers and not _is_number(value):
        raise SceneError(f"--where {text}: {key} is a number, got {raw.strip()!r}")
    values = list(STATES) if key == "status" else present
    hint = case_hint(value_text(value), [value_text(v) for v in values])
    if hint:
        raise SceneError(f"--where {text}: no run has this value{hint}")
    if (key == "status" and value not in STATES) or key in set(axes):
        raise SceneError(f"--where {text}: not a value of {key} (values: {_listed(values)})")
    return found


def _taken(rows: Sequence[dict[str, Any]] | None, key: str) -> list[Any]:
    """The values of ``key`` in ``rows`` (each once from :class:`Records`)."""
    if rows is None:
        return []
    if isinstance(rows, Records):
        return rows.taken(key)
    return [r.get(key) for r in rows]


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def case_hint(given: str, names: Iterable[str]) -> str:
    """``"; did you mean 'x'?"`` when ``given`` is one of ``names`` but for case."""
    for name in dict.fromkeys(names):
        if name != given and name.lower() == given.lower():
            return f"; did you mean {name!r}?"
    return ""


def _listed(values: Sequence[Any], most: int = 12) -> str:
    """The distinct values, as a table shows them, the first ``most`` of them."""
    texts = list(dict.fromkeys(value_text(v) for v in values))
    more = f", ... ({len(texts) - most} more)" if len(texts) > most else ""
    return ", ".join(texts[:most]) + more


def select(
    rows: Sequence[dict[str, Any]],
    filters: Sequence[Filter],
    sort: str | None = None,
    *,
    reverse: bool = False,
) -> list[dict[str, Any]]:
    """The records every filter keeps, sorted by the key ``sort`` (runs without a value
    for it last, whichever the direction)."""
    if isinstance(rows, Records):  # by column
        mask = np.ones(len(rows), dtype=bool)
        for f in filters:
            mask &= rows.keeps(f)
        kept = [rows[i] for i in np.flatnonzero(mask).tolist()]
    else:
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


def results_folders(given: Sequence[str | Path]) -> list[Path]:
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
    if not roots:
        raise SceneError(
            f"{prefix}: no results folder to look in (none under ./results); "
            f"give one with --results DIR"
        )
    if not matches:
        where = ", ".join(map(str, roots))
        raise SceneError(f"{prefix}: unknown run id (looked in {where}; --results DIR adds one)")
    ids = sorted({run_id for _, run_id in matches})
    if len(ids) > 1:
        raise SceneError(f"{prefix}: ambiguous prefix: {', '.join(ids)}")
    return Store(matches[0][0]), ids[0]
