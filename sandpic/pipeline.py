"""The whole chain, scene to picture: initialize -> segment -> order -> simulate -> render.

Each stage is a pure function of the previous stage's output, the scene and one
``numpy.random.Generator`` (``rng``) seeded from ``scene.seed`` and threaded through
the stages in this fixed order, so the same scene gives the same picture, bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from sandpic.frames import Film
from sandpic.grains import Cells, Deposit, GrainField, Schedule
from sandpic.initialize import initialize
from sandpic.order import schedule
from sandpic.physics import simulate
from sandpic.render import render
from sandpic.scene import Scene
from sandpic.segment import segment

__all__ = ["Prepared", "Progress", "Result", "prepare", "run_scene"]

#: Progress callback: ``progress(stage, done, total)``.
Progress = Callable[[str, int, int], None]


@dataclass(frozen=True, eq=False)
class Prepared:
    """The stages before the simulation, and the generator they leave for the rest."""

    grains: GrainField
    cells: Cells
    schedule: Schedule
    rng: np.random.Generator


def prepare(scene: Scene) -> Prepared:
    """Initialize, segment and order a validated scene: the input of a deposit model
    (benchmarks and tests time or vary the simulation alone from here)."""
    rng = np.random.default_rng(scene.seed)
    grains = initialize(scene, rng=rng)
    cells = segment(scene, grains, rng=rng)
    return Prepared(grains, cells, schedule(scene, grains, cells, rng=rng), rng)


@dataclass(frozen=True, eq=False)
class Result:
    """Everything one scene produced, stage by stage."""

    scene: Scene
    grains: GrainField
    cells: Cells
    schedule: Schedule
    deposit: Deposit
    picture: NDArray[np.uint8]


def run_scene(scene: Scene, *, progress: Progress | None = None) -> Result:
    """Run the pipeline on a validated scene; see the module docstring."""
    p = prepare(scene)
    film = Film(scene, p.grains, p.schedule.grain_order) if scene.rendering.frame_cycles else None
    deposit = simulate(
        scene, p.grains, p.cells, p.schedule, rng=p.rng, progress=progress, record=film
    )
    if film is not None:
        deposit = replace(deposit, frames=film.frames())
    picture = render(scene, p.grains, deposit, rng=p.rng)
    return Result(scene, p.grains, p.cells, p.schedule, deposit, picture)
