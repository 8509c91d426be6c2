"""The disk a sweep takes: upper bounds of its run files and dataset
(:func:`disk_bytes`), and the check that they fit on the results folder's disk."""

from __future__ import annotations

import shutil
from collections.abc import Sequence
from pathlib import Path

from sandpic.scene import SceneError
from sandpic.sweep.plan import Plan, Run
from sandpic.sweep.store.variables import METRICS

#: Bytes a grain's state takes in a run file: x, y (float64); class, colour, layer (uint8);
#: release index (int32).
GRAIN_BYTES = 8 + 8 + 1 + 1 + 1 + 4
#: Bytes of a run file besides its arrays: HDF5 and netCDF structure, provenance.
RUN_FILE_BYTES = 48 * 1024
#: Bytes of a run in the dataset besides its picture and surface: status, error, id,
#: model, metrics and the index.
DATASET_RUN_BYTES = 8 * len(METRICS) + 200


def disk_bytes(runs: Sequence[Run], keep: str) -> tuple[int, int]:
    """Upper bounds of the disk that ``runs`` take, kept as ``keep`` says: their run
    files, and the dataset (pictures padded to the largest). Arrays count uncompressed
    (zlib usually stores pictures and grain classes in less); frames are not counted, every
    flip's picture and surface are."""
    files = dataset_pixels = 0
    height = width = 0
    for run in runs:
        w, h = run.scene.window.width, run.scene.window.height
        flips = run.scene.flip_count
        copies = 1 + flips if flips > 1 else 1  # the last flip's, and every flip's
        size = RUN_FILE_BYTES + 3 * h * w * copies
        if keep != "image":
            size += 8 * w * copies
        if keep == "grains":
            size += GRAIN_BYTES * run.grains
        files += size
        height, width = max(height, h), max(width, w)
    dataset_pixels = len(runs) * (3 * height * width + (8 * width if keep != "image" else 0))
    return files, dataset_pixels + len(runs) * DATASET_RUN_BYTES


def size_text(n: float) -> str:
    """Bytes for people: ``1.4 GB``."""
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if n < 1000 or unit == "TB":
            return f"{n:,.0f} {unit}" if unit == "B" else f"{n:,.1f} {unit}"
        n /= 1000
    raise AssertionError  # unreachable


def check_disk(root: Path, plan: Plan, todo: Sequence[Run]) -> None:
    """Refuse (:class:`SceneError`, one line) a sweep whose ``todo`` runs and dataset
    would not fit in the free space of the disk of the results folder ``root``
    (:func:`disk_bytes`; the dataset counts twice: a new one is written beside the old,
    then renamed)."""
    files, _ = disk_bytes(todo, plan.sweep.keep)
    _, whole = disk_bytes(plan.runs, plan.sweep.keep)
    need = files + 2 * whole
    here = next(p for p in (root, *root.absolute().parents) if p.exists())
    free = shutil.disk_usage(here).free
    if need > free:
        smaller = ""
        if plan.sweep.keep != "image":
            least, _ = disk_bytes(todo, "image")
            smaller = f'; keep = "image" would need {size_text(least + 2 * whole)}'
        raise SceneError(
            f"{root}: not enough disk: {len(todo):,} runs (keep = "
            f'"{plan.sweep.keep}") need up to {size_text(need)}, {size_text(free)} free on '
            f"{here}{smaller}"
        )
