"""sandpic: moving sand pictures (Zhang et al., IEEE TVCG 2018) and parameter sweeps of them.

``run_scene`` and ``Result`` load the whole pipeline on first use, so that importing a
part of sandpic (reading scenes, planning a sweep) loads no physics.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from sandpic.scene import Scene, SceneError, parse_scene
from sandpic.scene_file import load_scene

if TYPE_CHECKING:
    from sandpic.pipeline import Result, run_scene

__all__ = ["Result", "Scene", "SceneError", "load_scene", "parse_scene", "run_scene"]
__version__ = "0.1.0"


def __getattr__(name: str) -> Any:
    if name in ("Result", "run_scene"):
        from sandpic import pipeline

        return getattr(pipeline, name)
    raise AttributeError(f"module 'sandpic' has no attribute {name!r}")
