"""Filling tessellation cells with grains (Sec. 4.4, Algorithm 1).

A cell filled with an even mix of the four classes would fall without visible
patterns, so each cell gets one dominant colour and one other colour.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = ["fill_cells"]


def fill_cells(
    labels: NDArray[np.integer],
    *,
    weights: Sequence[float] = (3 / 8, 3 / 8, 1 / 8, 1 / 8),
    dominant: float = 0.8,
    rng: np.random.Generator | int | None = None,
) -> tuple[NDArray[np.uint8], NDArray[np.uint8]]:
    """Class and colour of every grain by Algorithm 1 of the paper.

    For each cell: the dominant class ``Sm`` is drawn with probabilities
    ``weights``, the other class ``Sn`` uniformly among the remaining three; each
    grain of the cell gets ``Sm`` (colour ``Cm``) when a uniform ``R`` on [0, 1)
    is below ``dominant``, else ``Sn`` (``Cn``). The paper writes ``R <= 0.8``:
    the same event up to probability zero. Class index equals colour index.

    Random draws, in this order: dominant classes (one per cell), other classes
    (one per cell), ``R`` (one per grain, row-major).

    Parameters
    ----------
    labels : ndarray of int, shape (h, w)
        Cell index per grain, ``0 .. m - 1`` (see :mod:`sandpic.initialize.tessellate`).
    weights : sequence of 4 floats
        Relative probabilities of S1..S4 as the dominant class; normalised to sum 1.
    dominant : float
        Probability that a grain has the cell's dominant class, in [0, 1].
    rng : numpy.random.Generator, int or None
        Source of every random choice.

    Returns
    -------
    cls, colour : ndarray of uint8, shape (h, w)
        Class and colour index 0..3 per grain (equal arrays, not the same object).

    Examples
    --------
    >>> import numpy as np
    >>> labels = np.array([[0, 0, 1, 1]], dtype=np.int32)
    >>> cls, colour = fill_cells(labels, dominant=1.0, rng=0)
    >>> bool(cls[0, 0] == cls[0, 1]), bool((cls == colour).all())
    (True, True)
    """
    labels = np.asarray(labels)
    if labels.ndim != 2 or labels.size == 0 or not np.issubdtype(labels.dtype, np.integer):
        raise ValueError(
            f"labels must be a non-empty 2-D integer array, got shape {labels.shape} "
            f"dtype {labels.dtype}"
        )
    if labels.min() < 0:
        raise ValueError(f"labels must be non-negative, got minimum {labels.min()}")
    p = np.asarray(weights, dtype=np.float64)
    if p.shape != (4,) or (p < 0).any() or p.sum() <= 0:
        raise ValueError(f"weights must be 4 non-negative numbers, not all 0, got {weights}")
    if not 0 <= dominant <= 1:
        raise ValueError(f"dominant must be in [0, 1], got {dominant}")
    rng = np.random.default_rng(rng)

    n_cells = int(labels.max()) + 1
    main = rng.choice(4, size=n_cells, p=p / p.sum()).astype(np.uint8)
    other = ((main + rng.integers(1, 4, size=n_cells)) % 4).astype(np.uint8)
    take_main = rng.random(labels.shape) < dominant
    cls = np.where(take_main, main[labels], other[labels])
    return cls, cls.copy()
