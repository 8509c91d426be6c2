"""Physics engines: what steps the grains in the solver for the body models.

The body models (``full``, ``bcre``, ``three_layer``) decide which grains are in the
solver, and when they enter and leave it; an engine steps them. ``physics.engine`` names
the engine of a scene, a key of :data:`ENGINES`. Every engine provides the
:class:`Engine` interface and keeps the units of :mod:`sandpic.physics.units`.

Adding an engine: a module of this package with a class that provides :class:`Engine`
(constructed as ``cls(scene, steps, radius, mass, fall=fall)``, :data:`Fall`), and one
:class:`~sandpic.registry.EngineSpec` in :data:`~sandpic.registry.ENGINES` (the table the
scene is checked against, on the floor under it). Its module is imported only when a run
uses it (:func:`make_engine`), so planning a sweep loads no engine.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import NDArray

from sandpic.registry import ENGINES, OVERLAP_FIX, SLOP, EngineSpec, min_iterations

if TYPE_CHECKING:
    from sandpic.physics.units import Stepping
    from sandpic.scene import Scene

__all__ = [
    "ENGINES",
    "OVERLAP_FIX",
    "SLOP",
    "Engine",
    "EngineSpec",
    "Fall",
    "State",
    "contact_numerics",
    "make_engine",
    "min_iterations",
]

#: Each grain's own terminal speed ``c`` and gravity ``G`` a step (indexed by grain), when
#: the classes sink at their own speeds (``physics.settling = "water"``,
#: :mod:`sandpic.physics.settling`); None: every grain ``steps.terminal`` and
#: ``steps.gravity``.
Fall = tuple[NDArray[np.float64], NDArray[np.float64]]
#: ``(grain, x, y, vx, vy)`` of every grain in the solver, sorted by grain index.
State = tuple[
    NDArray[np.int64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64],
    NDArray[np.float64],
]  # fmt: skip


class Engine(Protocol):
    """The grains in the solver, the window's walls and the settled pile under them.

    Coordinates are window px (x to the right, y down, the floor at ``y = window.height``);
    velocities are px per step; grains are named by their index in the
    :class:`~sandpic.grains.GrainField`. Before every step an engine holds each velocity
    component within the terminal speed ``c`` (vertically ``c - G``), moves the grains, then
    lets gravity and the contacts act (:mod:`sandpic.physics.units`; ``c`` and ``G`` each
    grain's own with a ``fall``): contacts may leave a
    component above ``c`` until the next step's hold.
    Grains are non-rotating discs of the radius and mass given at construction; contacts
    have the scene's ``physics.friction`` and ``physics.restitution``. Same inputs, same
    results, bit for bit.
    """

    #: Steps taken so far, and the sum over them of the grains in the solver.
    steps: int
    body_steps: int

    def __len__(self) -> int:
        """Grains in the solver."""
        ...

    def add(
        self,
        grains: NDArray[np.int64],
        x: NDArray[np.float64],
        y: NDArray[np.float64],
        vx: NDArray[np.float64],
        vy: NDArray[np.float64],
    ) -> None:
        """Put ``grains`` in the solver at ``(x, y)`` with velocity ``(vx, vy)``."""
        ...

    def remove(self, grains: NDArray[np.int64]) -> None:
        """Take ``grains`` out of the solver for good; the others keep their state."""
        ...

    def place(
        self, grains: NDArray[np.int64], x: NDArray[np.float64], y: NDArray[np.float64]
    ) -> None:
        """Move ``grains`` (in the solver) to ``(x, y)`` and stop them."""
        ...

    def sleep(self, grains: NDArray[np.int64], *, wake_speed: float) -> None:
        """Put ``grains`` to sleep until a grain touching them moves at ``wake_speed`` or
        faster (``physics.sleep``; an engine that cannot raises ``ValueError``)."""
        ...

    def woken(self) -> NDArray[np.int64]:
        """The grains woken since the last call."""
        ...

    def state(self, *, by_grain: bool = True) -> State:
        """``(grain, x, y, vx, vy)`` of every grain in the solver, sorted by grain; with
        ``by_grain=False`` in an order of the engine's, perhaps as views of its own arrays,
        valid until the next call that adds, removes, places or steps grains."""
        ...

    def step(self, n: int = 1) -> None:
        """Advance ``n`` steps."""
        ...

    def set_floor(self, x: NDArray[np.float64], y: NDArray[np.float64]) -> None:
        """Make the settled pile the polyline through ``(x[k], y[k])`` (window y): no
        grain sinks into it. The knots ``x`` are the same from call to call."""
        ...


def contact_numerics(scene: Scene) -> tuple[float, float]:
    """``(overlap_fix, slop_px)`` of ``scene``'s body model: the fraction of an overlap
    pushed apart a step, and the overlap left alone in px."""
    p = scene.physics
    fix = OVERLAP_FIX if p.overlap_fix is None else p.overlap_fix
    slop = SLOP if p.slop is None else p.slop
    return fix, slop * min(scene.diameter_px())


def make_engine(
    scene: Scene,
    steps: Stepping,
    radius: NDArray[np.float64],
    mass: NDArray[np.float64],
    *,
    fall: Fall | None = None,
    engine: str | None = None,
) -> Engine:
    """A new engine of the kind ``engine`` or else ``scene.physics.engine`` names (its
    :class:`~sandpic.registry.EngineSpec`'s class, imported here) for ``scene``'s window
    with grains of ``radius`` and ``mass`` (indexed by grain), falling as ``fall`` says
    (:data:`Fall`), and nothing in the solver."""
    module, _, name = ENGINES[engine or scene.physics.engine].target.partition(":")
    cls = getattr(importlib.import_module(module), name)
    made: Engine = cls(scene, steps, radius, mass, fall=fall)
    return made
