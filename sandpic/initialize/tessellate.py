"""Tessellation of a region into rectangles (Sec. 4.3; strips for Sec. 9, 10).

Each function returns a label image: ``labels[j, i]`` is the index of the
rectangle that holds the centre ``(i + 0.5, j + 0.5)`` of pixel ``(i, j)``.
Cells are numbered row by row from the top, left to right, from 0 without gaps.
Cell sizes are floats in pixels and at least 1, so every cell holds a pixel
except possibly one that starts within the last half pixel of the region, which
then gets no number.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["rows", "strips", "uniform"]


def uniform(height: int, width: int, *, cell_width: float, cell_height: float) -> NDArray[np.int32]:
    """Rectangles of one size; the last column and row of cells are clipped to the region.

    Parameters
    ----------
    height, width : int
        Region size in pixels.
    cell_width, cell_height : float
        Cell size in pixels, at least 1.

    Returns
    -------
    labels : ndarray of int32, shape (height, width)

    Examples
    --------
    >>> uniform(3, 5, cell_width=2, cell_height=2).tolist()
    [[0, 0, 1, 1, 2], [0, 0, 1, 1, 2], [3, 3, 4, 4, 5]]
    """
    _check_size(height, width)
    _check_range("cell_width", (cell_width, cell_width))
    _check_range("cell_height", (cell_height, cell_height))
    col = np.floor(_centres(width) / cell_width).astype(np.int32)
    row = np.floor(_centres(height) / cell_height).astype(np.int32)
    return row[:, None] * (col[-1] + 1) + col[None, :]


def rows(
    height: int,
    width: int,
    *,
    cell_width: tuple[float, float],
    cell_height: tuple[float, float],
    rng: np.random.Generator | int | None = None,
) -> NDArray[np.int32]:
    """Rows of rectangles, taller towards the bottom, of random widths (Fig. 5).

    Distant mountains are smaller, so cells grow down the region: ``K`` rows with
    heights linear in the row index, from ``cell_height[0]`` at the top to
    ``cell_height[1]`` at the bottom, all scaled by one factor ``s >= 1`` so that
    they fill the region exactly. ``K = floor(2 * height / sum(cell_height))``
    (at least 1), the most rows that fit; the remainder is shared out by ``s``
    rather than left to the last row. Widths in each row are drawn uniformly
    from ``cell_width``; the last cell of a row is clipped.

    Parameters
    ----------
    height, width : int
        Region size in pixels.
    cell_width : (float, float)
        Range of cell widths in pixels, ``1 <= low <= high``.
    cell_height : (float, float)
        Row height at the top and at the bottom of the region, at least 1.
    rng : numpy.random.Generator, int or None
        Source of the widths.

    Returns
    -------
    labels : ndarray of int32, shape (height, width)

    Examples
    --------
    >>> labels = rows(40, 100, cell_width=(10, 30), cell_height=(5, 15), rng=0)
    >>> labels.shape, labels[0, 0], labels[-1, -1] == labels.max()
    ((40, 100), np.int32(0), np.True_)
    """
    _check_size(height, width)
    _check_range("cell_width", cell_width)
    top, bottom = cell_height
    _check_range("cell_height", (min(top, bottom), max(top, bottom)))
    rng = np.random.default_rng(rng)

    n_rows = max(1, math.floor(2 * height / (top + bottom)))
    nominal = np.linspace(top, bottom, n_rows) if n_rows > 1 else np.array([float(height)])
    row_starts = (np.cumsum(nominal) - nominal) * (height / nominal.sum())
    row_of_pixel = _cell_index(row_starts, _centres(height))

    # Cell starts in every row at once; starts past the region are clipped to its edge.
    per_row = math.ceil(width / cell_width[0])
    widths = rng.uniform(cell_width[0], cell_width[1], size=(n_rows, per_row))
    cell_starts = np.minimum(np.cumsum(widths, axis=1) - widths, width)
    # One search for all rows: shift row r by r * (width + 1) so the keys stay sorted.
    shift = np.arange(n_rows)[:, None] * (width + 1.0)
    flat = _cell_index((cell_starts + shift).ravel(), (_centres(width)[None, :] + shift).ravel())
    col = flat.reshape(n_rows, width) - np.arange(n_rows, dtype=np.int32)[:, None] * per_row
    count = col[:, -1] + 1
    first = np.cumsum(count) - count
    cell = (first[:, None] + col).astype(np.int32)
    return cell[row_of_pixel]


def strips(
    height: int,
    width: int,
    *,
    cell_height: tuple[float, float],
    rng: np.random.Generator | int | None = None,
) -> NDArray[np.int32]:
    """Full-width horizontal strips of heights drawn uniformly from ``cell_height``.

    The regular patterns of Sec. 9 and 10 fall row by row; the last strip is
    clipped to the region.

    Parameters
    ----------
    height, width : int
        Region size in pixels.
    cell_height : (float, float)
        Range of strip heights in pixels, ``1 <= low <= high``.
    rng : numpy.random.Generator, int or None
        Source of the heights.

    Returns
    -------
    labels : ndarray of int32, shape (height, width)

    Examples
    --------
    >>> strips(6, 3, cell_height=(2, 2)).tolist()
    [[0, 0, 0], [0, 0, 0], [1, 1, 1], [1, 1, 1], [2, 2, 2], [2, 2, 2]]
    """
    _check_size(height, width)
    _check_range("cell_height", cell_height)
    rng = np.random.default_rng(rng)
    heights = rng.uniform(cell_height[0], cell_height[1], size=math.ceil(height / cell_height[0]))
    row = _cell_index(np.cumsum(heights) - heights, _centres(height))
    return np.repeat(row[:, None], width, axis=1)


def _centres(n: int) -> NDArray[np.float64]:
    """Pixel centres 0.5, 1.5, ... along an axis of ``n`` pixels."""
    return np.arange(n, dtype=np.float64) + 0.5


def _cell_index(starts: NDArray[np.float64], points: NDArray[np.float64]) -> NDArray[np.int32]:
    """Index of the interval ``[starts[k], starts[k + 1])`` holding each point (sorted starts)."""
    return (np.searchsorted(starts, points, side="right") - 1).astype(np.int32)


def _check_size(height: int, width: int) -> None:
    if height < 1 or width < 1:
        raise ValueError(f"region size must be positive, got {width} x {height}")


def _check_range(name: str, bounds: tuple[float, float]) -> None:
    low, high = bounds
    if not 1 <= low <= high:
        raise ValueError(f"{name} must be a range with 1 <= low <= high px, got {bounds}")
