"""The tiny scenes, sweeps and stored results of ``tests/sweep`` (one module's cluster)."""

from tests.sweep.conftest import palettes, results, scheduler, sweep_file

__all__ = ["palettes", "results", "scheduler", "sweep_file"]
