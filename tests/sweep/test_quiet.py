"""What the embedded cluster's workers leave off the terminal (:mod:`sandpic.sweep.quiet`),
and what they still print."""

from __future__ import annotations

import logging
import sys

import pytest

from sandpic.sweep.quiet import WORKER_LOGGERS, QuietWorkers


@pytest.fixture
def worker_logs(caplog: pytest.LogCaptureFixture):
    """The records a worker's loggers pass once :class:`QuietWorkers` is set up (in this
    process, its hooks and filters taken back after)."""
    hooks = sys.excepthook, sys.unraisablehook
    QuietWorkers().setup(worker=None)
    caplog.set_level(logging.INFO)
    yield caplog
    sys.excepthook, sys.unraisablehook = hooks
    for name in WORKER_LOGGERS:
        logging.getLogger(name).filters.clear()


@pytest.mark.parametrize(
    "message",
    [
        "Compute Failed ... OSError: [Errno 28] No space left on device",
        "Compute Failed ... OSError: [Errno 122] Disk quota exceeded",
        "run 0123456789abcdef ended with CancelledError",
        "Failed to communicate with scheduler during heartbeat.",
    ],
)
def test_echoes_of_a_full_disk_and_of_a_closed_scheduler_are_dropped(
    worker_logs: pytest.LogCaptureFixture, message: str
) -> None:
    for name in WORKER_LOGGERS:
        logging.getLogger(name).error(message)
    assert worker_logs.records == []


def test_a_run_that_failed_otherwise_is_still_logged(worker_logs: pytest.LogCaptureFixture) -> None:
    logging.getLogger("distributed.worker").error("Compute Failed ... ZeroDivisionError")
    assert [r.getMessage() for r in worker_logs.records] == ["Compute Failed ... ZeroDivisionError"]
