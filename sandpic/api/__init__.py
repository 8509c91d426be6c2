"""sandpic from Python: plan and run sweeps, open and look at their results.

The public names (re-exported as ``sandpic.plan_sweep`` and so on, documented in
``docs/python.md``): :func:`~sandpic.api.plans.plan_sweep` and
:class:`~sandpic.api.plans.SweepPlan`, :func:`~sandpic.api.running.run_sweep`,
:func:`~sandpic.api.dataset.open_results`, and the ``ds.sandpic`` accessor,
:class:`~sandpic.api.accessor.SandpicAccessor`, with the
:class:`~sandpic.api.accessor.Comparison` it returns. The command line
(:mod:`sandpic.cli`) is a layer over these modules: the same checks, the same one-line
errors. Each name loads its module on first use, so that a command that only reads a
plan loads neither xarray nor Dask.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from sandpic.api.accessor import Comparison, SandpicAccessor
    from sandpic.api.dataset import open_results
    from sandpic.api.plans import SweepPlan, plan_sweep
    from sandpic.api.running import run_sweep

__all__ = ["Comparison", "SandpicAccessor", "SweepPlan", "open_results", "plan_sweep", "run_sweep"]

#: Each public name by the module that holds it.
MODULES = {
    "Comparison": "sandpic.api.accessor",
    "SandpicAccessor": "sandpic.api.accessor",
    "SweepPlan": "sandpic.api.plans",
    "plan_sweep": "sandpic.api.plans",
    "open_results": "sandpic.api.dataset",
    "run_sweep": "sandpic.api.running",
}


def __getattr__(name: str) -> Any:
    if name in MODULES:
        return getattr(importlib.import_module(MODULES[name]), name)
    raise AttributeError(f"module 'sandpic.api' has no attribute {name!r}")
