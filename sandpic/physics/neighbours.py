"""Grains within reach of each other, outside the engine's step: the body models' searches
(the three-layer model's squeeze, the landing's lift) on a grid of cells one reach wide.

:func:`bin_on_grid` sorts grains into the cells by a counting sort, so that a grain meets
only the grains of the 3 x 3 cells around its own; two grains closer than ``reach`` are
never farther apart than the next cell. A search that runs grain by grain, each grain
writing only its own entries, runs on every thread (:data:`each_grain`, a ``prange`` over
the grains) from ``PARALLEL`` grains and on one thread below (:func:`threads_for`): a
parallel region costs a small search more than it gains, and with more threads than cores
it waits on threads that are not running. A search repeated in a loop (the settling's tests
of every grain, some 70 times a call; the lift's rounds, up to 100 a landing) is a parallel
region each time, so it runs on every thread only from ``PARALLEL_IN_LOOP``: while another
process held one of two cores, each region waited some 6 ms for the thread not running
(a settling 10 times as long on two threads as on one). The bytes are the same on any
number of threads.
The kernels compile on first use and are cached on disk, with IEEE arithmetic (no fastmath).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager

import numba
import numpy as np
from numpy.typing import NDArray

from sandpic.physics.engines.numba_contacts import jit  # the engine's serial kernels' decorator

__all__ = ["PARALLEL", "PARALLEL_IN_LOOP", "bin_on_grid", "each_grain", "jit", "threads_for"]

#: Grains from which a search runs on every thread (fewer: one thread is faster).
PARALLEL = 20_000
#: Grains (or tests) from which a search repeated in a loop runs on every thread.
PARALLEL_IN_LOOP = 100_000

#: The kernels whose loop over the grains runs on every thread (``numba.prange``).
each_grain = numba.njit(cache=True, nogil=True, parallel=True, error_model="numpy")


@contextmanager
def threads_for(grains: int, *, in_loop: bool = False) -> Iterator[None]:
    """Numba held to one thread for a search over fewer than ``PARALLEL`` grains (a search
    repeated in a loop: ``PARALLEL_IN_LOOP``), and to the threads it had otherwise."""
    threads = numba.get_num_threads()
    if grains < (PARALLEL_IN_LOOP if in_loop else PARALLEL):
        numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(threads)


@jit
def bin_on_grid(
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    x0: float,
    y0: float,
    reach: float,
    cols: int,
    rows: int,
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:  # pragma: no cover - compiled
    """The grains ``(x, y)`` sorted into ``rows`` x ``cols`` cells ``reach`` wide from
    ``(x0, y0)`` (every grain inside): returns ``(start, order)``, the grains of cell
    ``row * cols + col`` being ``order[start[cell] : start[cell + 1]]``, in the order given.

    Examples
    --------
    >>> import numpy as np
    >>> start, order = bin_on_grid(
    ...     np.array([2.5, 0.5, 2.0]), np.array([0.5, 0.5, 1.5]), 0.0, 0.0, 1.0, 3, 2
    ... )
    >>> start.tolist(), order.tolist()
    ([0, 1, 1, 2, 2, 2, 3], [1, 0, 2])
    """
    n = x.shape[0]
    cells = np.empty(n, np.int64)
    start = np.zeros(rows * cols + 1, np.int64)
    for i in range(n):
        col = math.floor((x[i] - x0) / reach)
        row = math.floor((y[i] - y0) / reach)
        cells[i] = row * cols + col
        start[cells[i] + 1] += 1
    for c in range(rows * cols):
        start[c + 1] += start[c]
    order = np.empty(n, np.int64)
    filled = start[:-1].copy()
    for i in range(n):
        order[filled[cells[i]]] = i
        filled[cells[i]] += 1
    return start, order
