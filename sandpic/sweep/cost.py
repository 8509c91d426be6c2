"""What a run costs: the seconds ``sweep plan`` estimates for it on one core.

A run's deposit is its model's cost on its engine (``Model.cost``, ``(a, b)``, and
``Model.fall_cost``): ``a * (grains / 1e5) * (width / 1000) ** b * (fall / 100) ** c``
seconds, ``fall`` the window's height less the initialization region's in px (the grains
fall further and stay in flight or in the solver longer; a run's steps grow as its fall
does), times ``(grains / LARGE_GRAINS) ** Model.large_cost`` past :data:`LARGE_GRAINS`, and
``Model.cell_cost`` for each cell of its segmentation (:func:`cell_count`). A body model's
grows further with its solver's work and with what keeps its grains moving:
``substeps ** SUBSTEP_COST``, ``(iterations / its default) ** ITERATION_COST``, the friction
away from 0.4 either way (lower friction spreads the pile and it takes longer to come to
rest; above it the models differ, :data:`FRICTION_HIGH`), :data:`WATER_COST` under
``physics.settling = "water"``, :data:`ROLLING_COST` with rotating grains
(``physics.rolling_resistance``) and :data:`BODIES_IN_FLIGHT_COST` with
``physics.bodies_in_flight``. Every stage but the deposit costs
:data:`SECONDS_PER_GRAIN_OTHER` a grain, once per flip, and a run :data:`SECONDS_PER_RUN`
more.

The constants are fitted to every shipped sweep's cheapest, median and dearest run and to
fig14's ``full`` at three sizes, each measured alone on one thread with nothing else running
(``PYTHONPATH=. python benchmarks/bench_estimates.py --fit``;
``benchmarks/results/estimates.md``); ``tests/sweep/test_estimates.py`` holds today's
estimates to those measurements.
"""

from __future__ import annotations

import math

from sandpic.physics import MODELS
from sandpic.scene import Physics, Scene

__all__ = [
    "BODIES_IN_FLIGHT_COST",
    "CELLS_PER_AREA",
    "FRICTION_HIGH",
    "FRICTION_LOW",
    "ITERATION_COST",
    "LARGE_GRAINS",
    "ROLLING_COST",
    "SECONDS_PER_GRAIN_OTHER",
    "SECONDS_PER_RUN",
    "SUBSTEP_COST",
    "WATER_COST",
    "cell_count",
    "estimate_seconds",
    "friction_cost",
]

#: Grains from which a solver that holds every grain (``Model.large_cost``) costs more a
#: body-step: numba ``full`` at its defaults took 0.23-0.37 us a body-step up to 42,000
#: grains (the sample, ``estimates.json``) and 0.37-0.41 us on fig14's 140,000-350,000 (its
#: ``large`` runs, at the sample's day's speed), as its grains and contacts outgrow the cache.
LARGE_GRAINS = 50_000
#: Initialization, segmentation, order, rendering and writing the run file, per grain.
SECONDS_PER_GRAIN_OTHER = 9.7e-7
#: A run's own start-up, past its stages (imports are warm).
SECONDS_PER_RUN = 0.033
#: A body model's cost grows as ``substeps ** SUBSTEP_COST``: a substep solves again, but the
#: run comes to rest in fewer of its steps. This and :data:`ITERATION_COST` are fitted to the
#: convergence study's nine settings of numba ``full`` (``benchmarks/results/convergence.json``:
#: 2, 4 and 8 substeps took 1.82, 3.57 and 7.34 times as long as 1; each setting within
#: 0.89-1.18 of the fit), the rest to the shipped sweeps' sample with these divided out.
SUBSTEP_COST = 0.90
#: A body model's cost grows as ``(iterations / its default) ** ITERATION_COST``
#: (``convergence.json``: 30 iterations took 1.81 times as long as 10, 100 took 3.59).
ITERATION_COST = 0.51
#: A body model's cost grows as ``(0.4 / friction) ** FRICTION_LOW`` below friction 0.4 and
#: ``(friction / 0.4) ** FRICTION_HIGH`` above it (friction under 0.05 counted as 0.05).
#: Above 0.4 the models part ways: fig14's ``three_layer`` at 0.9 took 1.41 times its time
#: at 0.4, Fig. 9's ``full`` 0.64 times; the fit's shared exponent is -0.006, taken as 0.
FRICTION_LOW = 0.254
FRICTION_HIGH = 0.0
#: A body model's cost under ``physics.settling = "water"`` over its cost under one speed.
WATER_COST = 2.94
#: A body model's cost with rotating grains over its cost without (rolling grains come to rest
#: later: the study scene's mountains kind, seed 1, one thread, rolling resistance 0.5,
#: ``full`` 8.4 -> 16.3 s, ``three_layer`` 2.0 -> 2.75 s; docs/physics.md; ``bcre``, whose
#: grains fly to the pile as ``three_layer``'s do, taken as ``three_layer``).
ROLLING_COST = {"full": 1.9, "bcre": 1.35, "three_layer": 1.35}
#: ``bcre``'s cost with its grains bodies in the air over its cost with flights (the study
#: scene, 20,000 grains, one thread: its sample of ``speed-vs-error-bodies.toml`` took 1.23
#: times the estimate at 2.2, ``benchmarks/results/estimates.md``).
BODIES_IN_FLIGHT_COST = 2.7


