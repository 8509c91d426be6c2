"""The names a scene may give its physics, and what each stands for: the deposit models
(:data:`MODELS`), the engines (:data:`ENGINES`), the settling laws (:data:`SETTLING`), and the
engines' default numerics.

This is a table of data on the lowest floor, beside the scene: a model or an engine is named
here by its ``"module:function"`` target and its checks of the scene's physics, and the
physics package above implements it (:mod:`sandpic.physics`, imported only when a run
needs it: reading scenes and planning sweeps load no physics). So the scene validates
against this table without importing the physics, and the physics imports the scene.

Adding a model: its module in :mod:`sandpic.physics` (the body models: a
:class:`~sandpic.physics.bodies.Rules` subclass and ``partial(bodies.run, ThatRules)``), and
one :class:`Model` in :data:`MODELS`. Adding an engine: its module in
:mod:`sandpic.physics.engines`, a class that provides
:class:`~sandpic.physics.engines.Engine`, and one :class:`EngineSpec` in :data:`ENGINES`.
The checks take the scene's :class:`~sandpic.scene.Physics` (typed ``Any`` here, so that
this floor imports nothing above it).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from sandpic.grains import Deposit

__all__ = [
    "ANY_ENGINE",
    "ENGINES",
    "MODELS",
    "OVERLAP_FIX",
    "SETTLING",
    "SLOP",
    "EngineSpec",
    "Model",
    "min_iterations",
]

#: The settling laws ``physics.settling`` may name (:mod:`sandpic.physics.settling`).
SETTLING = ("uniform", "water")
#: Fraction of an overlap beyond the slop that a step pushes apart (``physics.overlap_fix``
#: when a scene leaves it out), in both engines (pymunk's own default is 0.1 at 60 steps a
#: second; 0.3 keeps a pile 150 grains deep under 0.3 diameter of overlap at the bottom,
#: where 0.1 leaves it near 0.6: the deep-pile hard case).
OVERLAP_FIX = 0.3
#: Overlap left alone, as a fraction of the smallest diameter (``physics.slop`` when a
#: scene leaves it out), in both engines.
SLOP = 0.05

#: The key of :attr:`Model.cost` for a model that steps no engine.
ANY_ENGINE = "any"


@dataclass(frozen=True)
class Model:
    """A registered deposit model.

    ``target`` is ``"module:function"``, the function
    ``f(scene, grains, cells, schedule, *, rng, progress, record) -> Deposit``.
    ``defaults``: physics keys whose default this model sets (a scene that leaves them
    out gets these, however it was built); ``engine_defaults[engine]`` sets more of them,
    or other values, on that engine (:meth:`defaults_on`). ``check(physics)`` returns
    ``(key, problem)`` for a physics the model cannot run, or None.
    ``cost[engine] = (a, b)`` and ``fall_cost`` (c): a run's deposit on that engine takes
    ``a * (grains / 1e5) * (width / 1000) ** b * (fall / 100) ** c`` seconds on one core
    of the benchmark machine, ``fall`` the window's height less the initialization
    region's in px (how far the grains fall to the floor), before the settings that
    change a body model's work (:mod:`sandpic.sweep.cost`); a model without an engine has
    one entry, :data:`ANY_ENGINE`. ``cell_cost``: seconds more for each cell of the run's
    segmentation, for a model whose work grows with the cells (``heightfield`` pours each
    cell in batches of a share of its grains). ``large_cost``: the exponent of the grains
    over ``sandpic.sweep.cost.LARGE_GRAINS``, for a model whose solver holds every grain
    (``full``: past that many, its grains and contacts outgrow the cache, and a body-step
    costs more).
    """

    name: str
    target: str
    summary: str
    cost: Mapping[str, tuple[float, float]]
    engine: bool = False
    fall_cost: float = 0.0
    cell_cost: float = 0.0
    large_cost: float = 0.0
    defaults: Mapping[str, Any] = field(default_factory=dict)
    engine_defaults: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    check: Callable[[Any], tuple[str, str] | None] | None = None

    def cost_on(self, engine: str) -> tuple[float, float]:
        """``(a, b)`` of a run on ``engine`` (the same for every engine if the model has
        none)."""
        return self.cost[engine if self.engine else ANY_ENGINE]

    def defaults_on(self, engine: str) -> dict[str, Any]:
        """The physics keys this model sets by default when it runs on ``engine``."""
        own = self.engine_defaults.get(engine, {}) if self.engine else {}
        return {**self.defaults, **own}

    def load(self) -> Callable[..., Deposit]:
        """The function that runs the model."""
        module, _, name = self.target.partition(":")
        run: Callable[..., Deposit] = getattr(importlib.import_module(module), name)
        return run


@dataclass(frozen=True)
class EngineSpec:
    """A registered engine: its name (the value of ``physics.engine``), the class that
    implements :class:`Engine` as ``"module:Class"``, what it is, and its checks of the
    physics keys it reads (``check(physics)`` returns ``(key, problem)`` or None)."""

    name: str
    target: str
    summary: str
    check: Callable[[Any], tuple[str, str] | None] | None = None


def min_iterations(step_fraction: float) -> int:
    """The fewest pymunk solver iterations that stay stable at ``step_fraction`` (the
    largest move a step, as a fraction of the smallest diameter), from the stability
    table of the hard cases (``benchmarks/bench_stability.py``): 5 up to 0.2, 10 up to
    0.45 (with 5 at 0.45, friction 0 and 1.5 left overlaps of 0.36-0.45 diameter); beyond
    0.45 nothing is stable (grains start to pass through segments at 0.55), and
    ``step_fraction`` stops there.

    Examples
    --------
    >>> min_iterations(0.2), min_iterations(0.45)
    (5, 10)
    """
    return 5 if step_fraction <= 0.2 else 10


def _layer_keys(physics: Any) -> tuple[str, str] | None:
    """The keys of one body model: ``physics.sleep`` is ``three_layer``'s,
    ``physics.bodies_in_flight`` ``bcre``'s."""
    if physics.sleep and physics.model != "three_layer":
        return ("physics.sleep", f"only three_layer puts grains to sleep, not {physics.model}")
    if physics.bodies_in_flight and physics.model != "bcre":
        why = {
            "full": "full's grains are bodies from their release already",
            "three_layer": "three_layer's Algorithm 2 would classify the grains still "
            "falling: use bcre",
        }.get(physics.model, f"{physics.model} has no solver")
        return ("physics.bodies_in_flight", f"only bcre takes it: {why}")
    return None


