"""Scene description: what a scene file says, validated and fully resolved.

The schema of a scene (a dataclass per table: :mod:`sandpic.scene.schema`), its key table
(per table its keys, their kinds and checks: :mod:`sandpic.scene.keys`), and the generic
validator :func:`parse_scene` (:mod:`sandpic.scene.reader`), which turns a raw tree into a
frozen :class:`Scene`; :func:`scene_tree` gives its canonical form
(:mod:`sandpic.scene.tree`). Any problem raises :class:`SceneError`, whose message is one
line naming the file, the dotted key and what is wrong. Reading scene files and setting
dotted keys (``--set``, sweep axes) is :mod:`sandpic.scene_file`'s. The names of models,
engines and settling laws that a scene may use are :mod:`sandpic.registry`'s.

Lengths in a scene are window pixels unless the key says ``_mm``
(1 px = ``window.mm_per_px`` mm, 0.2 by default: a 200 x 140 mm frame).
"""

from sandpic.scene.keys import PARTS, SECTIONS
from sandpic.scene.reader import check_top_level, parse_part, parse_scene
from sandpic.scene.schema import (
    MODEL_DEFAULT,
    PALETTES,
    PAPER_DEFAULTS,
    GrainClasses,
    Initialization,
    PatternRow,
    Physics,
    Region,
    Rendering,
    Scene,
    SceneError,
    Segmentation,
    Window,
)
from sandpic.scene.tree import part_tree, scene_tree

__all__ = [
    "MODEL_DEFAULT",
    "PALETTES",
    "PAPER_DEFAULTS",
    "PARTS",
    "SECTIONS",
    "GrainClasses",
    "Initialization",
    "PatternRow",
    "Physics",
    "Region",
    "Rendering",
    "Scene",
    "SceneError",
    "Segmentation",
    "Window",
    "check_top_level",
    "parse_part",
    "parse_scene",
    "part_tree",
    "scene_tree",
]

# The public classes go by the package's name, as they did when it was one module: in
# tracebacks, reprs and pickles (the sweep's workers send them back and forth).
for _cls in (
    GrainClasses, Initialization, PatternRow, Physics, Region, Rendering, Scene, SceneError,
    Segmentation, Window,
):  # fmt: skip
    _cls.__module__ = __name__
