"""The whole chain, scene to picture: initialize -> segment -> order -> simulate -> render,
and with ``flips`` > 1 again from the pile turned over (:mod:`sandpic.flip`): turn over ->
segment -> order -> simulate -> render, once per further flip.

Each stage is a pure function of the previous stage's output, the scene and one
``numpy.random.Generator`` (``rng``) seeded from ``scene.seed`` and threaded through
the stages in this fixed order, so the same scene gives the same picture, bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from sandpic.flip import turn_over
from sandpic.frames import Film
from sandpic.grains import Cells, Deposit, GrainField, Schedule
from sandpic.initialize import initialize
from sandpic.order import schedule
from sandpic.physics import simulate
from sandpic.render import render
from sandpic.scene import Scene
from sandpic.segment import segment, segment_pile

__all__ = ["Flip", "Prepared", "Progress", "Result", "prepare", "run_scene"]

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
class Flip:
    """One pour of a run: the grains it started from (the initialization region, or the
    last pile turned over), their cells and order, where they came to rest, the picture."""

    grains: GrainField
    cells: Cells
    schedule: Schedule
    deposit: Deposit
    picture: NDArray[np.uint8]


@dataclass(frozen=True, eq=False)
class Result:
    """Everything one scene produced: every flip (``scene.flip_count`` of them, in
    order), stage by stage; ``grains`` to ``picture`` are the last flip's."""

    scene: Scene
    flips: tuple[Flip, ...]

    @property
    def grains(self) -> GrainField:
        return self.flips[-1].grains

    @property
    def cells(self) -> Cells:
        return self.flips[-1].cells

    @property
    def schedule(self) -> Schedule:
        return self.flips[-1].schedule

    @property
    def deposit(self) -> Deposit:
        return self.flips[-1].deposit

    @property
    def picture(self) -> NDArray[np.uint8]:
        return self.flips[-1].picture


def run_scene(scene: Scene, *, progress: Progress | None = None) -> Result:
    """Run the pipeline on a validated scene, once per flip (:mod:`sandpic.flip`); see the
    module docstring."""
    p = prepare(scene)
    grains, cells, order = p.grains, p.cells, p.schedule
    flips: list[Flip] = []
    count = scene.flip_count
    for k in range(count):
        if k:
            grains = turn_over(scene, grains, flips[-1].deposit)
            cells = segment_pile(scene, grains, rng=p.rng)
            order = schedule(scene, grains, cells, rng=p.rng)
        told = progress if count == 1 or progress is None else _of_flip(progress, k + 1, count)
        film = Film(scene, grains, order.grain_order) if scene.rendering.frame_cycles else None
        deposit = simulate(scene, grains, cells, order, rng=p.rng, progress=told, record=film)
        if film is not None:
            deposit = replace(deposit, frames=film.frames())
        picture = render(scene, grains, deposit, rng=p.rng)
        flips.append(Flip(grains, cells, order, deposit, picture))
    return Result(scene, tuple(flips))


def _of_flip(progress: Progress, flip: int, count: int) -> Progress:
    """``progress`` with each stage named with its flip first (``flip 2/5 simulate: ...``),
    so that a progress printer takes each flip's stage as a stage of its own."""
    return lambda stage, done, total: progress(f"flip {flip}/{count} {stage}", done, total)
