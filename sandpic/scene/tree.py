"""A resolved scene as plain TOML-able values: the canonical form that run ids hash."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import fields
from pathlib import Path
from typing import Any

from sandpic.scene.keys import PARTS
from sandpic.scene.schema import Scene

__all__ = ["part_tree", "scene_tree"]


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
