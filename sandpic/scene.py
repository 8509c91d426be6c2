"""Scene description: what a scene file says, validated and fully resolved.

The schema of a scene (a dataclass per table, and per table its keys: kind and checks,
:data:`SECTIONS`) and the generic validator :func:`parse_scene`, which turns a raw tree
into a frozen :class:`Scene`. Any problem raises :class:`SceneError`, whose message is
one line naming the file, the dotted key and what is wrong. Reading scene files and
setting dotted keys (``--set``, sweep axes) is :mod:`sandpic.scene_file`'s.

Lengths in a scene are window pixels unless the key says ``_mm``
(1 px = ``window.mm_per_px`` mm, 0.2 by default: a 200 x 140 mm frame).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from sandpic.registry import ENGINES, MODELS, OVERLAP_FIX, SETTLING, SLOP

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

RGB = tuple[int, int, int]
Range = tuple[float, float]

#: Named colour sets C1..C4 of the paper's figures (Sec. 10).
PALETTES: dict[str, tuple[RGB, RGB, RGB, RGB]] = {
    "mountains": ((51, 55, 56), (98, 102, 105), (90, 190, 120), (190, 198, 200)),
    "sunset": ((10, 10, 10), (63, 63, 63), (198, 53, 59), (240, 182, 40)),
    "desert": ((26, 12, 10), (100, 30, 10), (200, 100, 20), (250, 140, 30)),
}


class SceneError(ValueError):
    """A scene file or override is invalid; the message is one line for the user."""


@dataclass(frozen=True)
class Window:
    """Working window (Sec. 4.1): the initialization region is its top ``init_height`` rows."""

    width: int = 1000
    height: int = 700
    init_height: int = 350
    mm_per_px: float = 0.2


@dataclass(frozen=True)
class GrainClasses:
    """The four grain classes S1..S4 (Sec. 4.1)."""

    density: tuple[float, float, float, float] = (3.2, 3.2, 2.7, 2.7)
    diameter_mm: tuple[float, float, float, float] = (0.2, 0.2, 0.1, 0.1)
    fraction: tuple[float, float, float, float] = (3 / 8, 3 / 8, 1 / 8, 1 / 8)


@dataclass(frozen=True)
class Initialization:
    """How a region's grains get their classes and colours (Sec. 4.2-4.4).

    ``method = "tessellation"``: rectangles (``tessellation`` = ``"uniform"``,
    ``"rows"`` with heights growing from ``cell_height[0]`` at the top to
    ``cell_height[1]`` at the bottom and widths drawn from ``cell_width``, or
    ``"strips"``: full-width rows of heights drawn from ``cell_height``), each
    filled by Algorithm 1 with dominant-colour probability ``dominant``.
    ``method = "halftone"``: ``image`` in grey scale, Floyd-Steinberg to 4 levels,
    darkest level to S1/C1.
    """

    method: str = "tessellation"
    tessellation: str = "rows"
    cell_width: Range = (30.0, 90.0)
    cell_height: Range = (8.0, 30.0)
    dominant: float = 0.8
    image: Path | None = None
    invert: bool = False


@dataclass(frozen=True)
class PatternRow:
    """One row of a regular pattern (Sec. 10): a unit of two ellipses repeated along x."""

    semi_major: Range = (40.0, 25.0)
    eccentricity: Range = (0.6, 0.8)


@dataclass(frozen=True)
class Segmentation:
    """How a region is cut into ellipse cells (Sec. 5, 9, 10).

    ``method = "ellipses"``: random ellipses with semi-major axis in ``semi_major``
    and eccentricity in ``eccentricity`` until the region is covered.
    ``method = "sketch"``: ellipses placed under the sketch's arcs (Sec. 5.2),
    the rest of the region covered as for ``"ellipses"``.
    ``method = "pattern"``: rows of two-ellipse units (``rows``, cycled bottom-up),
    optionally separated by rectangles ``separator`` px thick.
    """

    method: str = "ellipses"
    semi_major: Range = (60.0, 140.0)
    eccentricity: Range = (0.45, 0.65)
    sketch: Path | None = None
    alpha: float = 0.3
    min_semi_major: float = 20.0
    insert_gap: float = 1.2
    insert_scale: float = 0.6
    insert_eccentricity: Range = (0.96, 0.98)
    rows: tuple[PatternRow, ...] = (PatternRow(),)
    separator: float = 0.0


@dataclass(frozen=True)
class Region:
    """A rectangle of the initialization region with its own initialization and cells
    (the paper's Fig. 17: mountains and clouds). Bounds are window pixels, end exclusive."""

    x0: int
    x1: int
    y0: int
    y1: int
    initialization: Initialization
    segmentation: Segmentation


class _ModelDefault:
    def __repr__(self) -> str:
        return "<the model's default>"


#: Default of a physics key that its model may set (``Model.defaults`` of
#: :data:`sandpic.physics.MODELS`); a model that does not takes :data:`PAPER_DEFAULTS`.
MODEL_DEFAULT: Any = _ModelDefault()
#: The paper's values of the keys whose default a model may set: the static threshold
#: 3e-5 m/s (Sec. 8.1) and 10 solver iterations.
PAPER_DEFAULTS: dict[str, Any] = {"iterations": 10, "static_speed": 3e-5}


@dataclass(frozen=True)
class Physics:
    """Deposit model and contact parameters (Sec. 7, 8).

    ``heightfield`` (the fast model) piles grains at the angle of repose
    ``repose_deg``; when that is unset it is ``atan(friction)`` (Coulomb).

    The body models (``full``, ``bcre``, ``three_layer``; :mod:`sandpic.physics.bodies`)
    step their grains in the engine ``engine`` (:mod:`sandpic.physics.engines`) and use
    the rest: solver ``iterations``; ``step_seconds``, the real time a step stands
    for (the paper's PhysX step); ``step_fraction``, the largest displacement per
    step as a fraction of the smallest diameter (it sets the terminal speed, see
    :mod:`sandpic.physics.units`); ``terminal_fall_mm``, how far a grain falls from rest
    before it sinks at the terminal speed (it sets gravity per step); ``release_rate``,
    grains released per step; Algorithm 2 every ``cycle`` steps with the static threshold
    ``static_speed`` (m/s), the slope limit ``static_angle_deg`` (the paper's alpha =
    pi/6) and the static layer's thickness ``static_thickness_mm``; ``settle_steps``, the
    most steps spent settling after the last landing, and ``rest_fraction``, the share of
    the grains that may still move when the run ends (a few always jitter).

    Those steps are base steps: ``substeps`` (None: 1, the default; body models only)
    cuts each into that many solver steps at the same physics, so that the step refines
    the numerics alone. The grains fall as fast in mm/s, are released as many a second,
    and Algorithm 2 runs as often in seconds (:func:`sandpic.physics.units.stepping`,
    ``docs/physics.md``). The engines' other numerics: ``overlap_fix``, the fraction of an
    overlap beyond the ``slop`` (a fraction of the smallest diameter) pushed apart a
    solver step (None: :data:`~sandpic.physics.engines.OVERLAP_FIX` and
    :data:`~sandpic.physics.engines.SLOP`).

    ``settling`` (:mod:`sandpic.physics.settling`): ``"uniform"`` (None, the default: every
    class sinks at one terminal speed) or ``"water"`` (each class at its own, through a
    fluid of density ``fluid_density`` and viscosity ``fluid_viscosity``, water at 20 C when
    left out), in every model.

    ``static_speed`` and ``iterations`` left out (in a scene file, or here) take the
    model's own defaults on its engine (``Model.defaults_on``), else
    :data:`PAPER_DEFAULTS`: the paper's 3e-5 m/s and 10 iterations, but 1e-4 m/s for
    ``three_layer``, with 30 iterations on pymunk.

    Examples
    --------
    >>> Physics(model="three_layer").iterations, Physics(model="full").iterations
    (10, 10)
    >>> Physics(model="three_layer", engine="pymunk").iterations
    30
    """

    model: str = "heightfield"
    engine: str = "numba"
    friction: float = 0.4
    restitution: float = 0.1
    gravity: float = 9.81
    outlet_width_mm: float = 15.0
    repose_deg: float | None = None
    packing: float = 0.8
    iterations: int = MODEL_DEFAULT
    step_seconds: float = 0.016
    step_fraction: float = 0.45
    terminal_fall_mm: float = 2.0
    release_rate: int = 64
    cycle: int = 40
    static_speed: float = MODEL_DEFAULT
    static_angle_deg: float = 30.0
    static_thickness_mm: float = 2.0
    settle_steps: int = 4000
    rest_fraction: float = 1e-4
    substeps: int | None = None  # None: 1 (left out, or 1); see substep_count
    overlap_fix: float | None = None  # None: engines.OVERLAP_FIX (left out, or that)
    slop: float | None = None  # None: engines.SLOP (left out, or that)
    settling: str | None = None  # None: "uniform" (left out, or named)
    fluid_density: float | None = None  # "water": g/cm^3, None for water at 20 C
    fluid_viscosity: float | None = None  # "water": dynamic, mPa s, None for water at 20 C

    @property
    def substep_count(self) -> int:
        """Solver steps a base step (``substeps``, 1 when left out)."""
        return self.substeps or 1

    def __post_init__(self) -> None:
        own = MODELS[self.model].defaults_on(self.engine) if self.model in MODELS else {}
        for name, paper in PAPER_DEFAULTS.items():
            if getattr(self, name) is MODEL_DEFAULT:
                object.__setattr__(self, name, own.get(name, paper))


@dataclass(frozen=True)
class Rendering:
    """How the deposit becomes a picture (Sec. 10).

    ``background``: colour of the emptied window; ``background_image`` replaces
    it above the pile (Fig. 14g). ``figure_mask``: a picture of the window's size
    whose dark pixels are figures; grains there take C1 (p ``figure_p``) or C2
    (Fig. 16). ``mirror``: stack the pile band under its vertical mirror image (Fig. 18).
    ``frame_cycles``: record a frame of the window every this many cycles while the
    grains fall (0: none; :mod:`sandpic.frames`).
    """

    background: RGB = (222, 228, 232)
    background_image: Path | None = None
    figure_mask: Path | None = None
    figure_p: float = 0.7
    mirror: bool = False
    frame_cycles: int = 0


@dataclass(frozen=True)
class Scene:
    """A validated, fully resolved scene.

    ``source`` is the scene file (relative paths in it are resolved against its
    folder); ``params`` is the resolved parameter tree as plain TOML values, the
    canonical form that run ids will hash.
    """

    seed: int = 0
    window: Window = Window()
    grains: GrainClasses = GrainClasses()
    colours: tuple[RGB, RGB, RGB, RGB] = PALETTES["mountains"]
    regions: tuple[Region, ...] = ()
    physics: Physics = Physics()
    rendering: Rendering = Rendering()
    flips: int | None = None  # None: one flip (``flips`` left out, or 1); see flip_count
    source: Path | None = None
    params: dict[str, Any] = field(default_factory=dict, compare=False)

    @property
    def flip_count(self) -> int:
        """How many times the frame is turned over (:mod:`sandpic.flip`): 1 or more."""
        return self.flips or 1

    def diameter_px(self) -> tuple[float, float, float, float]:
        """Grain diameters S1..S4 in window pixels."""
        d = tuple(mm / self.window.mm_per_px for mm in self.grains.diameter_mm)
        return (d[0], d[1], d[2], d[3])


# --------------------------------------------------------------------------- validation
#
# Each section of a scene file is described by a table of keys: the kind of value and
# the checks it must pass. Defaults come from the dataclasses above, so there is one
# place that says what a default is.

Check = Callable[[Any], "str | None"]


@dataclass(frozen=True)
class _Key:
    kind: str  # int, float, bool, str, path, range, rgb, float4
    checks: tuple[Check, ...] = ()
    optional: bool = False


def _at_least(lo: float) -> Check:
    return lambda v: None if min(_flat(v)) >= lo else f"must be >= {lo}, got {_show(v)}"


def _above(lo: float) -> Check:
    return lambda v: None if min(_flat(v)) > lo else f"must be > {lo}, got {_show(v)}"


def _at_most(hi: float) -> Check:
    return lambda v: None if max(_flat(v)) <= hi else f"must be <= {hi}, got {_show(v)}"


def _below(hi: float) -> Check:
    return lambda v: None if max(_flat(v)) < hi else f"must be < {hi}, got {_show(v)}"


def _one_of(*names: str) -> Check:
    return lambda v: None if v in names else f"must be one of {', '.join(names)}; got {v!r}"


def _known(what: str, names: Sequence[str]) -> Check:
    return lambda v: None if v in names else f"unknown {what} {v!r} (known: {', '.join(names)})"


def _ordered(v: Any) -> str | None:
    return None if v[0] <= v[1] else f"must be [low, high] with low <= high, got {_show(v)}"


def _flat(v: Any) -> list[float]:
    return [float(x) for x in v] if isinstance(v, tuple) else [float(v)]


def _show(v: Any) -> str:
    return "[" + ", ".join(_num(x) for x in v) + "]" if isinstance(v, tuple) else _num(v)


def _num(x: Any) -> str:
    return repr(x) if not isinstance(x, float) else f"{x:g}"


_POSITIVE_RANGE = _Key("range", (_at_least(1.0), _ordered))
_ECCENTRICITY = _Key("range", (_at_least(0.0), _below(1.0), _ordered))
_UNIT = (_at_least(0.0), _at_most(1.0))

_WINDOW = {
    "width": _Key("int", (_at_least(8), _at_most(20000))),
    "height": _Key("int", (_at_least(8), _at_most(20000))),
    "init_height": _Key("int", (_at_least(1),)),
    "mm_per_px": _Key("float", (_above(0.0),)),
}
_GRAINS = {
    "density": _Key("float4", (_above(0.0),)),
    "diameter_mm": _Key("float4", (_above(0.0),)),
    "fraction": _Key("float4", (_at_least(0.0),)),
}
_INITIALIZATION = {
    "method": _Key("str", (_one_of("tessellation", "halftone"),)),
    "tessellation": _Key("str", (_one_of("uniform", "rows", "strips"),)),
    "cell_width": _POSITIVE_RANGE,
    "cell_height": _POSITIVE_RANGE,
    "dominant": _Key("float", _UNIT),
    "image": _Key("path", optional=True),
    "invert": _Key("bool"),
}
_SEGMENTATION = {
    "method": _Key("str", (_one_of("ellipses", "sketch", "pattern"),)),
    "semi_major": _POSITIVE_RANGE,
    "eccentricity": _ECCENTRICITY,
    "sketch": _Key("path", optional=True),
    "alpha": _Key("float", (_at_least(0.0),)),
    "min_semi_major": _Key("float", (_at_least(1.0),)),
    "insert_gap": _Key("float", (_above(0.0),)),
    "insert_scale": _Key("float", (_above(0.0),)),
    "insert_eccentricity": _ECCENTRICITY,
    "separator": _Key("float", (_at_least(0.0),)),
}
_PATTERN_ROW = {
    "semi_major": _Key("range", (_at_least(1.0),)),
    "eccentricity": _Key("range", (_at_least(0.0), _below(1.0))),
}
_PHYSICS = {
    "model": _Key("str", (_known("model", list(MODELS)),)),
    "engine": _Key("str", (_known("engine", list(ENGINES)),)),
    "friction": _Key("float", (_at_least(0.0), _at_most(10.0))),
    "restitution": _Key("float", _UNIT),
    "gravity": _Key("float", (_above(0.0),)),
    "outlet_width_mm": _Key("float", (_above(0.0),)),
    "repose_deg": _Key("float", (_above(0.0), _below(90.0)), optional=True),
    "packing": _Key("float", (_above(0.0), _at_most(1.0))),
    "iterations": _Key("int", (_at_least(1), _at_most(200))),
    "step_seconds": _Key("float", (_above(0.0),)),
    "step_fraction": _Key("float", (_above(0.0), _at_most(0.45))),
    "terminal_fall_mm": _Key("float", (_above(0.0),)),
    "release_rate": _Key("int", (_at_least(1),)),
    "cycle": _Key("int", (_at_least(1),)),
    "static_speed": _Key("float", (_above(0.0),)),
    "static_angle_deg": _Key("float", (_above(0.0), _below(90.0))),
    "static_thickness_mm": _Key("float", (_above(0.0),)),
    "settle_steps": _Key("int", (_at_least(0),)),
    "rest_fraction": _Key("float", _UNIT),
    "substeps": _Key("int", (_at_least(1), _at_most(64)), optional=True),
    "overlap_fix": _Key("float", (_above(0.0), _at_most(1.0)), optional=True),
    "slop": _Key("float", (_at_least(0.0), _at_most(0.5)), optional=True),
    "settling": _Key("str", (_known("settling law", list(SETTLING)),), optional=True),
    "fluid_density": _Key("float", (_above(0.0),), optional=True),
    "fluid_viscosity": _Key("float", (_above(0.0),), optional=True),
}
_RENDERING = {
    "background": _Key("rgb"),
    "background_image": _Key("path", optional=True),
    "figure_mask": _Key("path", optional=True),
    "figure_p": _Key("float", _UNIT),
    "mirror": _Key("bool"),
    "frame_cycles": _Key("int", (_at_least(0),)),
}
#: Each table of a scene file: its dataclass and its keys (the schema; docs/scene-files.md's
#: reference is tested against it).
SECTIONS: dict[str, tuple[type, dict[str, _Key]]] = {
    "window": (Window, _WINDOW),
    "grains": (GrainClasses, _GRAINS),
    "initialization": (Initialization, _INITIALIZATION),
    "segmentation": (Segmentation, _SEGMENTATION),
    "segmentation.rows": (PatternRow, _PATTERN_ROW),
    "physics": (Physics, _PHYSICS),
    "rendering": (Rendering, _RENDERING),
}
_TOP_LEVEL = {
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


class _Reader:
    """Turns a raw TOML tree into dataclasses, raising one-line :class:`SceneError`s."""

    def __init__(self, label: str, base: Path | None) -> None:
        self.label = label
        self.base = base

    def fail(self, key: str, problem: str) -> SceneError:
        return SceneError(f"{self.label}: {key}: {problem}")

    def table(self, raw: Any, key: str) -> dict[str, Any]:
        if raw is None:
            return {}
        if not isinstance(raw, Mapping):
            raise self.fail(key, f"must be a table, got {type(raw).__name__}")
        return dict(raw)

    def section(self, cls: type, spec: dict[str, _Key], raw: Any, key: str, **extra: Any) -> Any:
        """Read table ``raw`` at dotted ``key`` into dataclass ``cls`` using ``spec``."""
        values = self.table(raw, key)
        unknown = sorted(set(values) - set(spec) - set(extra))
        if unknown:
            raise self.fail(f"{key}.{unknown[0]}", f"unknown key (known: {', '.join(spec)})")
        defaults = {f.name: f.default for f in fields(cls)}
        kwargs: dict[str, Any] = {}
        for name, k in spec.items():
            if name in values:
                kwargs[name] = self.value(values[name], k, f"{key}.{name}")
            else:
                kwargs[name] = defaults[name]
        kwargs.update(extra)
        return cls(**kwargs)

    def value(self, v: Any, k: _Key, key: str) -> Any:
        out = self.convert(v, k.kind, key)
        for check in k.checks:
            problem = check(out)
            if problem:
                raise self.fail(key, problem)
        return out

    def convert(self, v: Any, kind: str, key: str) -> Any:
        if kind == "bool":
            if not isinstance(v, bool):
                raise self.fail(key, f"must be true or false, got {v!r}")
            return v
        if kind == "str":
            if not isinstance(v, str):
                raise self.fail(key, f"must be a string, got {v!r}")
            return v
        if kind == "int":
            if isinstance(v, bool) or not isinstance(v, int):
                raise self.fail(key, f"must be an integer, got {v!r}")
            return v
        if kind == "float":
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise self.fail(key, f"must be a number, got {v!r}")
            if not math.isfinite(v):
                raise self.fail(key, f"must be a finite number, got {v!r}")
            return float(v)
        if kind == "path":
            if not isinstance(v, str) or not v:
                raise self.fail(key, f"must be a file path string, got {v!r}")
            path = Path(v)
            if not path.is_absolute() and self.base is not None:
                path = self.base / path
            path = path.resolve()
            if not path.is_file():
                raise self.fail(key, f"file not found: {path}")
            return path
        size = {"range": 2, "rgb": 3, "float4": 4}[kind]
        if not isinstance(v, list | tuple) or len(v) != size:
            raise self.fail(key, f"must be a list of {size} numbers, got {v!r}")
        if kind == "rgb":
            items = tuple(self.convert(x, "int", key) for x in v)
            if min(items) < 0 or max(items) > 255:
                raise self.fail(key, f"colour components must be 0..255, got {list(items)}")
            return items
        return tuple(self.convert(x, "float", key) for x in v)

    def colours(self, raw: Any) -> tuple[RGB, RGB, RGB, RGB]:
        if raw is None:
            return PALETTES["mountains"]
        if isinstance(raw, str):
            if raw not in PALETTES:
                raise self.fail(
                    "colours", f"unknown palette {raw!r} (known: {', '.join(PALETTES)})"
                )
            return PALETTES[raw]
        if not isinstance(raw, list) or len(raw) != 4:
            raise self.fail("colours", "must be a palette name or a list of 4 [r, g, b] colours")
        c = [self.convert(x, "rgb", f"colours[{i}]") for i, x in enumerate(raw)]
        return (c[0], c[1], c[2], c[3])


def _merged(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    return {**base, **over}


def parse_scene(
    raw: Mapping[str, Any], *, label: str = "<scene>", base: Path | None = None
) -> Scene:
    """Validate a raw scene tree (as read from TOML) into a :class:`Scene`.

    ``label`` names the source in error messages; relative file paths are resolved
    against ``base``. The parts are read in the order of :data:`PARTS`, so the first
    problem reported is that of the first part that has one.

    Examples
    --------
    >>> parse_scene({"physics": {"friction": 0.9}}).physics.friction
    0.9
    >>> parse_scene({"physics": {"friction": -1}})
    Traceback (most recent call last):
    ...
    sandpic.scene.SceneError: <scene>: physics.friction: must be >= 0.0, got -1
    """
    check_top_level(raw, label=label)
    parts: dict[str, Any] = {}
    for name in PARTS:
        parts[name] = parse_part(name, raw, label=label, base=base, window=parts.get("window"))
    scene = Scene(**parts, source=None)
    return replace(scene, params=scene_tree(scene))


def check_top_level(raw: Mapping[str, Any], *, label: str) -> None:
    """:class:`SceneError` if ``raw`` has a top-level key that is no part of a scene."""
    unknown = sorted(set(raw) - _TOP_LEVEL)
    if unknown:
        raise _Reader(label, None).fail(
            unknown[0], f"unknown key (known: {', '.join(sorted(_TOP_LEVEL))})"
        )


def parse_part(
    name: str,
    raw: Mapping[str, Any],
    *,
    label: str = "<scene>",
    base: Path | None = None,
    window: Window | None = None,
) -> Any:
    """Part ``name`` of :data:`PARTS` of the raw scene tree ``raw``, validated as
    :func:`parse_scene` does it (``regions`` needs the scene's ``window``). It reads
    only the top-level keys of ``raw`` that :data:`PARTS` lists for it, so a sweep can
    read each part once for all the runs that agree on those keys."""
    r = _Reader(label, base)
    if name == "seed":
        return r.value(raw.get("seed", 0), _Key("int", (_at_least(0),)), "seed")
    if name == "flips":
        flips = r.value(raw.get("flips", 1), _Key("int", (_at_least(1),)), "flips")
        return None if flips == 1 else flips
    if name == "window":
        w: Window = r.section(Window, _WINDOW, raw.get("window"), "window")
        if w.init_height >= w.height:
            raise r.fail("window.init_height", f"must be < window.height ({w.height})")
        return w
    if name == "grains":
        grains: GrainClasses = r.section(GrainClasses, _GRAINS, raw.get("grains"), "grains")
        if abs(sum(grains.fraction) - 1.0) > 1e-6:
            raise r.fail("grains.fraction", f"must sum to 1, got {sum(grains.fraction):g}")
        return grains
    if name == "regions":
        if window is None:
            raise ValueError("the regions of a scene need its window")
        return _read_regions(r, raw, window)
    if name == "physics":
        physics: Physics = r.section(Physics, _PHYSICS, raw.get("physics"), "physics")
        if physics.settling == "uniform":  # the default: the same scene, the same run id
            physics = replace(physics, settling=None)
        for key, default in (("substeps", 1), ("overlap_fix", OVERLAP_FIX), ("slop", SLOP)):
            if getattr(physics, key) == default:  # likewise
                physics = replace(physics, **{key: None})  # type: ignore[arg-type]
            if getattr(physics, key) is not None and not MODELS[physics.model].engine:
                raise r.fail(
                    f"physics.{key}",
                    f"only for the body models (full, bcre, three_layer): {physics.model} has "
                    "no solver",
                )
        for key in ("fluid_density", "fluid_viscosity"):
            if getattr(physics, key) is not None and physics.settling != "water":
                raise r.fail(f"physics.{key}", 'only with physics.settling = "water"')
        model = MODELS[physics.model]
        checks = [model.check, ENGINES[physics.engine].check if model.engine else None]
        for check in checks:
            problem = check(physics) if check is not None else None
            if problem is not None:
                raise r.fail(*problem)
        return physics
    if name == "rendering":
        rendering: Rendering = r.section(Rendering, _RENDERING, raw.get("rendering"), "rendering")
        for key, path in (
            ("rendering.background_image", rendering.background_image),
            ("rendering.figure_mask", rendering.figure_mask),
        ):
            _check_image(r, key, path)
        return rendering
    if name == "colours":
        return r.colours(raw.get("colours"))
    raise ValueError(f"not a part of a scene: {name!r} (parts: {', '.join(PARTS)})")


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


def _read_regions(r: _Reader, raw: Mapping[str, Any], window: Window) -> tuple[Region, ...]:
    init_base = r.table(raw.get("initialization"), "initialization")
    seg_base = r.table(raw.get("segmentation"), "segmentation")
    listed = raw.get("regions", [{}])
    if not isinstance(listed, list) or not listed:
        raise r.fail("regions", "must be a non-empty array of tables ([[regions]])")
    regions = []
    for i, region_raw in enumerate(listed):
        key = f"regions.{i}"
        t = r.table(region_raw, key)
        unknown = sorted(set(t) - {"x", "y", "initialization", "segmentation"})
        if unknown:
            raise r.fail(
                f"{key}.{unknown[0]}", "unknown key (known: x, y, initialization, segmentation)"
            )
        x = r.value(t.get("x", [0, window.width]), _Key("range", (_ordered,)), f"{key}.x")
        y = r.value(t.get("y", [0, window.init_height]), _Key("range", (_ordered,)), f"{key}.y")
        x0, x1, y0, y1 = (int(v) for v in (*x, *y))
        if (x0, x1, y0, y1) != (*x, *y) or not (0 <= x0 < x1 <= window.width):
            raise r.fail(
                f"{key}.x", f"must be whole pixels within 0..{window.width}, got {_show(x)}"
            )
        if not (0 <= y0 < y1 <= window.init_height):
            raise r.fail(
                f"{key}.y", f"must be whole pixels within 0..{window.init_height}, got {_show(y)}"
            )
        init_raw = _merged(init_base, r.table(t.get("initialization"), f"{key}.initialization"))
        seg_raw = _merged(seg_base, r.table(t.get("segmentation"), f"{key}.segmentation"))
        init: Initialization = r.section(
            Initialization, _INITIALIZATION, init_raw, f"{key}.initialization"
        )
        if init.method == "halftone":
            if init.image is None:
                raise r.fail(f"{key}.initialization.image", "required when method = 'halftone'")
            _check_image(r, f"{key}.initialization.image", init.image)
        rows = _read_rows(r, seg_raw.pop("rows", None), f"{key}.segmentation.rows")
        seg: Segmentation = r.section(
            Segmentation, _SEGMENTATION, seg_raw, f"{key}.segmentation", rows=rows
        )
        if seg.method == "sketch":
            if seg.sketch is None:
                raise r.fail(f"{key}.segmentation.sketch", "required when method = 'sketch'")
            _check_sketch(r, f"{key}.segmentation.sketch", seg.sketch)
        regions.append(Region(x0, x1, y0, y1, init, seg))
    for i, a in enumerate(regions):
        for j, b in enumerate(regions[:i]):
            if a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1:
                raise r.fail(f"regions.{i}", f"overlaps regions.{j}")
    return tuple(regions)


def _read_rows(r: _Reader, raw: Any, key: str) -> tuple[PatternRow, ...]:
    if raw is None:
        return Segmentation().rows
    if not isinstance(raw, list) or not raw:
        raise r.fail(key, "must be a non-empty array of tables ([[segmentation.rows]])")
    return tuple(r.section(PatternRow, _PATTERN_ROW, t, f"{key}.{i}") for i, t in enumerate(raw))


def _check_image(r: _Reader, key: str, path: Path | None) -> None:
    if path is None:
        return
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:
            im.load()
    except (OSError, UnidentifiedImageError, ValueError) as exc:
        raise r.fail(key, f"cannot read image {path}: {exc}") from None


def _check_sketch(r: _Reader, key: str, path: Path) -> None:
    from sandpic.sketch_file import load_sketch

    try:
        load_sketch(path)
    except (OSError, ValueError) as exc:
        raise r.fail(key, f"bad sketch {path}: {exc}") from None


def scene_tree(scene: Scene, *, path: Callable[[Path], Any] = str) -> dict[str, Any]:
    """The resolved scene as plain TOML-able values (the canonical form); each file
    path becomes ``path(p)`` (run ids hash file contents there, not names). A part that
    is None (``flips`` of one flip) is left out, as its key may be."""
    return {
        name: part_tree(getattr(scene, name), path=path)
        for name in _TREE_ORDER
        if getattr(scene, name) is not None
    }


#: The parts in the order of :class:`Scene`'s fields.
_TREE_ORDER = tuple(f.name for f in fields(Scene) if f.name in PARTS)


def part_tree(value: Any, *, path: Callable[[Path], Any] = str) -> Any:
    """One part of a resolved scene (:data:`PARTS`) as plain TOML-able values, as
    :func:`scene_tree` has it."""
    if isinstance(value, Path):
        return path(value)
    if isinstance(value, tuple):
        return [part_tree(x, path=path) for x in value]
    if hasattr(value, "__dataclass_fields__"):
        return {
            f.name: part_tree(getattr(value, f.name), path=path)
            for f in fields(value)
            if getattr(value, f.name) is not None
        }
    return value
