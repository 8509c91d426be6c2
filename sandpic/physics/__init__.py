"""Deposit models: where the released grains come to rest (Sec. 7, 8).

:func:`simulate` runs the model named by ``scene.physics.model``. Every model is
a function ``model(scene, grains, cells, schedule, *, rng, progress) -> Deposit``
registered in :data:`MODELS` under its name.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import numpy as np

from sandpic.grains import Cells, Deposit, GrainField, Progress, Schedule
from sandpic.physics import heightfield, models
from sandpic.scene import Scene

__all__ = ["MODELS", "DepositModel", "Progress", "simulate"]

#: A deposit model: ``model(scene, grains, cells, schedule, *, rng, progress)``.
DepositModel = Callable[..., Deposit]

#: Deposit models by the name ``scene.physics.model`` uses.
MODELS: dict[str, DepositModel] = {
    "heightfield": heightfield.simulate,
    **{name: partial(models.run, name) for name in models.NAMES},
}


def simulate(
    scene: Scene,
    grains: GrainField,
    cells: Cells,
    schedule: Schedule,
    *,
    rng: np.random.Generator,
    progress: Progress | None = None,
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
    return MODELS[model](scene, grains, cells, schedule, rng=rng, progress=progress)