def friction_cost(friction: float) -> float:
    """How much longer a body model's run takes at ``friction`` than at 0.4.

    Examples
    --------
    >>> friction_cost(0.4), round(friction_cost(0.1), 2), round(friction_cost(0.9), 2)
    (1.0, 1.42, 1.0)
    """
    mu = max(friction, 0.05)
    if mu < 0.4:
        return float((0.4 / mu) ** FRICTION_LOW)
    return float((mu / 0.4) ** FRICTION_HIGH)


#: The cells a segmentation cuts a region into, over the region's area divided by that of
#: one of its ellipses (semi-axes at the middle of their ranges, each clipped to the
#: region): a random cover overlaps its ellipses, a sketch adds its arcs' own, a pattern
#: tiles (the sample's regions, each segmented with one seed, gave 2.3-3.9, 3.2-4.3 and
#: 0.87-0.95 times the area's ratio).
CELLS_PER_AREA = {"ellipses": 2.6, "sketch": 4.0, "pattern": 0.9}


def cell_count(scene: Scene) -> float:
    """About how many cells ``scene``'s segmentation cuts its regions into
    (:data:`CELLS_PER_AREA`), from its keys alone: planning segments nothing.

    Examples
    --------
    >>> from sandpic.scene import Initialization, Region, Segmentation, Window
    >>> seg = Segmentation(semi_major=(20.0, 40.0), eccentricity=(0.0, 0.0))
    >>> region = Region(0, 300, 40, 100, Initialization(), seg)
    >>> scene = Scene(window=Window(300, 100, 60), regions=(region,))
    >>> round(cell_count(scene), 1)  # 300 x 60 px over a disc 60 px across: 6.4 discs
    16.6
    """
    total = 0.0
    for region in scene.regions:
        seg = region.segmentation
        width, height = region.x1 - region.x0, region.y1 - region.y0
        shapes = (
            [(row.semi_major, row.eccentricity) for row in seg.rows]
            if seg.method == "pattern"
            else [(seg.semi_major, seg.eccentricity)]
        )
        areas = []
        for (a0, a1), (e0, e1) in shapes:
            a, e = (a0 + a1) / 2, (e0 + e1) / 2
            b = a * math.sqrt(1.0 - e * e)
            areas.append(min(2 * a, width) * min(2 * b, height) * math.pi / 4)
        total += CELLS_PER_AREA[seg.method] * width * height * len(areas) / sum(areas)
    return total


def estimate_seconds(scene: Scene) -> float:
    """Seconds one run of ``scene`` should take on one core (module docstring)."""
    w = scene.window
    grains = w.width * w.init_height
    p = scene.physics
    model = MODELS[p.model]
    a, b = model.cost_on(p.engine)
    fall = w.height - w.init_height
    deposit = a * (grains / 1e5) * (w.width / 1000) ** b * (fall / 100) ** model.fall_cost
    deposit *= (max(grains, LARGE_GRAINS) / LARGE_GRAINS) ** model.large_cost
    if model.cell_cost:
        deposit += model.cell_cost * cell_count(scene)
    if model.engine:
        default = Physics(model=p.model, engine=p.engine).iterations
        deposit *= p.substep_count**SUBSTEP_COST
        deposit *= (p.iterations / default) ** ITERATION_COST
        deposit *= friction_cost(p.friction)
        if p.settling == "water":
            deposit *= WATER_COST
        if p.rolling_resistance is not None:
            deposit *= ROLLING_COST[p.model]
        if p.bodies_in_flight:
            deposit *= BODIES_IN_FLIGHT_COST
    return SECONDS_PER_RUN + scene.flip_count * (deposit + grains * SECONDS_PER_GRAIN_OTHER)
