"""Sweep files: a base scene and the axes to vary over it, read and checked.

A sweep is TOML::

    scene = "scenes/fig14-mountains.toml"   # the base scene, relative to this file
    description = "The paper's Fig. 9 friction study"
    keep = "grains"                          # what each run file keeps (:data:`KEEP`)

    [set]                                    # values every run shares
    "window.width" = 300

    [grid]                                   # cartesian product, one dimension per key
    "physics.friction" = [0.1, 0.4, 0.9]
    seed = [0, 1]

    [zip.size]                               # lock-step: one dimension "size"
    "window.width" = [200, 400]
    "window.height" = [140, 280]

    [sample]                                 # drawn points: one dimension "sample"
    method = "latin"                         # Latin hypercube, or "random" (uniform)
    count = 100
    seed = 0
    [sample.ranges]                          # low and high of each key
    "physics.restitution" = [0.0, 0.5]

Keys are the dotted scene keys of ``sandpic render --set`` (quoted, or as TOML's own
dotted keys). Every problem raises :class:`~sandpic.scene.SceneError` with one line naming
the sweep file, the place in it and what is wrong; the values themselves are checked when
the plan resolves every run's scene (:mod:`sandpic.sweep.plan`).

A ``[sample]`` axis is a zip axis whose points are drawn, not listed: ``count`` points
from one ``numpy.random.Generator`` seeded by ``seed``, each key's value in
``[low, high)`` (a whole number in ``low..high`` when both ends are whole numbers).
``random`` draws every value uniformly, point by point, so a larger ``count`` keeps the
first points (and their runs); ``latin`` is a Latin hypercube: each key's range is cut
into ``count`` equal strata and every stratum holds one point, so the points depend on
``count``. The same seed and count give the same points, hence the same run ids: a
sampled sweep resumes like a grid.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sandpic.scene import PALETTES, SceneError
from sandpic.scene_file import read_scene_file

__all__ = [
    "KEEP",
    "SAMPLING",
    "Axis",
    "Sweep",
    "label_of",
    "load_sweep",
    "palette_hex",
    "palette_name",
    "rgb_colours",
    "sample_points",
    "sweep_of",
    "value_text",
]

_TOP_LEVEL = {"scene", "description", "set", "grid", "zip", "sample", "keep"}
#: What a run file may keep (``keep``), each holding more than the one before: the picture
#: and metrics; also the pile surface; also every grain's state (the default).
KEEP = ("image", "surface", "grains")
#: Sampling methods of ``[sample]``.
SAMPLING = ("random", "latin")
_SAMPLE = {"method", "count", "seed", "ranges"}


@dataclass(frozen=True)
class Axis:
    """One dimension of a sweep: ``keys`` move together through ``values`` (one tuple of
    values per point, one value per key). A grid axis has one key and is named by it;
    a zip axis is named by its group."""

    name: str
    keys: tuple[str, ...]
    values: tuple[tuple[Any, ...], ...]
    zipped: bool
    sampled: bool = False  # a [sample] axis (zipped too)

    def __len__(self) -> int:
        return len(self.values)

    def where(self, i: int) -> str:
        """Place of point ``i`` in the sweep file, for messages."""
        if self.sampled:
            return f"sample[{i}]"
        return f"{'zip' if self.zipped else 'grid'}.{self.name}[{i}]"

    def key_place(self, key: str) -> str:
        """Place of one of the axis's keys in the sweep file, for messages."""
        if self.sampled:
            return f"sample.ranges.{key}"
        return f"zip.{self.name}.{key}" if self.zipped else f"grid.{key}"


@dataclass(frozen=True)
class Sweep:
    """A checked sweep file: base scene, shared values and axes (in file order)."""

    path: Path
    scene: Path
    description: str
    fixed: dict[str, Any]
    axes: tuple[Axis, ...]
    keep: str = "grains"
    ranges: dict[str, tuple[Any, Any]] | None = None  # of the [sample] axis, by key

    @property
    def name(self) -> str:
        return self.path.stem


