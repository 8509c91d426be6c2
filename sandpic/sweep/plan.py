"""Planning: a sweep expanded into runs, each resolved, checked, identified and costed.

A run's id is the SHA-256 of its canonical, fully resolved scene (every default filled
in, the seed included, each input image and sketch replaced by the SHA-256 of its
contents), as sorted compact JSON; its first :data:`ID_LENGTH` hex digits. So the same
run has the same id whatever the sweep file's key order, whichever sweep it is part of,
and whether its value came from an axis, ``set`` or the base scene; a run whose inputs
changed (an edited sketch, a new default) is a different run.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

from sandpic.scene import PARTS, Scene, SceneError, parse_part, part_tree, scene_tree
from sandpic.scene_file import read_scene_file, resolve_scene, with_values
from sandpic.sweep.cost import estimate_seconds
from sandpic.sweep.spec import Axis, Sweep

__all__ = [
    "ID_LENGTH",
    "Plan",
    "Run",
    "file_digest",
    "plan_sweep",
    "run_id",
]

#: Hex digits of a run id.
ID_LENGTH = 16


@dataclass(frozen=True)
class Run:
    """One point of a sweep: its id, its index along each axis and its values by key."""

    id: str
    index: tuple[int, ...]
    values: dict[str, Any]
    scene: Scene

    @property
    def grains(self) -> int:
        """Grains the run simulates: one per pixel of the initialization region."""
        return self.scene.window.width * self.scene.window.init_height

    @property
    def estimate(self) -> float:
        """Estimated seconds on one core (:func:`sandpic.sweep.cost.estimate_seconds`)."""
        return estimate_seconds(self.scene)


@dataclass(frozen=True)
class Plan:
    """Every run of a sweep, in the order of its grid (the last axis varies fastest)."""

    sweep: Sweep
    runs: tuple[Run, ...]

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(a) for a in self.sweep.axes)

    @property
    def estimate(self) -> float:
        return sum(r.estimate for r in self.runs)


def plan_sweep(sweep: Sweep) -> Plan:
    """Expand and resolve every run; a bad value raises :class:`SceneError` naming the
    place in the sweep file it came from.

    The base scene with ``set`` and each axis value alone are checked first (so that an
    error names its place in the file); then each run is resolved part by part
    (:data:`sandpic.scene.PARTS`): a part is read, checked and hashed once for all the
    runs that agree on the axes it reads, so a run whose axes touch only the physics
    reads only its physics (:class:`_Parts`).
    """
    raw = read_scene_file(sweep.scene)
    resolve_scene(sweep.scene, sweep.fixed, label=f"{sweep.path}: set", raw=raw)
    for axis in sweep.axes:  # each value alone, so that an error names its place
        if axis.sampled and sweep.ranges is not None:  # drawn points: the ends of the ranges
            for key, ends in sweep.ranges.items():
                for end, value in enumerate(ends):
                    label = f"{sweep.path}: {axis.key_place(key)}[{end}]"
                    resolve_scene(sweep.scene, {**sweep.fixed, key: value}, label=label, raw=raw)
            continue
        for i, point in enumerate(axis.values):
            values = {**sweep.fixed, **dict(zip(axis.keys, point, strict=True))}
            resolve_scene(sweep.scene, values, label=f"{sweep.path}: {axis.where(i)}", raw=raw)
    parts = _Parts(sweep, raw)
    runs = []
    for index in itertools.product(*(range(len(a)) for a in sweep.axes)):
        values = dict(sweep.fixed)
        for axis, i in zip(sweep.axes, index, strict=True):
            values.update(zip(axis.keys, axis.values[i], strict=True))
        runs.append(parts.run(index, values))
    return Plan(sweep, tuple(runs))


class _Parts:
    """The runs of one sweep, resolved part by part with each part cached.

    A part of a run's scene depends only on the top-level keys of the raw scene that
    :data:`~sandpic.scene.PARTS` lists for it, so only on the axes with a key under one
    of them: it is cached by the run's index along those axes. For each part the cache
    holds the validated value, its tree (:func:`~sandpic.scene.part_tree`) and the
    canonical JSON of its tree with each input file replaced by its hash; a run's id is
    the hash of those texts joined as :func:`run_id` would write the whole tree (sorted
    compact JSON), so it is the id :func:`run_id` gives the run's scene resolved alone.
    """

    def __init__(self, sweep: Sweep, raw: dict[str, Any]) -> None:
        self.sweep, self.raw = sweep, raw
        tops = [{key.split(".", 1)[0] for key in axis.keys} for axis in sweep.axes]
        self.depends = {
            name: tuple(a for a, top in enumerate(tops) if top & set(reads))
            for name, reads in PARTS.items()
        }
        self.cache: dict[str, dict[tuple[int, ...], tuple[Any, Any, str]]] = {
            name: {} for name in PARTS
        }
        self.sorted_names = sorted(PARTS)

    def run(self, index: tuple[int, ...], values: dict[str, Any]) -> Run:
        """The run at ``index`` of the grid, whose values by key are ``values``."""
        found: dict[str, tuple[Any, Any, str]] = {}
        raw_run: dict[str, Any] | None = None
        label = ""
        for name, axes in self.depends.items():
            key = tuple(index[a] for a in axes)
            part = self.cache[name].get(key)
            if part is None:
                if raw_run is None:
                    label = f"{self.sweep.path}: run {self.where(index)}"
                    raw_run = with_values(self.raw, values, label=label)
                window = found["window"][0] if "window" in found else None
                value = parse_part(
                    name, raw_run, label=label, base=self.sweep.scene.parent, window=window
                )
                text = json.dumps(
                    part_tree(value, path=_hashed), sort_keys=True, separators=(",", ":")
                )
                part = (value, part_tree(value), text)
                self.cache[name][key] = part
            found[name] = part
        held = [n for n in self.sorted_names if found[n][0] is not None]  # as scene_tree
        text = "{" + ",".join(f'"{n}":{found[n][2]}' for n in held) + "}"
        scene = Scene(
            **{name: part[0] for name, part in found.items()},
            source=self.sweep.scene,
            params={name: found[name][1] for name in _TREE_ORDER if found[name][0] is not None},
        )
        return Run(_id_of(text), index, values, scene)

    def where(self, index: tuple[int, ...]) -> str:
        """``key=value, ...`` of the run at ``index``, for messages."""
        return ", ".join(_where(a, i) for a, i in zip(self.sweep.axes, index, strict=True))


#: The parts in the order :func:`~sandpic.scene.scene_tree` has them (every part set).
_TREE_ORDER = tuple(scene_tree(Scene(flips=2)))


def _where(axis: Axis, i: int) -> str:
    """``key=value`` of point ``i`` of ``axis``, for messages."""
    return ", ".join(f"{k}={json.dumps(v)}" for k, v in zip(axis.keys, axis.values[i], strict=True))


def run_id(scene: Scene) -> str:
    """The id of a run of ``scene`` (module docstring)."""
    tree = scene_tree(scene, path=_hashed)
    return _id_of(json.dumps(tree, sort_keys=True, separators=(",", ":")))


def _id_of(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()[:ID_LENGTH]


def _hashed(path: Path) -> dict[str, str]:
    return {"sha256": file_digest(path)}


def file_digest(path: Path) -> str:
    """SHA-256 of a file's contents (cached per modification time: a sweep hashes each
    input once, however many runs share it)."""
    return _digest(path, path.stat().st_mtime_ns)


@cache
def _digest(path: Path, mtime_ns: int) -> str:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError as exc:
        raise SceneError(f"{path}: cannot read: {exc}") from None
