"""Work arrays that a run keeps from step to step.

A body model's run allocates the same large arrays every step: the grains in flight, the
engine's grains, its grid. glibc's allocator serves blocks above its mmap threshold from
fresh mappings and unmaps them when freed; it raises that threshold as it sees such
blocks come and go, unless ``MALLOC_TRIM_THRESHOLD_`` (or another of its tunables) is set,
as Dask's nanny sets it for every worker. Then every such array is mapped and page-faulted
in afresh, step after step (``benchmarks/results/alone_sweep.md``: a run in a Dask worker
took 1.6 times as long as alone). :class:`Buffers` holds the arrays instead, grown when
short and never shrunk, so that a run is as fast under any allocator setting.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["Buffers"]


class Buffers:
    """Arrays of one length, named by keyword with their dtypes, that grow (at least
    doubling, keeping their contents) and never shrink.

    Examples
    --------
    >>> b = Buffers(2, x=np.float64, n=np.int64)
    >>> b.x[:] = 1.0
    >>> b.reserve(3).capacity, b.x.tolist(), b.n.dtype.name
    (4, [1.0, 1.0, 0.0, 0.0], 'int64')
    """

    capacity: int

    def __init__(self, capacity: int, **dtypes: type) -> None:
        self._dtypes = dtypes
        self.capacity = capacity
        for name, dtype in dtypes.items():
            setattr(self, name, np.zeros(capacity, dtype))

    def reserve(self, capacity: int) -> Buffers:
        """Room for ``capacity`` entries, the contents kept; returns itself."""
        if capacity > self.capacity:
            grown = max(capacity, 2 * self.capacity)
            for name, dtype in self._dtypes.items():
                new: NDArray[Any] = np.zeros(grown, dtype)
                new[: self.capacity] = getattr(self, name)
                setattr(self, name, new)
            self.capacity = grown
        return self

    def __getattr__(self, name: str) -> NDArray[Any]:
        # only for names not set in __init__ (the type checker reads the arrays from here)
        raise AttributeError(name)
