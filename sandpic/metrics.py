"""Errors of a run against a reference run of the same scene (speed against error, issue 7).

Every measure is 0 for identical runs and grows as they part:

- ``profile``: relative L1 distance of the pile surface profiles (column heights),
  ``sum |h - h_ref| / sum |h_ref|``.
- ``composition``: total variation between the grain class fractions of blocks of the
  window (``BLOCK`` px square, blocks holding grains in both runs), averaged over blocks
  weighted by their grains: 0 same mix, 1 no class in common.
- ``strata``: the colour sequence along each column, bottom to top, resampled to
  ``STRATA_BINS`` bins of the column's own pile height (so that a pile a little lower is
  not all wrong); the fraction of bins whose colour differs.
- ``slope``: difference of the mean absolute slope angle of the surface (degrees), from
  its gradient over ``SLOPE_SPAN`` px.
- ``picture``: the fraction of pixels whose colour differs.

One measure describes a picture alone: :func:`segregation`, how much neighbouring grains
share their colour beyond chance (1: every neighbour the same colour, 0: colours placed at
random), which falls as repeated flips mix the colours (:mod:`sandpic.flip`).

Runs are the datasets of run files (:mod:`sandpic.sweep.store`). Grain physics is
chaotic, so a reference is an ensemble of runs over seeds: :func:`spread` is the error
between the ensemble's own members, against which a model's :func:`errors` are read.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
import xarray as xr
from numpy.typing import NDArray

__all__ = [
    "BLOCK",
    "MEASURES",
    "SLOPE_SPAN",
    "STRATA_BINS",
    "errors",
    "segregation",
    "slope_angle",
    "spread",
]

#: The error measures, in report order.
MEASURES = ("profile", "composition", "strata", "slope", "picture")
#: Side of a composition block, px.
BLOCK = 20
#: Bins of a column's colour sequence.
STRATA_BINS = 32
#: Horizontal span of a slope measurement, px.
SLOPE_SPAN = 8


def errors(run: xr.Dataset, reference: xr.Dataset) -> dict[str, float]:
    """Every measure of the module docstring, ``run`` against ``reference``."""
    h, h_ref = run.surface.values, reference.surface.values
    return {
        "profile": float(np.abs(h - h_ref).sum() / max(np.abs(h_ref).sum(), 1e-12)),
        "composition": _composition(run, reference),
        "strata": _strata(run, reference),
        "slope": abs(slope_angle(h) - slope_angle(h_ref)),
        "picture": float((run.image.values != reference.image.values).any(axis=2).mean()),
    }


def spread(references: Sequence[xr.Dataset]) -> dict[str, dict[str, float]]:
    """Mean and largest error between the ensemble's members, by measure."""
    if len(references) < 2:
        raise ValueError("a spread needs at least two reference runs")
    pairs = [errors(a, b) for a, b in itertools.combinations(references, 2)]
    return {
        m: {"mean": float(np.mean([p[m] for p in pairs])), "max": max(p[m] for p in pairs)}
        for m in MEASURES
    }


def slope_angle(surface: NDArray[np.float64]) -> float:
    """Mean absolute slope of a surface profile, degrees (over ``SLOPE_SPAN`` px)."""
    if surface.shape[0] <= SLOPE_SPAN:
        return 0.0
    rise = surface[SLOPE_SPAN:] - surface[:-SLOPE_SPAN]
    return float(np.degrees(np.arctan(np.abs(rise) / SLOPE_SPAN)).mean())


def segregation(picture: NDArray[np.uint8], background: Sequence[int]) -> float:
    """Colour segregation of a picture: the share of side-by-side and stacked pairs of
    grain pixels (not ``background``) of one colour, as Cohen's kappa against the share
    that the picture's colour fractions give at random, ``(agree - chance) / (1 - chance)``.

    Examples
    --------
    >>> stripes = np.zeros((4, 4, 3), np.uint8); stripes[:2] = 200
    >>> round(segregation(stripes, (255, 255, 255)), 3)  # 20 of 24 pairs agree, chance 1/2
    0.667
    """
    rgb = picture.astype(np.int64)
    key = (rgb[..., 0] << 16) | (rgb[..., 1] << 8) | rgb[..., 2]
    empty = (int(background[0]) << 16) | (int(background[1]) << 8) | int(background[2])
    agree = pairs = 0
    for a, b in ((key[1:], key[:-1]), (key[:, 1:], key[:, :-1])):
        both = (a != empty) & (b != empty)
        agree += int((a[both] == b[both]).sum())
        pairs += int(both.sum())
    _, counts = np.unique(key[key != empty], return_counts=True)
    if pairs == 0 or counts.size < 2:
        return 1.0
    fraction = counts / counts.sum()
    chance = float((fraction**2).sum())
    return (agree / pairs - chance) / (1.0 - chance)


def _composition(run: xr.Dataset, reference: xr.Dataset) -> float:
    a, na = _class_fractions(run)
    b, nb = _class_fractions(reference)
    both = (na > 0) & (nb > 0)
    if not both.any():
        return 1.0
    tv = 0.5 * np.abs(a - b).sum(axis=-1)
    weight = (na + nb)[both]
    return float((tv[both] * weight).sum() / weight.sum())


def _class_fractions(ds: xr.Dataset) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Class fractions per block ``(rows, cols, 4)`` and grains per block."""
    height, width = ds.image.shape[:2]
    rows, cols = math.ceil(height / BLOCK), math.ceil(width / BLOCK)
    r = np.clip(ds.grain_y.values // BLOCK, 0, rows - 1).astype(np.intp)
    c = np.clip(ds.grain_x.values // BLOCK, 0, cols - 1).astype(np.intp)
    counts = np.zeros((rows, cols, 4), np.int64)
    np.add.at(counts, (r, c, ds.grain_class.values.astype(np.intp)), 1)
    total = counts.sum(axis=-1)
    return counts / np.maximum(total, 1)[..., None], total


def _strata(run: xr.Dataset, reference: xr.Dataset) -> float:
    a, b = _column_colours(run), _column_colours(reference)
    filled = (a >= 0) & (b >= 0)
    return float((a[filled] != b[filled]).mean()) if filled.any() else 1.0


def _column_colours(ds: xr.Dataset) -> NDArray[np.int64]:
    """Per column, the colour of the highest grain in each of ``STRATA_BINS`` bins of the
    column's pile height, bottom up (-1 where a bin holds no grain)."""
    height, width = ds.image.shape[:2]
    x, y = ds.grain_x.values, ds.grain_y.values
    col = np.clip(np.floor(x), 0, width - 1).astype(np.intp)
    above_floor = height - y
    top = np.maximum(ds.surface.values, 1e-9)
    level = np.clip((above_floor / top[col] * STRATA_BINS).astype(np.intp), 0, STRATA_BINS - 1)
    out = np.full((width, STRATA_BINS), -1, np.int64)
    order = np.argsort(above_floor, kind="stable")  # higher grains written last
    out[col[order], level[order]] = ds.grain_colour.values[order]
    return out
