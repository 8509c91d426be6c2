"""Writing a file so that readers see all of it or none of it, and telling a write that
failed for want of room."""

from __future__ import annotations

import errno
import os
import threading
from collections.abc import Callable
from pathlib import Path

__all__ = ["no_space", "write_atomic"]


def write_atomic(path: Path, write: Callable[[Path], object]) -> Path:
    """``write(tmp)`` to a temporary name beside ``path`` (unique to this process and
    thread), then rename it into place; missing parent folders are created."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def no_space(exc: BaseException | None) -> bool:
    """Whether ``exc`` says a disk is full (also as HDF5's own error text, in which h5py
    does not always keep the errno)."""
    if isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT):
        return True
    text = str(exc) if exc is not None else ""
    return "No space left on device" in text or "Disk quota exceeded" in text
