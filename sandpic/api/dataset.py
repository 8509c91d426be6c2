"""A sweep's consolidated dataset opened from Python (:func:`open_results`), with the
``ds.sandpic`` accessor registered (importing this module imports
:mod:`sandpic.api.accessor`)."""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

import sandpic.api.accessor  # noqa: F401  (registers ds.sandpic)
from sandpic.sweep.browse import open_results as open_store

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["open_results"]


def open_results(results: str | os.PathLike[str], /) -> xr.Dataset:
    """Open a sweep's consolidated dataset, lazily.

    Parameters
    ----------
    results : str or path
        A results folder, its ``sweep.h5``, or an fsspec URL (``s3://bucket/prefix``:
        its local copy is brought up to date first, as ``sandpic browse URL`` does).

    Returns
    -------
    xarray.Dataset
        One dimension per sweep axis, with ``image``, ``surface``, ``status``, ``error``,
        ``model``, ``run_id`` and the metrics on them; dask arrays chunked as stored (one
        chunk per run's picture), so that selecting one run reads one chunk. Its
        ``ds.sandpic`` accessor (:class:`sandpic.api.accessor.SandpicAccessor`) browses,
        pictures, compares and catalogs its runs.

    Raises
    ------
    SceneError
        Not a results folder (or one with no dataset yet), in the one line the command
        line prints.

    Examples
    --------
    >>> import sandpic
    >>> sandpic.open_results("sweeps")
    Traceback (most recent call last):
    sandpic.scene.SceneError: sweeps: not a sweep results folder (no plan.json)
    """
    store = open_store(os.fspath(results))
    return store.open_dataset()
