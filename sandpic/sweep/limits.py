"""A run in a process of its own, for the limits Dask does not give one task: a timeout
and a memory limit (``sandpic sweep run --timeout --memory-limit``).

The run's process is forked from a fork server that has sandpic imported (a few ms a run,
not an import). A run past its timeout is killed; a run that asks for more memory than its
limit (its address space, over what the process had at its start) fails with MemoryError
inside its own process; a run whose process dies (a crash in the solver) fails with the
signal. In each case the Dask worker carries on with the next run.
"""

from __future__ import annotations

import multiprocessing
import resource
from collections.abc import Callable
from multiprocessing.connection import Connection
from typing import Any

import psutil

__all__ = ["RunFailed", "run_limited"]


class RunFailed(RuntimeError):
    """A run stopped by a limit, or whose process died, or that raised in its process."""


_CONTEXT = multiprocessing.get_context("forkserver")
_CONTEXT.set_forkserver_preload(["sandpic.sweep.task"])


def run_limited(
    function: Callable[..., Any],
    args: tuple[Any, ...],
    *,
    timeout: float | None,
    memory_mib: float | None,
) -> Any:
    """``function(*args)`` in a child process, within ``timeout`` seconds and
    ``memory_mib`` MiB more address space than the child starts with."""
    receive, send = _CONTEXT.Pipe(duplex=False)
    child = _CONTEXT.Process(target=_child, args=(send, function, args, memory_mib), daemon=True)
    child.start()
    send.close()
    try:
        if not receive.poll(timeout):
            child.kill()
            raise RunFailed(f"the run exceeded its timeout of {timeout:g} s and was stopped")
        try:
            ok, value = receive.recv()
        except EOFError:
            child.join()
            raise RunFailed(f"the run's process died (exit code {child.exitcode})") from None
    finally:
        child.join(timeout=10)
        if child.is_alive():
            child.kill()
            child.join()
        receive.close()
    if not ok:
        raise RunFailed(value)
    return value


def _child(
    send: Connection, function: Callable[..., Any], args: tuple[Any, ...], memory_mib: float | None
) -> None:
    if memory_mib is not None:
        start = psutil.Process().memory_info().vms
        limit = start + int(memory_mib * 2**20)
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    try:
        result = (True, function(*args))
    except MemoryError:
        result = (False, f"MemoryError: the run exceeded its memory limit of {memory_mib:g} MiB")
    except Exception as exc:  # reported to the parent, which raises it as the run's failure
        result = (False, f"{type(exc).__name__}: {exc}")
    send.send(result)
    send.close()
