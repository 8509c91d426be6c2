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
from sandpic.sweep.spec import label_of, palette_name, value_text
from sandpic.sweep.store import METRICS, STATES, Store

__all__ = [
    "Filter",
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
    """The store of a results folder, or of the folder holding a dataset file; a sweep
    or scene file (TOML) given instead is refused with one line saying where its results
    are (:class:`SceneError`)."""
    path = Path(path)
    if path.is_file() and path.suffix.lower() == ".toml":
        raise SceneError(_not_results(path))
    if path.is_file():
        path = path.parent
    store = Store(path)
    store.read_plan()  # one clear line if it is not a results folder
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
        if isinstance(self.value, str) and not isinstance(v, str) and v is not None:
            return palette_name(v) == self.value  # a palette by its short name
        return label_of(v) == label_of(self.value)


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
    present = [] if rows is None else [r[key] for r in rows if r.get(key) is not None]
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
    if rows is None or any(found.keeps(r) for r in rows):
        return found
    if numbers and not _is_number(value):
        raise SceneError(f"--where {text}: {key} is a number, got {raw.strip()!r}")
    taken = list(STATES) if key == "status" else present
    hint = case_hint(value_text(value), [value_text(v) for v in taken])
    if hint:
        raise SceneError(f"--where {text}: no run has this value{hint}")
    if (key == "status" and value not in STATES) or key in set(axes):
        raise SceneError(f"--where {text}: not a value of {key} (values: {_listed(taken)})")
    return found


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
