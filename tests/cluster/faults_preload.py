"""A Dask worker preload (``dask worker --preload THIS_FILE``) for test_faults.py: a run
raises when the test asks it to.

For every file ``$SANDPIC_FAULTS/<run id>``, one attempt at that run raises
``RuntimeError`` before computing anything and removes the file (one attempt, whichever
worker makes it: only one process can unlink a file). Every attempt appends a line
``<run id> <worker name> raised|computed`` to ``$SANDPIC_FAULTS/attempts.log``. Importing
this module changes nothing (pytest imports it for its doctests); :func:`dask_setup`,
which Dask calls in the worker at its start, puts the fault in.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any


def dask_setup(worker: Any) -> None:
    """Wrap the worker's ``sandpic.sweep.task.compute`` (what a run's task calls)."""
    import sandpic.sweep.task as task

    compute, folder = task.compute, Path(os.environ["SANDPIC_FAULTS"])

    def faulty(scene_path: str, values: dict[str, Any], expected_id: str, **options: Any) -> Any:
        try:
            (folder / expected_id).unlink()
        except FileNotFoundError:
            _log(folder, f"{expected_id} {worker.name} computed")
            return compute(scene_path, values, expected_id, **options)
        _log(folder, f"{expected_id} {worker.name} raised")
        raise RuntimeError(f"injected fault: run {expected_id} raised once")

    task.compute = faulty


def _log(folder: Path, line: str) -> None:
    with (folder / "attempts.log").open("a") as log:
        log.write(line + "\n")
