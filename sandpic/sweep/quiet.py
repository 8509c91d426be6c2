"""What a sweep leaves off the terminal: the echoes of a full disk, which the sweep's one
line (:class:`sandpic.sweep.runner.DiskFull`) already reports.

A write that fails for want of room leaves h5py objects that fail again as they are freed,
each printing its traceback twice (through :data:`sys.excepthook` and
:data:`sys.unraisablehook`, from their deallocation), and a worker logs every such run as
"Compute Failed", and each run the sweep then cancels as "ended with CancelledError".
As the sweep closes its embedded cluster, a worker whose heartbeat was in flight logs
"Failed to communicate with scheduler during heartbeat" with the traceback of the closed
connection: the embedded scheduler lives in the sweep's own process, so it is gone only
when the sweep ends (or dies), and the sweep's last line says how.
:func:`quiet_no_space` filters the first out of a process's hooks; :class:`QuietWorkers`,
a worker plugin the embedded cluster's workers get (their output is the terminal's), does
that and filters those log records out of the workers' loggers. Anything else is printed
as before: a run that fails for another reason keeps its "Compute Failed" and traceback.
"""

from __future__ import annotations

import logging
import sys
from types import TracebackType
from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin

from sandpic.files import no_space

__all__ = ["QuietWorkers", "quiet_no_space"]

#: The loggers of a worker whose records about a full disk, or a cancelled run, are dropped.
WORKER_LOGGERS = ("distributed.worker", "distributed.worker.state_machine")


def quiet_no_space() -> None:
    """Leave off this process's standard error the exceptions printed by its hooks that
    say a disk is full (:func:`sandpic.files.no_space`); the others are printed as before.
    Installing it twice changes nothing."""
    if getattr(sys.excepthook, "sandpic_quiet", False):
        return
    except_hook, unraisable_hook = sys.excepthook, sys.unraisablehook

    def excepthook(
        kind: type[BaseException], value: BaseException, tb: TracebackType | None
    ) -> None:
        if not no_space(value):
            except_hook(kind, value, tb)

    def unraisablehook(unraisable: Any) -> None:
        if not no_space(unraisable.exc_value):
            unraisable_hook(unraisable)

    excepthook.sandpic_quiet = True  # type: ignore[attr-defined]
    sys.excepthook, sys.unraisablehook = excepthook, unraisablehook


class _Echoes(logging.Filter):
    """Drops the log records of a run that failed for want of room, or was cancelled, and
    of a heartbeat that found the embedded scheduler closed (module docstring)."""

    def filter(self, record: logging.LogRecord) -> bool:
        text = record.getMessage()
        return not (
            "No space left on device" in text
            or "Disk quota exceeded" in text
            or "ended with CancelledError" in text
            or "Failed to communicate with scheduler during heartbeat" in text
        )


class QuietWorkers(WorkerPlugin):
    """A worker plugin: :func:`quiet_no_space` in the worker, and its loggers
    (:data:`WORKER_LOGGERS`) without the records of runs that found the disk full or were
    cancelled, and of heartbeats that found the embedded scheduler gone (the sweep's own
    line says why)."""

    name = "sandpic-quiet"
    idempotent = True

    def setup(self, worker: Any) -> None:
        quiet_no_space()
        for name in WORKER_LOGGERS:
            logger = logging.getLogger(name)
            if not any(isinstance(f, _Echoes) for f in logger.filters):
                logger.addFilter(_Echoes())
