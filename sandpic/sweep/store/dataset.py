"""Consolidation: writing ``sweep.h5``, every run on the sweep's axes (the layout is
:mod:`sandpic.sweep.store`'s), its pictures copied as compressed chunks from the
dataset it replaces where they are the same runs'."""

from __future__ import annotations

import io
import math
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from sandpic.sweep.spec import label_of
from sandpic.sweep.store.index import _Index
from sandpic.sweep.store.plan_file import _portable_files
from sandpic.sweep.store.runs import netcdf_bytes
from sandpic.sweep.store.table import DONE, STATES, Table
from sandpic.sweep.store.variables import METRICS, VARIABLES, describe, key_units


def consolidate(
    planned: tuple[tuple[int, int, int], dict[str, Any]],
    table: Table,
    old: _Index | None,
    *,
    previous: Path,
    root: Path,
) -> bytes:
    """The dataset file of the plan ``planned`` (plan.json's key, and the plan as
    :meth:`Store.read_plan` has it), made in memory (as every file here,
    :func:`~sandpic.sweep.store.runs.netcdf_bytes`), with ``table`` the state of the
    plan's runs, in plan order: the small variables through xarray, then each done run's
    picture as one chunk, copied compressed from the old dataset ``previous`` (whose
    index is ``old``) when it is the same run in the same layout. ``root`` is the
    results folder."""
    import h5netcdf

    plan_key, doc = planned
    runs = doc["runs"]
    ids = table.ids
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
        with h5py.File(previous, "r") as f:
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
        files = _portable_files(root, Path(doc["sweep"]), Path(doc["scene"]))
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
    file = io.BytesIO(netcdf_bytes(dataset))
    chunk = (1,) * len(shape) + (height, width, 3)
    with h5netcdf.File(file, "a") as f:
        f.dimensions["y"], f.dimensions["x"] = height, width
        layout: dict[str, Any] = (
            {"chunks": chunk, "compression": "gzip", "compression_opts": 1}
            if height and width
            else {}
        )
        made = f.create_variable("image", (*dims, "y", "x", "rgb"), dtype=np.uint8, **layout)
        made.attrs.update(VARIABLES["image"])
    with h5py.File(file, "a") as f:
        image = f["image"]
        if old is not None and reused.size:
            with h5py.File(previous, "r") as g:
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
    return file.getvalue()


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
