"""Run files: their names (run ids), making one in memory (to write here, or to ship), the
report its writer makes of it (:class:`Stored`, :class:`Shipped`), and reading its
summary or a run's failure record back."""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import h5py
import numpy as np

from sandpic.sweep.store.variables import METRICS

if TYPE_CHECKING:  # imported where used: browsing reads no dataset
    import xarray as xr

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
    data = netcdf_bytes(ds, encoding=_encoding(ds))
    run_id = str(ds.attrs["run_id"])
    return Shipped(run_id, data, _summary(ds, Path(f"{run_id}.h5")), _small(ds))


#: Pictures up to this size travel with a run's report (a 40 x 30 picture is 3,600 bytes);
#: larger ones are read from the run file.
SHIPPED_IMAGE_BYTES = 64 * 1024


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


def netcdf_bytes(ds: xr.Dataset, **kwargs: Any) -> bytes:
    """``ds`` as an h5netcdf file made in memory, under xarray's lock of this process.

    Files are made in memory and written whole by Python, so that HDF5 never writes to
    a disk: a write that finds the disk full then fails as an ``OSError`` with its
    errno. HDF5's own failed write leaves its library in a state in which collecting the
    file's objects crashes the process (a segmentation fault; h5py issue 914): a sweep on
    a full disk would die that way instead of saying so.

    Where a Dask client is active (a worker, or the process running a sweep), xarray
    would take a ``distributed.Lock`` named after the file: a round trip to the scheduler
    for every write, and a semaphore the scheduler keeps for every file ever written.
    Every file here has one writer (a temporary name, then renamed), so HDF5's lock of
    this process, which xarray takes in any case, is all a write needs.
    """
    import dask

    with dask.config.set(scheduler="synchronous"):  # xarray's lock: a threading one
        return bytes(ds.to_netcdf(engine="h5netcdf", **kwargs))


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


def _text(v: Any) -> str | None:
    if isinstance(v, bytes):
        return v.decode()
    return None if v is None else str(v)
