"""Deposit models: where the released grains come to rest (Sec. 7, 8).

:data:`MODELS` registers every model by the name ``scene.physics.model`` uses, each with
one :class:`~sandpic.physics.model.Model` descriptor; :func:`simulate` runs the scene's.
The body models (``full``, ``bcre``, ``three_layer``) step their grains in the engine that
``scene.physics.engine`` names (:mod:`sandpic.physics.engines`). This package imports no
model or engine until a run needs it: scenes and sweep plans read the registry alone.

Adding a model: a module with its deposit function (the body models: a
:class:`~sandpic.physics.bodies.Rules` subclass and ``partial(bodies.run, ThatRules)``), and
one :class:`~sandpic.physics.model.Model` in :data:`MODELS`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from sandpic.physics.engines import ENGINES
from sandpic.physics.model import ANY_ENGINE, Model

if TYPE_CHECKING:
    import numpy as np

    from sandpic.grains import Cells, Deposit, GrainField, Progress, Recorder, Schedule
    from sandpic.scene import Scene

__all__ = ["ENGINES", "MODELS", "Model", "simulate"]

#: The deposit models by the name ``scene.physics.model`` uses. Costs are fitted to the
#: Fig. 12 benchmark (``benchmarks/fit_cost.py``): on pymunk to
#: ``benchmarks/results/physics.json`` and ``physics-large.json`` (5,000 to 225,000 grains,
#: ``full`` to 45,000), on numba to ``engines-physics-quiet.json`` and
#: ``engines-physics-quiet-large.json`` (one thread, nothing else running; two runs at once,
#: as a two-worker sweep's, take 1.0-1.15 times as long: ``engines-pair.log``): the steps
#: grow with the grains (released at a fixed rate), the solver's bodies with the window's
#: width (the flowing and static layers span it), and a body-step costs more in a larger
#: solver.
MODELS: dict[str, Model] = {
    m.name: m
    for m in (
        Model(
            "heightfield",
            "sandpic.physics.heightfield:simulate",
            "the fast model: cones at the angle of repose, batch by batch, no contacts",
            cost={ANY_ENGINE: (0.3, 0.0)},  # 350,000 grains in about 1 s
        ),
        Model(
            "surface_flow",
            "sandpic.physics.surface_flow:simulate",
            "the fast model of two grain sizes: a rolling layer over the pile, stopped by angle",
            # Its constants: surface_flow.CONSTANTS, fitted to pymunk full by
            # benchmarks/calibrate_surface_flow.py (benchmarks/results/surface_flow_fit.json);
            # docs/models.md. Cost like heightfield's: fig14's 350,000 grains in 0.8 s.
            cost={ANY_ENGINE: (0.3, 0.0)},
        ),
        Model(
            "full",
            "sandpic.physics.full:simulate",
            "the reference: every released grain a body until the end",
            cost={"pymunk": (726.0, 0.70), "numba": (84.0, 0.36)},
            engine=True,
        ),
        Model(
            "bcre",
            "sandpic.physics.bcre:simulate",
            "the paper's two-layer baseline: grains at rest leave the solver",
            cost={"pymunk": (302.0, 0.50), "numba": (26.0, 0.13)},
            engine=True,
        ),
        Model(
            "three_layer",
            "sandpic.physics.three_layer:simulate",
            "the paper's model (Algorithm 2): grains under a static skin leave the solver",
            cost={"pymunk": (539.0, 0.69), "numba": (36.0, 0.26)},
            engine=True,
            # The static speed chosen from the speed-against-error study (1e-4 m/s: 1.33
            # times faster than the paper's 3e-5 at 20,000 grains and no further from
            # ``full`` on any scene kind). Solver iterations: on pymunk 30, so that deep
            # heaps in the solver rest unsqueezed and their grains can be fixed
            # (``benchmarks/results/iterations.json``); numba's solver leaves no squeezed
            # pair at 10 (``iterations-numba.json``), and the study on numba put 10
            # nearer ``full`` than 30 (``benchmarks/results/engines/speed_error.md``).
            defaults={"static_speed": 1e-4},
            engine_defaults={"pymunk": {"iterations": 30}, "numba": {"iterations": 10}},
        ),
    )
}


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
