"""Assign every grain to exactly one segmentation cell.

Among the cells that contain a grain, the grain goes to the one whose centre is
lowest on screen (largest ``cy``; ties to the lowest cell index): cells open
bottom-up (Sec. 6), so the lower cell opens first and takes the grain. A grain
inside no cell goes to the cell with the smallest normalised distance
(:func:`~sandpic.segment.geometry.shape_distance`; ties to the lowest index), so
no grain is ever left out, whatever the cover.

The containment test is vectorised over (cell, grain) pairs: grains are bucketed
by pixel (row-major key, one sort), each cell's bounding box becomes one key
range per pixel row, found with ``searchsorted``, and the pairs of a batch of
cells are tested at once. Work is proportional to the summed bounding-box areas,
never cells x grains.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sandpic.grains import ShapeKind
from sandpic.segment.geometry import Shapes, half_extents, shape_distance

__all__ = ["assign_grains"]

#: Largest number of (cell, grain) pairs tested at once (bounds memory to ~100 MB).
PAIR_BUDGET = 1 << 22

#: (cell, grain) pairs per chunk of the brute-force nearest-cell search (cache-sized).
NEAREST_CHUNK = 1 << 16


def assign_grains(x: ArrayLike, y: ArrayLike, shapes: Shapes) -> NDArray[np.int32]:
    """Cell index (into ``shapes``) of every grain, by the rule in the module docstring.

    Parameters
    ----------
    x, y : array_like of float, shape (n,)
        Grain positions in window pixels.
    shapes : Shapes
        Candidate cells, at least one when ``n > 0``.

    Returns
    -------
    ndarray of int32, shape (n,)

    Examples
    --------
    >>> s = Shapes.ellipses([5.0, 5.0], [5.0, 7.0], [3.0, 3.0], [2.0, 2.0])
    >>> assign_grains([5.0, 5.0, 5.0, 30.0], [3.5, 5.5, 8.5, 7.0], s).tolist()
    [0, 1, 1, 1]
    """
    xs = np.asarray(x, np.float64)
    ys = np.asarray(y, np.float64)
    if xs.ndim != 1 or xs.shape != ys.shape:
        raise ValueError(f"x and y must be 1-d of equal length, got {xs.shape} and {ys.shape}")
    n, m = xs.shape[0], len(shapes)
    if n == 0:
        return np.zeros(0, np.int32)
    if m == 0:
        raise ValueError(f"cannot assign {n} grains to zero cells")

    # Priority: larger cy first, then lower index; the highest priority wins.
    by_priority = np.lexsort((-np.arange(m), shapes.cy))
    priority = np.empty(m, np.int64)
    priority[by_priority] = np.arange(m)
    best = _best_containing(xs, ys, shapes, priority)

    cell = np.empty(n, np.int32)
    inside = best >= 0
    cell[inside] = by_priority[best[inside]]
    outside = np.flatnonzero(~inside)
    cell[outside] = _nearest(xs[outside], ys[outside], shapes)
    return cell


def _best_containing(
    x: NDArray[np.float64], y: NDArray[np.float64], shapes: Shapes, priority: NDArray[np.int64]
) -> NDArray[np.int64]:
    """Highest priority of the cells containing each grain, -1 where none does."""
    fx = np.floor(x).astype(np.int64)
    fy = np.floor(y).astype(np.int64)
    gx0, gy0 = int(fx.min()), int(fy.min())
    width, height = int(fx.max()) - gx0 + 1, int(fy.max()) - gy0 + 1
    key = (fy - gy0) * width + (fx - gx0)
    order = np.argsort(key, kind="stable")
    sorted_key = key[order]

    ex, ey = half_extents(shapes.a, shapes.b, shapes.angle)
    rect = shapes.kind == ShapeKind.RECT
    ex = np.where(rect, shapes.a, ex) * (1 + 1e-12) + 1e-9
    ey = np.where(rect, shapes.b, ey) * (1 + 1e-12) + 1e-9
    c0 = np.floor(shapes.cx - ex).astype(np.int64) - gx0
    c1 = np.floor(shapes.cx + ex).astype(np.int64) - gx0
    r0 = np.floor(shapes.cy - ey).astype(np.int64) - gy0
    r1 = np.floor(shapes.cy + ey).astype(np.int64) - gy0
    hit = (c1 >= 0) & (c0 < width) & (r1 >= 0) & (r0 < height)
    c0, c1 = np.clip(c0, 0, width - 1), np.clip(c1, 0, width - 1)
    r0, r1 = np.clip(r0, 0, height - 1), np.clip(r1, 0, height - 1)
    rows = np.where(hit, r1 - r0 + 1, 0)

    best = np.full(x.shape[0], -1, np.int64)
    work = np.cumsum(rows * (c1 - c0 + 1))
    edges = np.searchsorted(work, np.arange(1, work[-1] // PAIR_BUDGET + 1) * PAIR_BUDGET)
    for ks in np.split(np.arange(len(shapes)), edges):
        if ks.size == 0:
            continue
        row_cell = np.repeat(ks, rows[ks])
        row_start = np.cumsum(rows[ks]) - rows[ks]
        row = r0[row_cell] + np.arange(row_cell.size) - np.repeat(row_start, rows[ks])
        lo = np.searchsorted(sorted_key, row * width + c0[row_cell], side="left")
        hi = np.searchsorted(sorted_key, row * width + c1[row_cell], side="right")
        length = hi - lo
        pair_cell = np.repeat(row_cell, length)
        pair_pos = np.arange(pair_cell.size) + np.repeat(lo - (np.cumsum(length) - length), length)
        g = order[pair_pos]
        d = shape_distance(
            x[g],
            y[g],
            shapes.kind[pair_cell],
            shapes.cx[pair_cell],
            shapes.cy[pair_cell],
            shapes.a[pair_cell],
            shapes.b[pair_cell],
            shapes.angle[pair_cell],
        )
        inside = d <= 1.0
        np.maximum.at(best, g[inside], priority[pair_cell[inside]])
    return best


def _nearest(x: NDArray[np.float64], y: NDArray[np.float64], shapes: Shapes) -> NDArray[np.int32]:
    """Index of the cell with the smallest normalised distance, for each grain (brute force,
    in cache-sized chunks; ties go to the lowest index)."""
    n = x.shape[0]
    best_d = np.full(n, np.inf)
    best = np.zeros(n, np.int32)
    for kind in (ShapeKind.ELLIPSE, ShapeKind.RECT):
        ks = np.flatnonzero(shapes.kind == kind)
        if ks.size == 0:
            continue
        cx, cy = shapes.cx[ks], shapes.cy[ks]
        ia, ib = 1.0 / shapes.a[ks], 1.0 / shapes.b[ks]
        c, s = np.cos(shapes.angle[ks]), np.sin(shapes.angle[ks])
        step = max(1, NEAREST_CHUNK // ks.size)
        for start in range(0, n, step):
            sl = slice(start, start + step)
            dx = x[sl, None] - cx
            dy = y[sl, None] - cy
            if kind == ShapeKind.RECT:
                d = np.square(np.maximum(np.abs(dx) * ia, np.abs(dy) * ib))
            else:
                d = np.square((dx * c + dy * s) * ia) + np.square((dy * c - dx * s) * ib)
            j = np.argmin(d, axis=1)
            dj = d[np.arange(j.size), j]
            better = (dj < best_d[sl]) | ((dj == best_d[sl]) & (ks[j] < best[sl]))
            best_d[sl] = np.where(better, dj, best_d[sl])
            best[sl] = np.where(better, ks[j], best[sl])
    return best
