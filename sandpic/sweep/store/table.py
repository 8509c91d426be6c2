"""The states of runs: the status codes (:data:`STATES`) and :class:`Table`, the state
of some runs as the dataset, ``status`` and browsing read it."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sandpic.sweep.store.runs import RunFile

#: A run's status in the dataset and its index, by code.
STATES = ("missing", "done", "failed", "corrupt")
MISSING, DONE, FAILED, CORRUPT = range(4)


@dataclass
class Table:
    """The state of some runs, in the order asked: status code (:data:`STATES`), error,
    model, metrics (:data:`METRICS` columns), image height and width and surface columns
    of a done run; ``key``, what decided it (nothing, the run file or the failure
    record, with that file's inode, size and modification time); ``reused``, its
    position in the old dataset's index when taken from there (-1 when read now);
    ``fresh``, the run files read now (or taken from their writers' reports), by
    position, and ``images``, the pictures that came with those reports."""

    ids: list[str]
    state: np.ndarray
    error: list[str]
    model: list[str]
    metrics: np.ndarray
    key: np.ndarray
    shape: np.ndarray
    reused: np.ndarray
    fresh: dict[int, RunFile]
    images: dict[int, np.ndarray]
    root: Path

    def status(self, i: int) -> str:
        return STATES[int(self.state[i])]

    def message(self, i: int) -> str:
        """The error of run ``i`` as ``status`` shows it (a corrupt run names its file)."""
        if self.state[i] == CORRUPT:
            return f"unreadable run file {self.root / (self.ids[i] + '.h5')}"
        return self.error[i]
