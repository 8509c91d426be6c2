"""Reading a sweep's results: what ``browse``, ``compare`` and ``catalog`` do, shared by
the command line and the ``ds.sandpic`` accessor (:mod:`sandpic.api.accessor`) so that
both check their input alike and refuse it with the same one line
(:class:`~sandpic.scene.SceneError`). Nothing here writes into a results folder.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sandpic.scene import SceneError
from sandpic.sweep.browse import case_hint, parse_filter, records, select
from sandpic.sweep.browse import open_results as open_store
from sandpic.sweep.store import METRICS, Store

if TYPE_CHECKING:
    import xarray as xr

    from sandpic.sweep.catalog_entries import Grid

__all__ = [
    "COLUMNS",
    "browse",
    "compare_runs",
    "make_catalog",
    "open_run",
    "store_of",
    "where_texts",
]

#: Columns after the axis keys in the browse table (``--json`` and the DataFrame give
#: every field).
COLUMNS = ("status", "model", "wall_time", "grains")


def store_of(ds: xr.Dataset) -> Store:
    """The results folder a dataset of :func:`open_results` was read from (the local copy,
    for one at a URL); :class:`SceneError` for a dataset read from no file."""
    source = ds.encoding.get("source")
    if not source:
        raise SceneError(
            "this dataset was not read from a results folder (sandpic.open_results opens one)"
        )
    return Store(Path(source).parent)


def where_texts(where: Mapping[str, Any] | Sequence[str] | None) -> list[str]:
    """Filters as ``--where`` takes them: ``"key=value"`` texts as they are; a mapping's
    ``key: value`` as ``key=value`` (a value as TOML writes it), and ``key: slice(lo,
    hi)`` as the range ``key=lo..hi`` (inclusive; either end may be None).

    >>> where_texts({"physics.friction": 0.4, "colours": "sunset", "wall_time": slice(None, 2)})
    ['physics.friction=0.4', 'colours="sunset"', 'wall_time=..2']
    """
    if where is None:
        return []
    if isinstance(where, str):
        return [where]
    if not isinstance(where, Mapping):
        return [str(w) for w in where]
    texts = []
    for key, value in where.items():
        if isinstance(value, slice):
            low = "" if value.start is None else repr(value.start)
            high = "" if value.stop is None else repr(value.stop)
            texts.append(f"{key}={low}..{high}")
        else:
            texts.append(f"{key}={json.dumps(value)}")
    return texts


def browse(
    store: Store,
    where: Sequence[str] = (),
    sort: str | None = None,
    *,
    reverse: bool = False,
    ids: Iterable[str] | None = None,
) -> tuple[list[dict[str, Any]], list[str]]:
    """The records ``sandpic browse`` lists (:func:`sandpic.sweep.browse.records`): those
    every ``--where`` text keeps (and, given ``ids``, of those runs), sorted by ``sort``;
    and the columns of its table."""
    every = records(store)
    axes = every.axis_keys
    known = every.keys() if every else ["id", *axes, *COLUMNS, "error", *METRICS]
    filters = [parse_filter(text, known, rows=every, axes=axes) for text in where]
    if sort is not None and sort not in known:
        hint = case_hint(sort, known)
        raise SceneError(f"--sort {sort}: unknown key{hint} (known: {', '.join(known)})")
    rows = select(every, filters, sort, reverse=reverse)
    if ids is not None:
        chosen = set(ids)
        rows = [r for r in rows if r["id"] in chosen]
    columns = ["id", *axes, *COLUMNS]
    if sort is not None and sort not in columns:
        columns.append(sort)  # what the rows are in the order of is shown
    if "error" not in columns and any(row.get("error") for row in rows):
        columns.append("error")
    return rows, columns


def open_run(prefix: str, given: Sequence[str | Path]) -> xr.Dataset:
    """The stored run an id prefix names, loaded (the file is closed again), from the
    results folders ``given`` (default: every one under ``./results``); a file that is not
    a whole run file of that id (truncated, or another run's) is refused."""
    import xarray as xr

    from sandpic.sweep.browse import find_run, results_folders

    store, run_id = find_run(prefix, results_folders(given))
    path = store.run_path(run_id)
    if store.read_run(run_id) is None:
        raise SceneError(f"{path}: unreadable run file: not a whole run file of run {run_id}")
    try:
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            return ds.load()
    except (OSError, ValueError) as exc:
        raise SceneError(f"{path}: unreadable run file: {exc}") from None


def compare_runs(
    a: str, b: str, out: Path, *, results: Sequence[str | Path] = (), flip: int | None = None
) -> dict[str, Any]:
    """``sandpic compare A B -o OUT``: write the two runs side by side into ``out``
    (:func:`sandpic.sweep.compare.compare`) and return the report; runs by id prefix in
    ``results`` (default: every folder under ``./results``), at flip ``flip`` (default
    the last)."""
    from sandpic.sweep.browse import results_folders
    from sandpic.sweep.compare import at_flip, compare

    if out.exists() and not out.is_dir():
        raise SceneError(f"{out}: -o: is not a folder")
    for root in results_folders(results):  # reading never writes into a results folder
        if out.resolve().is_relative_to(root.resolve()):
            raise SceneError(f"{out}: -o: must be outside the results folder {root}")
    run_a, run_b = open_run(a, results), open_run(b, results)
    if flip is not None:
        for ds in (run_a, run_b):
            count = ds.sizes.get("flip", 1)
            if not 1 <= flip <= count:
                raise SceneError(
                    f"--flip {flip}: run {ds.attrs['run_id']} has "
                    f"{count} flip{'s' if count > 1 else ''}"
                )
        run_a, run_b = at_flip(run_a, flip), at_flip(run_b, flip)
    try:
        return compare(run_a, run_b, out)
    except OSError as exc:
        raise SceneError(f"cannot write output: {exc}") from None


def make_catalog(
    results: str | Path | Store,
    out: Path,
    *,
    rows: str | None = None,
    cols: str | None = None,
    where: Sequence[str] = (),
    pdf: bool = False,
    ids: Iterable[str] | None = None,
) -> tuple[dict[str, Any], Grid]:
    """``sandpic catalog DIR -o OUT``: write the catalog of the runs every ``--where`` text
    keeps (and, given ``ids``, of those runs) into ``out``
    (:func:`sandpic.sweep.catalog.write_catalog`); returns what it made and its grid."""
    from sandpic.sweep.catalog import layout, write_catalog

    store = results if isinstance(results, Store) else open_store(results)
    label = store.name if isinstance(results, Store) else str(results)
    if out.exists() and not out.is_dir():
        raise SceneError(f"{out}: -o: is not a folder")
    if out.resolve().is_relative_to(store.root.resolve()):
        raise SceneError(f"{out}: -o: must be outside the results folder {store.root}")
    every = records(store)
    known = every.keys()
    axes = {axis["name"]: tuple(axis["keys"]) for axis in store.read_plan()["axes"]}
    keys = [k for names in axes.values() for k in names]
    filters = [parse_filter(text, known, rows=every, axes=keys) for text in where]
    chosen = select(every, filters)
    if ids is not None:
        wanted = set(ids)
        chosen = [r for r in chosen if r["id"] in wanted]
    if not chosen:
        raise SceneError(f"{label}: no run matches {' '.join(where)}")
    grid = layout(chosen, axes, row=rows, col=cols)
    try:
        made = write_catalog(store, chosen, grid, out, pdf=pdf)
    except OSError as exc:
        raise SceneError(f"cannot write output: {exc}") from None
    return made, grid
