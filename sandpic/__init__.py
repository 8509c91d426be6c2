"""sandpic: moving sand pictures (Zhang et al., IEEE TVCG 2018) and parameter sweeps of them.

One scene: ``load_scene`` reads a scene file, ``run_scene`` runs it and returns its
``Result``. Sweeps: ``plan_sweep`` plans one (a ``SweepPlan``), ``run_sweep`` runs it on
Dask and ``open_results`` opens its dataset, whose ``ds.sandpic`` accessor
(``SandpicAccessor``) browses, pictures, compares (a ``Comparison``) and catalogs its runs.
Bad input raises ``SceneError``; a sweep stopped mid-way, ``SweepError``. Every name is
documented in ``docs/python.md``.

The names past the scene's load what they need on first use, so that importing a part
of sandpic (reading scenes, planning a sweep in a worker) loads no physics, no Dask and
no xarray.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from sandpic.scene import Scene, SceneError, parse_scene
from sandpic.scene_file import load_scene
from sandpic.sweep.errors import SweepError
from sandpic.version import __version__

if TYPE_CHECKING:
    from sandpic.api import (
        Comparison,
        SandpicAccessor,
        SweepPlan,
        open_results,
        plan_sweep,
        run_sweep,
    )
    from sandpic.pipeline import Result, run_scene

__all__ = [
    "Comparison",
    "Result",
    "SandpicAccessor",
    "Scene",
    "SceneError",
    "SweepError",
    "SweepPlan",
    "__version__",
    "load_scene",
    "open_results",
    "parse_scene",
    "plan_sweep",
    "run_scene",
    "run_sweep",
]

#: The names loaded on first use, by the module that holds them.
_LAZY = {
    "Result": "sandpic.pipeline",
    "run_scene": "sandpic.pipeline",
    "Comparison": "sandpic.api.accessor",
    "SandpicAccessor": "sandpic.api.accessor",
    "SweepPlan": "sandpic.api.plans",
    "plan_sweep": "sandpic.api.plans",
    "open_results": "sandpic.api.dataset",
    "run_sweep": "sandpic.api.running",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'sandpic' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
