"""The index of ``sweep.h5`` (:data:`INDEX`): one row per run, in plan order, of what
its status was read from and its :class:`Table` columns, and the plan the dataset was
made from; reading it, and writing it beside the dataset's variables."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from sandpic.sweep.store.plan_file import _fixed
from sandpic.sweep.store.table import STATES, Table
from sandpic.sweep.store.variables import METRICS, VARIABLES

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