def label_of(value: Any) -> str:
    """Canonical text of an axis value: equal values, equal text (duplicates, labels)."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"))


def rgb_colours(value: Any) -> list[tuple[int, int, int]] | None:
    """``value`` as colours if it is a non-empty list of ``[r, g, b]`` lists of integers
    0-255 (a palette as a scene file writes it), else None.

    >>> rgb_colours([[28, 40, 80], [255, 255, 255]])
    [(28, 40, 80), (255, 255, 255)]
    >>> rgb_colours([0.45, 0.65]) is None
    True
    """
    if not (isinstance(value, list | tuple) and value):
        return None
    colours = []
    for c in value:
        if not (
            isinstance(c, list | tuple)
            and len(c) == 3
            and all(isinstance(x, int) and not isinstance(x, bool) and 0 <= x <= 255 for x in c)
        ):
            return None
        colours.append((c[0], c[1], c[2]))
    return colours


def palette_hex(colours: Sequence[Sequence[int]]) -> list[str]:
    """Colours as ``#rrggbb``.

    >>> palette_hex([[28, 40, 80], [255, 255, 255]])
    ['#1c2850', '#ffffff']
    """
    return ["#{:02x}{:02x}{:02x}".format(*(int(v) for v in c[:3])) for c in colours]


def palette_name(value: Any) -> str | None:
    """The short name of a palette given as four RGB lists: its name if it is one of
    :data:`~sandpic.scene.PALETTES`, else its colours in hex; None if ``value`` is not
    such a palette.

    >>> palette_name([[10, 10, 10], [63, 63, 63], [198, 53, 59], [240, 182, 40]])
    'sunset'
    >>> palette_name([[255, 0, 0], [0, 128, 0], [0, 0, 255], [250, 250, 250]])
    '#ff0000/#008000/#0000ff/#fafafa'
    >>> palette_name("sunset") is None
    True
    """
    colours = rgb_colours(value)
    if colours is None or len(colours) != 4:
        return None
    for name, palette in PALETTES.items():
        if tuple(colours) == palette:
            return name
    return "/".join(palette_hex(colours))


def value_text(value: Any) -> str:
    """An axis value as people read it in a table or a label: a string as it is, a
    palette of RGB lists by :func:`palette_name`, anything else as compact JSON.

    >>> value_text("desert"), value_text(0.4), value_text([0.45, 0.65])
    ('desert', '0.4', '[0.45,0.65]')
    """
    if isinstance(value, str):
        return value
    return palette_name(value) or label_of(value)


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file (its structure; the plan checks the values)."""
    path = Path(path)
    label = str(path)
    try:
        raw = read_scene_file(path)
    except SceneError as exc:
        raise SceneError(str(exc).replace(f"{label}: ", f"{label}: sweep file ", 1)) from None
    return sweep_of(raw, path)


