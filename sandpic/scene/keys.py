"""The key table of a scene file: for each table, every key's kind of value and the checks
it must pass (:data:`SECTIONS`), the top-level keys (:data:`TOP_LEVEL`), and which of them
each part of a scene reads (:data:`PARTS`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from sandpic.registry import ENGINES, MODELS, SETTLING
from sandpic.scene.schema import (
    GrainClasses,
    Initialization,
    PatternRow,
    Physics,
    Rendering,
    Segmentation,
    Window,
)

__all__ = [
    "PARTS",
    "SECTIONS",
    "TOP_LEVEL",
    "UNIT",
    "Check",
    "Key",
    "above",
    "at_least",
    "at_most",
    "below",
    "known",
    "one_of",
    "ordered",
    "show",
]

#: A check of a value: None when it passes, else the problem in a few words.
Check = Callable[[Any], "str | None"]


@dataclass(frozen=True)
class Key:
    """A key of a scene file: its kind of value, the checks it must pass, and whether it
    may be left unset (None). Its default is its dataclass field's
    (:mod:`sandpic.scene.schema`)."""

    kind: str  # int, float, bool, str, path, range, rgb, float4
    checks: tuple[Check, ...] = ()
    optional: bool = False


def at_least(lo: float) -> Check:
    return lambda v: None if min(_flat(v)) >= lo else f"must be >= {lo}, got {show(v)}"


def above(lo: float) -> Check:
    return lambda v: None if min(_flat(v)) > lo else f"must be > {lo}, got {show(v)}"


def at_most(hi: float) -> Check:
    return lambda v: None if max(_flat(v)) <= hi else f"must be <= {hi}, got {show(v)}"


def below(hi: float) -> Check:
    return lambda v: None if max(_flat(v)) < hi else f"must be < {hi}, got {show(v)}"


def one_of(*names: str) -> Check:
    return lambda v: None if v in names else f"must be one of {', '.join(names)}; got {v!r}"


def known(what: str, names: Sequence[str]) -> Check:
    return lambda v: None if v in names else f"unknown {what} {v!r} (known: {', '.join(names)})"


def ordered(v: Any) -> str | None:
    return None if v[0] <= v[1] else f"must be [low, high] with low <= high, got {show(v)}"


def _flat(v: Any) -> list[float]:
    return [float(x) for x in v] if isinstance(v, tuple) else [float(v)]


def show(v: Any) -> str:
    return "[" + ", ".join(_num(x) for x in v) + "]" if isinstance(v, tuple) else _num(v)


def _num(x: Any) -> str:
    return repr(x) if not isinstance(x, float) else f"{x:g}"


_POSITIVE_RANGE = Key("range", (at_least(1.0), ordered))
_ECCENTRICITY = Key("range", (at_least(0.0), below(1.0), ordered))
UNIT = (at_least(0.0), at_most(1.0))

_WINDOW = {
    "width": Key("int", (at_least(8), at_most(20000))),
    "height": Key("int", (at_least(8), at_most(20000))),
    "init_height": Key("int", (at_least(1),)),
    "mm_per_px": Key("float", (above(0.0),)),
}
_GRAINS = {
    "density": Key("float4", (above(0.0),)),
    "diameter_mm": Key("float4", (above(0.0),)),
    "fraction": Key("float4", (at_least(0.0),)),
    "jitter": Key("float", UNIT),
}
_INITIALIZATION = {
    "method": Key("str", (one_of("tessellation", "halftone"),)),
    "tessellation": Key("str", (one_of("uniform", "rows", "strips"),)),
    "cell_width": _POSITIVE_RANGE,
    "cell_height": _POSITIVE_RANGE,
    "dominant": Key("float", UNIT),
    "image": Key("path", optional=True),
    "invert": Key("bool"),
}
_SEGMENTATION = {
    "method": Key("str", (one_of("ellipses", "sketch", "pattern"),)),
    "semi_major": _POSITIVE_RANGE,
    "eccentricity": _ECCENTRICITY,
    "sketch": Key("path", optional=True),
    "alpha": Key("float", (at_least(0.0),)),
    "min_semi_major": Key("float", (at_least(1.0),)),
    "insert_gap": Key("float", (above(0.0),)),
    "insert_scale": Key("float", (above(0.0),)),
    "insert_eccentricity": _ECCENTRICITY,
    "separator": Key("float", (at_least(0.0),)),
}
_PATTERN_ROW = {
    "semi_major": Key("range", (at_least(1.0),)),
    "eccentricity": Key("range", (at_least(0.0), below(1.0))),
}
_PHYSICS = {
    "model": Key("str", (known("model", list(MODELS)),)),
    "engine": Key("str", (known("engine", list(ENGINES)),)),
    "friction": Key("float", (at_least(0.0), at_most(10.0))),
    "restitution": Key("float", UNIT),
    "gravity": Key("float", (above(0.0),)),
    "outlet_width_mm": Key("float", (above(0.0),)),
    "repose_deg": Key("float", (above(0.0), below(90.0)), optional=True),
    "packing": Key("float", (above(0.0), at_most(1.0))),
    "iterations": Key("int", (at_least(1), at_most(200))),
    "step_seconds": Key("float", (above(0.0),)),
    "step_fraction": Key("float", (above(0.0), at_most(0.45))),
    "terminal_fall_mm": Key("float", (above(0.0),)),
    "release_rate": Key("int", (at_least(1),)),
    "cycle": Key("int", (at_least(1),)),
    "static_speed": Key("float", (above(0.0),)),
    "static_angle_deg": Key("float", (above(0.0), below(90.0))),
    "static_thickness_mm": Key("float", (above(0.0),)),
    "settle_steps": Key("int", (at_least(0),)),
    "rest_fraction": Key("float", UNIT),
    "substeps": Key("int", (at_least(1), at_most(64)), optional=True),
    "overlap_fix": Key("float", (above(0.0), at_most(1.0)), optional=True),
    "slop": Key("float", (at_least(0.0), at_most(0.5)), optional=True),
    "settling": Key("str", (known("settling law", list(SETTLING)),), optional=True),
    "fluid_density": Key("float", (above(0.0),), optional=True),
    "fluid_viscosity": Key("float", (above(0.0),), optional=True),
    "sleep": Key("bool", optional=True),
    "bodies_in_flight": Key("bool", optional=True),
    "rolling_resistance": Key("float", (at_least(0.0), at_most(1.0)), optional=True),
}
_RENDERING = {
    "background": Key("rgb"),
    "background_image": Key("path", optional=True),
    "figure_mask": Key("path", optional=True),
    "figure_p": Key("float", UNIT),
    "mirror": Key("bool"),
    "frame_cycles": Key("int", (at_least(0),)),
}
#: Each table of a scene file: its dataclass and its keys (the schema; docs/scene-files.md's
#: reference is tested against it).
SECTIONS: dict[str, tuple[type, dict[str, Key]]] = {
    "window": (Window, _WINDOW),
    "grains": (GrainClasses, _GRAINS),
    "initialization": (Initialization, _INITIALIZATION),
    "segmentation": (Segmentation, _SEGMENTATION),
    "segmentation.rows": (PatternRow, _PATTERN_ROW),
    "physics": (Physics, _PHYSICS),
    "rendering": (Rendering, _RENDERING),
}
TOP_LEVEL = {
    "seed",
    "flips",
    "window",
    "grains",
    "colours",
    "initialization",
    "segmentation",
    "regions",
    "physics",
    "rendering",
}


#: The parts of a resolved scene (the fields of :class:`Scene` that :func:`scene_tree`
#: holds), in the order :func:`parse_scene` reads them, each with the top-level keys of
#: the raw tree it reads.
PARTS: dict[str, tuple[str, ...]] = {
    "seed": ("seed",),
    "window": ("window",),
    "grains": ("grains",),
    "regions": ("window", "initialization", "segmentation", "regions"),
    "physics": ("physics",),
    "rendering": ("rendering",),
    "colours": ("colours",),
    "flips": ("flips",),
}
