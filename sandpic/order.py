"""Falling order (Sec. 6): which cell opens when, and which grain of a cell falls when.

Cells are sorted into rows by the y of their centres, and the **bottom row opens
first**: the paper sorts cells "by row order" without a direction; we read it
as bottom-up because, when the frame is flipped, the sand nearest the empty space
below falls first while the air bubbles rise through it. Rows are formed by
walking the cells by descending centre y: a cell joins the current row unless
its centre lies more than half the vertical half-extent of the row's first
(lowest) cell above that cell's centre, in which case it starts a new row.
Within a row cells open in random order. Cells without grains keep their place
in the order.

Within a cell, grains fall in ascending distance to the cell's outlet (the
centre of its bottom line, :attr:`sandpic.grains.Cells.outlet_x`/``outlet_y``),
grains at exactly equal distance in random order. The whole release order is
one ``lexsort`` over (cell rank, distance, random key).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sandpic.grains import Cells, GrainField, Schedule, ShapeKind
from sandpic.scene import Scene
from sandpic.segment.geometry import half_extents

__all__ = ["cell_rows", "schedule"]


def cell_rows(cells: Cells) -> NDArray[np.int64]:
    """Row of every cell, 0 for the bottom row (the rule is in the module docstring).

    Examples
    --------
    >>> z = np.zeros(3)
    >>> cells = Cells(np.zeros(3, np.uint8), z, np.array([55.0, 58.0, 40.0]), z + 20, z + 10,
    ...               z, z, z, np.zeros(0, np.int32))
    >>> cell_rows(cells).tolist()
    [0, 0, 1]
    """
    m = len(cells)
    half_height = np.where(
        cells.kind == ShapeKind.RECT, cells.b, half_extents(cells.a, cells.b, cells.angle)[1]
    )
    walk = np.lexsort((np.arange(m), -cells.cy))
    rows = np.empty(m, np.int64)
    row, limit = -1, np.inf
    for k in walk.tolist():
        cy = float(cells.cy[k])
        if cy < limit:  # more than half the first cell's half-height above it: new row
            row += 1
            limit = cy - 0.5 * float(half_height[k])
        rows[k] = row
    return rows


def schedule(
    scene: Scene, grains: GrainField, cells: Cells, *, rng: np.random.Generator
) -> Schedule:
    """Cell order and grain release order (Sec. 6; see the module docstring).

    ``scene`` is accepted for the pipeline's uniform stage signature; the order
    depends only on the cells, the grain positions and ``rng``.

    Examples
    --------
    >>> from sandpic.scene import Scene
    >>> z = np.zeros(2)
    >>> cells = Cells(np.zeros(2, np.uint8), np.array([5.0, 15.0]), np.array([5.0, 15.0]),
    ...               z + 5, z + 5, z, np.array([5.0, 15.0]), np.array([10.0, 20.0]),
    ...               np.array([0, 1, 1, 0], np.int32))
    >>> grains = GrainField(np.array([5.0, 15.0, 15.0, 5.0]), np.array([2.0, 18.0, 12.0, 8.0]),
    ...                     *(np.zeros(4, t) for t in (np.uint8, np.uint8, np.int16)))
    >>> s = schedule(Scene(), grains, cells, rng=np.random.default_rng(0))
    >>> s.cell_order.tolist(), s.grain_order.tolist()
    ([1, 0], [1, 2, 3, 0])
    """
    n, m = len(grains), len(cells)
    if cells.grain_cell.shape != (n,):
        raise ValueError(f"cells.grain_cell has shape {cells.grain_cell.shape}, expected ({n},)")
    if n and not (0 <= int(cells.grain_cell.min()) and int(cells.grain_cell.max()) < m):
        raise ValueError(f"cells.grain_cell must index the {m} cells")
    rows = cell_rows(cells)
    cell_order = np.lexsort((rng.permutation(m), rows)).astype(np.int32)
    rank = np.empty(m, np.int64)
    rank[cell_order] = np.arange(m)
    gc = cells.grain_cell
    distance = np.hypot(grains.x - cells.outlet_x[gc], grains.y - cells.outlet_y[gc])
    grain_order = np.lexsort((rng.permutation(n), distance, rank[gc])).astype(np.int64)
    return Schedule(cell_order=cell_order, grain_order=grain_order)