def _pymunk_check(physics: Any) -> tuple[str, str] | None:
    if physics.sleep:
        return ("physics.sleep", "the pymunk engine does not put grains to sleep: use numba")
    if physics.rolling_resistance is not None:
        return ("physics.rolling_resistance", "the pymunk engine's grains do not rotate: use numba")
    fewest = min_iterations(physics.step_fraction / physics.substep_count)
    if physics.iterations >= fewest:
        return None
    substeps = f" / {physics.substeps} substeps" if physics.substeps else ""
    return (
        "physics.iterations",
        f"must be >= {fewest} with physics.step_fraction = {physics.step_fraction:g}"
        f"{substeps} on the pymunk engine, got {physics.iterations} (fewer leave grains "
        "overlapping on the hard cases: benchmarks/results/stability.md)",
    )


#: The engines by the name ``physics.engine`` uses.
ENGINES: dict[str, EngineSpec] = {
    spec.name: spec
    for spec in (
        EngineSpec(
            "pymunk",
            "sandpic.physics.engines.pymunk:PymunkEngine",
            "pymunk 7 (Chipmunk2D): a general rigid-body engine, single-threaded",
            _pymunk_check,
        ),
        EngineSpec(
            "numba",
            "sandpic.physics.engines.numba:NumbaEngine",
            "our own disc solver compiled with numba: pymunk's contact law on arrays",
        ),
    )
}


#: The deposit models by the name ``scene.physics.model`` uses. Costs: ``a``, the fall's
#: exponent and ``full``'s ``large_cost`` fitted to every shipped sweep's cheapest, median and
#: dearest run and fig14's ``full`` at three sizes, measured alone on one thread
#: (``benchmarks/bench_estimates.py --fit``, ``benchmarks/results/estimates.md``;
#: ``bcre`` measured at one fall takes ``three_layer``'s exponent, a model on pymunk its own
#: on numba); the width's exponent ``b`` from the Fig. 12 benchmark, whose scenes differ in
#: width alone (``engines-physics-quiet*.json``, ``physics*.json``: a body-step costs more in
#: a larger solver). ``bcre`` on pymunk is in no shipped sweep: its ``a`` is the old fit's,
#: scaled as ``full``'s on pymunk moved.
MODELS: dict[str, Model] = {
    m.name: m
    for m in (
        Model(
            "heightfield",
            "sandpic.physics.heightfield:simulate",
            "the fast model: cones at the angle of repose, batch by batch, no contacts",
            # 350,000 grains in 0.15-1.0 s: about 100 batches a cell, 33 us each
            # (benchmarks/results/estimates.json: 12-286 cells, cell_count's 5-328)
            cost={ANY_ENGINE: (0.022, 0.0)},
            cell_cost=2.74e-3,
            check=_layer_keys,
        ),
        Model(
            "surface_flow",
            "sandpic.physics.surface_flow:simulate",
            "the fast model of two grain sizes: a rolling layer over the pile, stopped by angle",
            # Its constants: surface_flow.CONSTANTS, fitted to pymunk full by
            # benchmarks/calibrate_surface_flow.py (benchmarks/results/surface_flow_fit.json);
            # docs/models.md. fig14's 350,000 grains in 0.06 s.
            cost={ANY_ENGINE: (0.02, 0.0)},
            check=_layer_keys,
        ),
        Model(
            "full",
            "sandpic.physics.full:simulate",
            "the reference: every released grain a body until the end",
            cost={"pymunk": (480.0, 0.70), "numba": (62.9, 0.36)},
            engine=True,
            fall_cost=0.812,
            large_cost=0.273,
            check=_layer_keys,
        ),
        Model(
            "bcre",
            "sandpic.physics.bcre:simulate",
            "the paper's two-layer baseline: grains at rest leave the solver",
            cost={"pymunk": (191.0, 0.50), "numba": (14.1, 0.13)},
            engine=True,
            fall_cost=0.779,
            check=_layer_keys,
        ),
        Model(
            "three_layer",
            "sandpic.physics.three_layer:simulate",
            "the paper's model (Algorithm 2): grains under a static skin leave the solver",
            cost={"pymunk": (342.0, 0.69), "numba": (12.7, 0.26)},
            engine=True,
            fall_cost=0.779,
            # The static speed chosen from the speed-against-error study (1e-4 m/s: 1.33
            # times faster than the paper's 3e-5 at 20,000 grains and no further from
            # ``full`` on any scene kind). Solver iterations: on pymunk 30, so that deep
            # heaps in the solver rest unsqueezed and their grains can be fixed
            # (``benchmarks/results/iterations.json``); numba's solver leaves no squeezed
            # pair at 10 (``iterations-numba.json``), and the study on numba put 10
            # nearer ``full`` than 30 (``benchmarks/results/engines/speed_error.md``).
            defaults={"static_speed": 1e-4},
            engine_defaults={"pymunk": {"iterations": 30}, "numba": {"iterations": 10}},
            check=_layer_keys,
        ),
    )
}
