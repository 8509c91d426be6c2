"""The reader of a scene: a raw tree, as read from TOML, validated part by part into a
:class:`~sandpic.scene.schema.Scene` (:func:`parse_scene`). Any problem raises
:class:`~sandpic.scene.schema.SceneError`, whose message is one line naming the file, the
dotted key and what is wrong.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import fields, replace
from pathlib import Path
from typing import Any

from sandpic.registry import ENGINES, MODELS, OVERLAP_FIX, SLOP
from sandpic.scene.keys import PARTS, SECTIONS, TOP_LEVEL, Key, at_least, ordered, show
from sandpic.scene.schema import (
    PALETTES,
    RGB,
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
from sandpic.scene.tree import scene_tree

__all__ = ["check_top_level", "parse_part", "parse_scene"]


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

    def section(self, cls: type, spec: dict[str, Key], raw: Any, key: str, **extra: Any) -> Any:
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

    def value(self, v: Any, k: Key, key: str) -> Any:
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
    unknown = sorted(set(raw) - TOP_LEVEL)
    if unknown:
        raise _Reader(label, None).fail(
            unknown[0], f"unknown key (known: {', '.join(sorted(TOP_LEVEL))})"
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
        return r.value(raw.get("seed", 0), Key("int", (at_least(0),)), "seed")
    if name == "flips":
        flips = r.value(raw.get("flips", 1), Key("int", (at_least(1),)), "flips")
        return None if flips == 1 else flips
    if name == "window":
        w: Window = r.section(*SECTIONS["window"], raw.get("window"), "window")
        if w.init_height >= w.height:
            raise r.fail("window.init_height", f"must be < window.height ({w.height})")
        return w
    if name == "grains":
        grains: GrainClasses = r.section(*SECTIONS["grains"], raw.get("grains"), "grains")
        if abs(sum(grains.fraction) - 1.0) > 1e-6:
            raise r.fail("grains.fraction", f"must sum to 1, got {sum(grains.fraction):g}")
        return grains
    if name == "regions":
        if window is None:
            raise ValueError("the regions of a scene need its window")
        return _read_regions(r, raw, window)
    if name == "physics":
        physics: Physics = r.section(*SECTIONS["physics"], raw.get("physics"), "physics")
        if physics.settling == "uniform":  # the default: the same scene, the same run id
            physics = replace(physics, settling=None)
        if physics.sleep is False:  # likewise
            physics = replace(physics, sleep=None)
        if physics.bodies_in_flight is False:  # likewise
            physics = replace(physics, bodies_in_flight=None)
        for key, default in (("substeps", 1), ("overlap_fix", OVERLAP_FIX), ("slop", SLOP)):
            if getattr(physics, key) == default:  # likewise
                physics = replace(physics, **{key: None})  # type: ignore[arg-type]
            if getattr(physics, key) is not None and not MODELS[physics.model].engine:
                raise r.fail(
                    f"physics.{key}",
                    f"only for the body models (full, bcre, three_layer): {physics.model} has "
                    "no solver",
                )
        if physics.rolling_resistance is not None and not MODELS[physics.model].engine:
            raise r.fail(
                "physics.rolling_resistance",
                f"only for the body models (full, bcre, three_layer): {physics.model} has no "
                "solver",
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
        rendering: Rendering = r.section(*SECTIONS["rendering"], raw.get("rendering"), "rendering")
        for key, path in (
            ("rendering.background_image", rendering.background_image),
            ("rendering.figure_mask", rendering.figure_mask),
        ):
            _check_image(r, key, path)
        return rendering
    if name == "colours":
        return r.colours(raw.get("colours"))
    raise ValueError(f"not a part of a scene: {name!r} (parts: {', '.join(PARTS)})")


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
        x = r.value(t.get("x", [0, window.width]), Key("range", (ordered,)), f"{key}.x")
        y = r.value(t.get("y", [0, window.init_height]), Key("range", (ordered,)), f"{key}.y")
        x0, x1, y0, y1 = (int(v) for v in (*x, *y))
        if (x0, x1, y0, y1) != (*x, *y) or not (0 <= x0 < x1 <= window.width):
            raise r.fail(
                f"{key}.x", f"must be whole pixels within 0..{window.width}, got {show(x)}"
            )
        if not (0 <= y0 < y1 <= window.init_height):
            raise r.fail(
                f"{key}.y", f"must be whole pixels within 0..{window.init_height}, got {show(y)}"
            )
        init_raw = _merged(init_base, r.table(t.get("initialization"), f"{key}.initialization"))
        seg_raw = _merged(seg_base, r.table(t.get("segmentation"), f"{key}.segmentation"))
        init: Initialization = r.section(
            *SECTIONS["initialization"], init_raw, f"{key}.initialization"
        )
        if init.method == "halftone":
            if init.image is None:
                raise r.fail(f"{key}.initialization.image", "required when method = 'halftone'")
            _check_image(r, f"{key}.initialization.image", init.image)
        rows = _read_rows(r, seg_raw.pop("rows", None), f"{key}.segmentation.rows")
        seg: Segmentation = r.section(
            *SECTIONS["segmentation"], seg_raw, f"{key}.segmentation", rows=rows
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
    return tuple(
        r.section(*SECTIONS["segmentation.rows"], t, f"{key}.{i}") for i, t in enumerate(raw)
    )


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