def sweep_of(raw: dict[str, Any], path: Path, extra: dict[str, Any] | None = None) -> Sweep:
    """Check a sweep given as the tables of a sweep file (:func:`load_sweep` reads them),
    ``path`` naming it in messages and its ``scene`` relative to ``path``'s folder;
    ``extra`` adds values to its ``set`` (by dotted key, over those of the same key)."""
    label = str(path)

    def fail(where: str, problem: str) -> SceneError:
        return SceneError(f"{label}: {where}: {problem}")

    unknown = sorted(set(raw) - _TOP_LEVEL)
    if unknown:
        raise fail(unknown[0], f"unknown key (known: {', '.join(sorted(_TOP_LEVEL))})")
    if "scene" not in raw:
        raise fail("scene", "missing: the base scene file this sweep varies")
    if not isinstance(raw["scene"], str):
        raise fail("scene", f"must be a file path string, got {raw['scene']!r}")
    scene = (path.parent / raw["scene"]).resolve()
    if not scene.is_file():
        raise fail("scene", f"file not found: {scene}")
    description = raw.get("description", "")
    if not isinstance(description, str):
        raise fail("description", f"must be a string, got {description!r}")
    fixed = _flatten(_table(raw.get("set", {}), "set", fail), "set", fail, leaf=_any)
    fixed.update(_flatten(dict(extra or {}), "set", fail, leaf=_any))
    axes: list[Axis] = []
    grid = _flatten(_table(raw.get("grid", {}), "grid", fail), "grid", fail, leaf=_values)
    for key, values in grid.items():
        axes.append(Axis(key, (key,), tuple((v,) for v in values), zipped=False))
    for name, group in _table(raw.get("zip", {}), "zip", fail).items():
        where = f"zip.{name}"
        columns = _flatten(_table(group, where, fail), where, fail, leaf=_column)
        if not columns:
            raise fail(where, "empty: give at least one key and its values")
        lengths = {k: len(v) for k, v in columns.items()}
        if len(set(lengths.values())) > 1:
            shown = ", ".join(f"{k} has {n}" for k, n in lengths.items())
            raise fail(where, f"keys must have as many values each: {shown}")
        points = tuple(zip(*columns.values(), strict=True))
        for i, point in enumerate(points):
            if label_of(point) in {label_of(p) for p in points[:i]}:
                raise fail(f"{where}[{i}]", f"duplicate point {label_of(list(point))}")
        axes.append(Axis(name, tuple(columns), points, zipped=True))
    ranges = None
    if "sample" in raw:
        axis, ranges = _sample(_table(raw["sample"], "sample", fail), fail)
        axes.append(axis)
    keep = raw.get("keep", "grains")
    if keep not in KEEP:
        raise fail("keep", f"must be one of {', '.join(map(repr, KEEP))}, got {keep!r}")
    _check_disjoint(fixed, axes, fail)
    return Sweep(path, scene, description, fixed, tuple(axes), keep, ranges)


def _sample(table: dict[str, Any], fail: Any) -> tuple[Axis, dict[str, tuple[Any, Any]]]:
    """The ``[sample]`` axis: its points drawn (module docstring), and its ranges."""
    unknown = sorted(set(table) - _SAMPLE)
    if unknown:
        raise fail(f"sample.{unknown[0]}", f"unknown key (known: {', '.join(sorted(_SAMPLE))})")
    method = table.get("method", "random")
    if method not in SAMPLING:
        raise fail(
            "sample.method", f"must be one of {', '.join(map(repr, SAMPLING))}, got {method!r}"
        )
    for name in ("count", "seed"):
        if name not in table:
            raise fail(f"sample.{name}", "missing")
        v = table[name]
        if type(v) is not int or v < (1 if name == "count" else 0):
            low = 1 if name == "count" else 0
            raise fail(f"sample.{name}", f"must be a whole number >= {low}, got {v!r}")
    ranges = _flatten(
        _table(table.get("ranges", {}), "sample.ranges", fail), "sample.ranges", fail, leaf=_range
    )
    if not ranges:
        raise fail("sample.ranges", "empty: give at least one key and its [low, high]")
    points = sample_points(method, table["count"], table["seed"], list(ranges.values()))
    seen: set[str] = set()
    for i, point in enumerate(points):
        text = label_of(list(point))
        if text in seen:
            raise fail(
                f"sample[{i}]", f"duplicate point {text}: widen a whole-number range or draw fewer"
            )
        seen.add(text)
    return Axis("sample", tuple(ranges), points, zipped=True, sampled=True), ranges


def _range(v: Any, where: str, fail: Any) -> tuple[Any, Any]:
    """A sampled key's ``[low, high]``: two finite numbers, low < high."""
    if (
        not isinstance(v, list)
        or len(v) != 2
        or not all(isinstance(x, int | float) and not isinstance(x, bool) for x in v)
    ):
        raise fail(where, f"must be [low, high], two numbers, got {v!r}")
    _finite(v, where, fail)
    if not v[0] < v[1]:
        raise fail(where, f"low must be < high, got {v!r}")
    return v[0], v[1]


