"""Sweep files: a base scene and the axes to vary over it, read and checked.

A sweep is TOML::

    scene = "scenes/fig14-mountains.toml"   # the base scene, relative to this file
    description = "The paper's Fig. 9 friction study"

    [set]                                    # values every run shares
    "window.width" = 300

    [grid]                                   # cartesian product, one dimension per key
    "physics.friction" = [0.1, 0.4, 0.9]
    seed = [0, 1]

    [zip.size]                               # lock-step: one dimension "size"
    "window.width" = [200, 400]
    "window.height" = [140, 280]

Keys are the dotted scene keys of ``sandpic render --set`` (quoted, or as TOML's own
dotted keys). Every problem raises :class:`~sandpic.scene.SceneError` with one line naming
the sweep file, the place in it and what is wrong; the values themselves are checked when
the plan resolves every run's scene (:mod:`sandpic.sweep.plan`).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sandpic.scene import SceneError
from sandpic.scene_file import read_scene_file

__all__ = ["Axis", "Sweep", "label_of", "load_sweep"]

_TOP_LEVEL = {"scene", "description", "set", "grid", "zip"}


@dataclass(frozen=True)
class Axis:
    """One dimension of a sweep: ``keys`` move together through ``values`` (one tuple of
    values per point, one value per key). A grid axis has one key and is named by it;
    a zip axis is named by its group."""

    name: str
    keys: tuple[str, ...]
    values: tuple[tuple[Any, ...], ...]
    zipped: bool

    def __len__(self) -> int:
        return len(self.values)

    def where(self, i: int) -> str:
        """Place of point ``i`` in the sweep file, for messages."""
        return f"{'zip' if self.zipped else 'grid'}.{self.name}[{i}]"


@dataclass(frozen=True)
class Sweep:
    """A checked sweep file: base scene, shared values and axes (in file order)."""

    path: Path
    scene: Path
    description: str
    fixed: dict[str, Any]
    axes: tuple[Axis, ...]

    @property
    def name(self) -> str:
        return self.path.stem


def label_of(value: Any) -> str:
    """Canonical text of an axis value: equal values, equal text (duplicates, labels)."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"))


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file (its structure; the plan checks the values)."""
    path = Path(path)
    label = str(path)
    try:
        raw = read_scene_file(path)
    except SceneError as exc:
        raise SceneError(str(exc).replace(f"{label}: ", f"{label}: sweep file ", 1)) from None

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
    _check_disjoint(fixed, axes, fail)
    return Sweep(path, scene, description, fixed, tuple(axes))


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
                raise fail(f"{where}.{key}" if axis.zipped else where, f"also in {owner[key]}")
            owner[key] = where
