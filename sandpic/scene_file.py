"""Scene files: reading one, setting its dotted keys, and validating the result.

A scene is a TOML file (see ``sweeps/scenes/*.toml``). :func:`load_scene` reads one,
applies ``--set dotted.key=value`` overrides, checks every value
(:func:`sandpic.scene.parse_scene`) and returns a frozen :class:`~sandpic.scene.Scene`.
Any problem raises :class:`~sandpic.scene.SceneError`, one line naming the file, the
dotted key and what is wrong. The dotted keys are those of ``--set`` and of sweep axes.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from sandpic.scene import Scene, SceneError, parse_scene

__all__ = [
    "apply_overrides",
    "load_scene",
    "parse_overrides",
    "read_scene_file",
    "resolve_scene",
    "with_values",
]


def apply_overrides(raw: dict[str, Any], overrides: Sequence[str], *, label: str) -> dict[str, Any]:
    """Apply ``dotted.key=value`` overrides (values in TOML syntax; bare words are strings).

    A list index is a number in the key: ``regions.1.segmentation.semi_major=[10, 20]``.

    Examples
    --------
    >>> apply_overrides({}, ["physics.friction=0.9", "physics.model=heightfield"], label="s")
    {'physics': {'friction': 0.9, 'model': 'heightfield'}}
    """
    return with_values(raw, parse_overrides(overrides, label=label), label=label)


def parse_overrides(overrides: Sequence[str], *, label: str) -> dict[str, Any]:
    """``dotted.key=value`` strings as values by key (TOML syntax; bare words are strings)."""
    values: dict[str, Any] = {}
    for item in overrides:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise SceneError(f"{label}: --set {item}: expected dotted.key=value")
        try:
            values[key] = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            values[key] = text.strip()
    return values


def with_values(raw: dict[str, Any], values: Mapping[str, Any], *, label: str) -> dict[str, Any]:
    """A copy of the raw scene tree with each dotted key of ``values`` set (the keys of
    ``--set`` and of sweep axes; a number in a key indexes a list).

    Examples
    --------
    >>> with_values({"seed": 1}, {"window.width": 300}, label="s")
    {'seed': 1, 'window': {'width': 300}}
    """
    out = _deep_copy(raw)
    for key, value in values.items():
        parts = key.split(".")
        node: Any = out
        for depth, part in enumerate(parts[:-1]):
            node = _child(node, part, label, ".".join(parts[: depth + 1]))
        last = parts[-1]
        if isinstance(node, list):
            node[_index(node, last, label, key)] = _deep_copy(value)
        else:
            node[last] = _deep_copy(value)
    return out


def _child(node: Any, part: str, label: str, key: str) -> Any:
    if isinstance(node, list):
        return node[_index(node, part, label, key)]
    if not isinstance(node, dict):
        raise SceneError(f"{label}: {key}: is not a table")
    if part == "regions" and part not in node:
        node[part] = [{}]
    return node.setdefault(part, {})


def _index(node: list[Any], part: str, label: str, key: str) -> int:
    if not part.isdigit() or int(part) >= len(node):
        raise SceneError(f"{label}: {key}: no element {part} (there are {len(node)})")
    return int(part)


def _deep_copy(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _deep_copy(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_deep_copy(x) for x in v]
    return v


def read_scene_file(path: str | Path) -> dict[str, Any]:
    """The raw tree of a scene file; :class:`SceneError` if it cannot be read as TOML."""
    label = str(path)
    try:
        return tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SceneError(f"{label}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(f"{label}: cannot read: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{label}: not valid TOML: {exc}") from None


def load_scene(path: str | Path, overrides: Sequence[str] = ()) -> Scene:
    """Read, override and validate a scene file.

    Raises :class:`SceneError` (one line: file, key, problem) on any bad input.
    """
    return resolve_scene(path, parse_overrides(overrides, label=str(path)))


def resolve_scene(
    path: str | Path,
    values: Mapping[str, Any],
    *,
    label: str | None = None,
    raw: dict[str, Any] | None = None,
) -> Scene:
    """A scene file with its dotted keys set to ``values`` (``--set``, a sweep's run),
    validated; ``raw`` is the file's tree when it was read already, ``label`` names the
    source in error messages (default: the file)."""
    path = Path(path)
    label = str(path) if label is None else label
    base = read_scene_file(path) if raw is None else raw
    scene = parse_scene(with_values(base, values, label=label), label=label, base=path.parent)
    return replace(scene, source=path)