def sample_points(
    method: str, count: int, seed: int, ranges: list[tuple[Any, Any]]
) -> tuple[tuple[Any, ...], ...]:
    """``count`` points in ``ranges`` (one ``(low, high)`` per key), drawn by ``method``
    (module docstring) from one generator seeded by ``seed``."""
    import numpy as np

    rng = np.random.default_rng(seed)
    if method == "random":
        unit = rng.random((count, len(ranges)))  # row by row: a larger count extends it
    else:
        unit = np.empty((count, len(ranges)))
        for k in range(len(ranges)):
            unit[:, k] = (rng.permutation(count) + rng.random(count)) / count
    columns: list[list[Any]] = []
    for k, (low, high) in enumerate(ranges):
        column: list[Any]
        if type(low) is int and type(high) is int:
            column = [min(high, low + int(u * (high - low + 1))) for u in unit[:, k]]
        else:
            column = [float(low + u * (high - low)) for u in unit[:, k]]
        columns.append(column)
    return tuple(zip(*columns, strict=True)) if columns else ()


def _table(v: Any, where: str, fail: Any) -> dict[str, Any]:
    if not isinstance(v, dict):
        raise fail(where, f"must be a table, got {v!r}")
    return v


def _any(v: Any, where: str, fail: Any) -> Any:
    _finite(v, where, fail)
    return v


def _column(v: Any, where: str, fail: Any) -> list[Any]:
    """One key of a zip axis: a non-empty list of values (its points must be distinct,
    not each key's values)."""
    if not isinstance(v, list):
        raise fail(where, f"must be a list of values, got {v!r}")
    if not v:
        raise fail(where, "empty: give at least one value")
    for i, x in enumerate(v):
        _finite(x, f"{where}[{i}]", fail)
    return v


def _values(v: Any, where: str, fail: Any) -> list[Any]:
    """A grid axis: a non-empty list of distinct values."""
    _column(v, where, fail)
    seen: set[str] = set()
    for i, x in enumerate(v):
        text = label_of(x)
        if text in seen:
            raise fail(f"{where}[{i}]", f"duplicate value {text}")
        seen.add(text)
    return v


def _finite(v: Any, where: str, fail: Any) -> None:
    if isinstance(v, float) and not math.isfinite(v):
        raise fail(where, f"must be a finite number, got {v}")
    if isinstance(v, list):
        for i, x in enumerate(v):
            _finite(x, f"{where}[{i}]", fail)
    if isinstance(v, dict):
        for k, x in v.items():
            _finite(x, f"{where}.{k}", fail)


def _flatten(table: dict[str, Any], where: str, fail: Any, *, leaf: Any) -> dict[str, Any]:
    """Nested tables to dotted keys (``physics.friction = ...`` and ``"physics.friction"``
    alike); every other value is a leaf, checked by ``leaf``."""
    out: dict[str, Any] = {}

    def walk(node: dict[str, Any], prefix: str) -> None:
        for k, v in node.items():
            key = f"{prefix}.{k}" if prefix else k
            if isinstance(v, dict):
                walk(v, key)
            elif key in out:
                raise fail(f"{where}.{key}", "given twice")
            else:
                out[key] = leaf(v, f"{where}.{key}", fail)

    walk(table, "")
    return out


def _check_disjoint(fixed: dict[str, Any], axes: list[Axis], fail: Any) -> None:
    """A key is set once: in ``set`` or on one axis; axis names are distinct."""
    owner: dict[str, str] = {k: "set" for k in fixed}
    names: set[str] = set()
    for axis in axes:
        where = axis.where(0).rsplit("[", 1)[0]
        if axis.name in names:
            raise fail(where, f"duplicate axis name {axis.name!r}")
        names.add(axis.name)
        for key in axis.keys:
            if key in owner:
                raise fail(axis.key_place(key), f"also in {owner[key]}")
            owner[key] = where
