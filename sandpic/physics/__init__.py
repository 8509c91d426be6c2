"""Deposit models: where the released grains come to rest (Sec. 7, 8).

Every model is registered by the name ``scene.physics.model`` uses in
:data:`sandpic.registry.MODELS` (re-exported here), the table on the scene's floor that
names each model's module; :func:`simulate` runs the scene's. The body models (``full``,
``bcre``, ``three_layer``) step their grains in the engine that ``scene.physics.engine``
names (:mod:`sandpic.physics.engines`). This package imports no model or engine until a
run needs it: scenes and sweep plans read the registry alone.

Adding a model: a module with its deposit function (the body models: a
:class:`~sandpic.physics.bodies.Rules` subclass and ``partial(bodies.run, ThatRules)``), and
one :class:`~sandpic.registry.Model` in :data:`~sandpic.registry.MODELS`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from sandpic.registry import ENGINES, MODELS, Model

if TYPE_CHECKING:
    import numpy as np

    from sandpic.grains import Cells, Deposit, GrainField, Progress, Recorder, Schedule
    from sandpic.scene import Scene

__all__ = ["ENGINES", "MODELS", "Model", "simulate"]


def simulate(
    scene: Scene,
    grains: GrainField,
    cells: Cells,
    schedule: Schedule,
    *,
    rng: np.random.Generator,
    progress: Progress | None = None,
    record: Recorder | None = None,
) -> Deposit:
    """Let every grain fall and pile with the scene's deposit model.

    Parameters
    ----------
    scene : Scene
        ``scene.physics.model`` names the model (a key of :data:`MODELS`).
    grains : GrainField
        The ``n`` grains of the initialization region.
    cells : Cells
        Their cells and outlets.
    schedule : Schedule
        Release order.
    rng : numpy.random.Generator
        The run's one random generator.
    progress : callable, optional
        ``progress(stage, done, total)``, called a bounded number of times.
    record : callable, optional
        ``record(x, y)`` gets every grain's position for each frame that
        ``rendering.frame_cycles`` asks for (:class:`sandpic.frames.Film`).

    Returns
    -------
    Deposit
        Final grain positions, layers and pile surface.
    """
    model = scene.physics.model
    if model not in MODELS:
        raise ValueError(
            f"unknown physics.model {model!r}; known models: {', '.join(sorted(MODELS))}"
        )
    run = MODELS[model].load()
    return run(scene, grains, cells, schedule, rng=rng, progress=progress, record=record)
