"""sandpic: moving sand pictures (Zhang et al., IEEE TVCG 2018) and parameter sweeps of them."""

from sandpic.pipeline import Result, run_scene
from sandpic.scene import Scene, SceneError, load_scene, parse_scene

__all__ = ["Result", "Scene", "SceneError", "load_scene", "parse_scene", "run_scene"]
__version__ = "0.1.0"
