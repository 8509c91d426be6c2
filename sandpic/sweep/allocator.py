"""glibc's allocator in a worker process, set back to serve a run's large arrays from memory
it keeps.

Dask's nanny starts every worker with ``MALLOC_TRIM_THRESHOLD_=65536``
(``distributed.nanny.pre-spawn-environ``), so that freed memory goes back to the system at
once. Setting any of glibc's thresholds also stops glibc from raising its mmap threshold
(128 KiB) as it sees large blocks freed: every array above it is then mapped afresh and
page-faulted in, and freed by unmapping. The body models keep their per-step arrays
(:mod:`sandpic.physics.buffers`), but their once-a-cycle work and the libraries under it
(scipy's trees, numpy's temporaries) still allocate, and pay for it
(``benchmarks/results/alone_sweep.md``).

The shipped cluster configurations and the embedded cluster leave the variable unset; a
cluster started otherwise (a Kubernetes image, a Slurm job, ``dask worker`` with Dask's
defaults) still sets it. So each run calls :func:`unpin`, which, when the environment set
one of glibc's malloc thresholds, sets the mmap threshold to 32 MiB (glibc's own upper
bound for its dynamic threshold on 64-bit machines) and the trim threshold to twice that
(the ratio glibc keeps), as glibc's own adjustment would have after a few large arrays.
"""

from __future__ import annotations

import ctypes
import os
import platform
from functools import cache

__all__ = ["MMAP_THRESHOLD", "unpin"]

#: Blocks of at least this many bytes are mapped on their own (glibc's upper bound for its
#: dynamic threshold on 64-bit machines); trimming starts at twice this.
MMAP_THRESHOLD = 32 << 20
#: mallopt's parameters (malloc.h).
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
#: Environment variables through which glibc's thresholds are set.
_PINNING = ("MALLOC_TRIM_THRESHOLD_", "MALLOC_MMAP_THRESHOLD_", "MALLOC_TOP_PAD_")


@cache
def unpin() -> bool:
    """Set glibc's thresholds as the module docstring says, once a process, when the
    environment set one of them (else glibc adjusts them itself, and they are left alone);
    returns whether they were set. Nothing elsewhere than glibc."""
    pinned = any(name in os.environ for name in _PINNING)
    pinned |= "glibc.malloc." in os.environ.get("GLIBC_TUNABLES", "")
    if not pinned or platform.libc_ver()[0] != "glibc":
        return False
    libc = ctypes.CDLL(None)
    return bool(
        libc.mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD)
        and libc.mallopt(_M_TRIM_THRESHOLD, 2 * MMAP_THRESHOLD)
    )
