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

from sandpic.physics import MODELS
from sandpic.scene import Scene, SceneError, scene_tree
from sandpic.scene_file import read_scene_file, resolve_scene
from sandpic.sweep.spec import Axis, Sweep

__all__ = [
    "ID_LENGTH",
    "Plan",
    "Run",
    "estimate_seconds",
    "file_digest",
    "plan_sweep",
    "run_id",
]

#: Hex digits of a run id.
ID_LENGTH = 16

#: Initialization, segmentation, order and rendering, per grain (README: 350,000 in ~1.5 s).
SECONDS_PER_GRAIN_OTHER = 4e-6
#: Start-up of a run in a worker (imports are warm; reading inputs, writing the result).
SECONDS_PER_RUN = 0.3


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
        """Estimated seconds on one core (:func:`estimate_seconds`)."""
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


def estimate_seconds(scene: Scene) -> float:
    """Seconds one run of ``scene`` should take on one core: its model's deposit cost
    (``Model.cost`` on its engine, fitted to the benchmark) and the other stages' rates."""
    grains = scene.window.width * scene.window.init_height
    a, b = MODELS[scene.physics.model].cost_on(scene.physics.engine)
    deposit = a * (grains / 1e5) * (scene.window.width / 1000) ** b
    return SECONDS_PER_RUN + deposit + grains * SECONDS_PER_GRAIN_OTHER


def plan_sweep(sweep: Sweep) -> Plan:
    """Expand and resolve every run; a bad value raises :class:`SceneError` naming the
    place in the sweep file it came from."""
    raw = read_scene_file(sweep.scene)
    resolve_scene(sweep.scene, sweep.fixed, label=f"{sweep.path}: set", raw=raw)
    for axis in sweep.axes:  # each value alone, so that an error names its place
        for i, point in enumerate(axis.values):
            values = {**sweep.fixed, **dict(zip(axis.keys, point, strict=True))}
            resolve_scene(sweep.scene, values, label=f"{sweep.path}: {axis.where(i)}", raw=raw)
    runs = []
    for index in itertools.product(*(range(len(a)) for a in sweep.axes)):
        values = dict(sweep.fixed)
        for axis, i in zip(sweep.axes, index, strict=True):
            values.update(zip(axis.keys, axis.values[i], strict=True))
        place = ", ".join(_where(a, i) for a, i in zip(sweep.axes, index, strict=True))
        scene = resolve_scene(sweep.scene, values, label=f"{sweep.path}: run {place}", raw=raw)
        runs.append(Run(run_id(scene), index, values, scene))
    return Plan(sweep, tuple(runs))


def _where(axis: Axis, i: int) -> str:
    """``key=value`` of point ``i`` of ``axis``, for messages."""
    return ", ".join(f"{k}={json.dumps(v)}" for k, v in zip(axis.keys, axis.values[i], strict=True))


def run_id(scene: Scene) -> str:
    """The id of a run of ``scene`` (module docstring)."""
    tree = scene_tree(scene, path=lambda p: {"sha256": file_digest(p)})
    text = json.dumps(tree, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:ID_LENGTH]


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
