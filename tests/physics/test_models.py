"""The pymunk deposit models on the hard cases of the physics issue, in every model.

Every case checks (:func:`check`): no NaN, no grain outside the window, every grain of the
region in the deposit once and in the region's order, so that each keeps its class and
colour (a deposit holds positions by grain index; class and colour are the grain's: its
release index must be the schedule's, and a deposit whose grains took each other's places
fails the overlap check, which sizes each grain by its own class), final overlap between
grains under 0.3 diameter, and the kinetic energy decayed to rest. Windows are small so
the suite stays fast.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from sandpic import parse_scene, pipeline
from sandpic.grains import Cells, Deposit, GrainField, Layer, Schedule, ShapeKind
from sandpic.physics import ENGINES, MODELS, simulate
from sandpic.physics.engines import make_engine
from sandpic.physics.pile import Pile
from sandpic.physics.stability import CASES, failures, small_scene
from sandpic.physics.three_layer import SQUEEZED_CYCLES, ThreeLayer
from sandpic.physics.units import stepping
from sandpic.scene import Scene
from sandpic.scene_file import with_values

#: Every model on every engine it can run on.
RUNS = [
    (model, engine)
    for model, m in MODELS.items()
    for engine in (sorted(ENGINES) if m.engine else ["pymunk"])
]
PHYSICS = [(model, engine) for model, engine in RUNS if MODELS[model].engine]


def prepare(
    raw: dict, model: str, engine: str = "pymunk"
) -> tuple[Scene, GrainField, Cells, Schedule]:
    """The raw scene run by ``model`` on ``engine``, and its grains, cells and falling
    order."""
    values = {"physics.model": model, "physics.engine": engine}
    scene = parse_scene(with_values(raw, values, label="test"))
    p = pipeline.prepare(scene)
    return scene, p.grains, p.cells, p.schedule


def hand_cells(grains: GrainField, kinds, cx, cy, a, b, angle, ox, oy, grain_cell) -> Cells:
    f = lambda v: np.asarray(v, dtype=np.float64)  # noqa: E731
    return Cells(
        np.asarray(kinds, np.uint8),
        f(cx),
        f(cy),
        f(a),
        f(b),
        f(angle),
        f(ox),
        f(oy),
        np.asarray(grain_cell, np.int32),
    )


def deposit_of(scene: Scene, grains: GrainField, cells: Cells, order: Schedule) -> Deposit:
    return simulate(scene, grains, cells, order, rng=np.random.default_rng(0))


def tall_scene() -> dict:
    """The small scene in a 40 x 120 window with a 60 px region (2,400 grains)."""
    return {**small_scene(), "window": {"width": 40, "height": 120, "init_height": 60}}


def check(scene: Scene, grains: GrainField, deposit: Deposit, order: Schedule) -> None:
    """The hard cases' checks: :func:`failures` finds nothing, and grain ``i`` of the
    deposit is grain ``i`` of the region (with its class and colour): released where the
    schedule released it."""
    assert failures(scene, grains, deposit) == []
    assert np.array_equal(deposit.release_index, order.release_index())


@pytest.mark.parametrize(("model", "engine"), RUNS)
@pytest.mark.parametrize("case", list(CASES))
def test_hard_case(case: str, model: str, engine: str) -> None:
    scene, grains, cells, order = prepare(CASES[case], model, engine)
    deposit = deposit_of(scene, grains, cells, order)
    check(scene, grains, deposit, order)
    if case == "pile more than 100 grains deep":
        assert len(np.unique(grains.cls)) == 4
        if model != "heightfield":
            mean_diameter = np.asarray(scene.diameter_px())[grains.cls].mean()
            assert deposit.surface.min() > 100 * mean_diameter


@pytest.mark.parametrize(("model", "engine"), PHYSICS)
def test_a_tall_narrow_pile_keeps_its_grains_apart(model: str, engine: str) -> None:
    """The tall scene, with the hard cases' checks."""
    scene, grains, cells, order = prepare(tall_scene(), model, engine)
    check(scene, grains, deposit_of(scene, grains, cells, order), order)


@pytest.mark.parametrize(("model", "engine"), RUNS)
def test_special_cells(model: str, engine: str) -> None:
    """An outlet at the window's edge, a cell of one grain, a cell with none, and a very
    tall narrow ellipse, in one scene."""
    scene, grains, _, _ = prepare(small_scene(), model, engine)
    x, y = grains.x, grains.y
    cell = np.where(x < 20, 0, np.where(x < 26, 3, 1)).astype(np.int32)
    cell[np.argmin(np.hypot(x - 40, y - 8))] = 2  # a cell of one grain
    cells = hand_cells(
        grains,
        [ShapeKind.ELLIPSE] * 5,
        [0, 45, 40, 23, 30],
        [8, 8, 8, 8, 8],
        [20, 20, 1, 40, 5],
        [8, 8, 1, 3, 2],
        [0, 0, 0, np.pi / 2, 0],
        [0.0, 45, 40, 23, 30],
        [16, 16, 9, 16, 10],  # cell 0 opens at the window's edge
        cell,
    )  # cell 4 holds no grain
    order = Schedule(np.array([0, 1, 2, 3, 4], np.int32), np.lexsort((y, cell)).astype(np.int64))
    check(scene, grains, deposit_of(scene, grains, cells, order), order)


@pytest.mark.parametrize("model", [model for model, m in MODELS.items() if m.engine])
def test_the_checks_find_grains_in_each_others_places(model: str) -> None:
    """A sound deposit passes :func:`check`; the same positions given to the grains in
    release order (so that each class lies where grains of other sizes settled), or release
    indices that are not the schedule's, fail it."""
    scene, grains, cells, order = prepare(small_scene(), model)
    deposit = deposit_of(scene, grains, cells, order)
    check(scene, grains, deposit, order)
    moved = order.grain_order
    with pytest.raises(AssertionError, match="overlap"):
        check(scene, grains, replace(deposit, x=deposit.x[moved], y=deposit.y[moved]), order)
    with pytest.raises(AssertionError):
        check(scene, grains, replace(deposit, release_index=order.grain_order.copy()), order)


def test_three_layer_fixes_grains_and_leaves_a_static_skin() -> None:
    scene, grains, cells, order = prepare(tall_scene(), "three_layer")
    deposit = deposit_of(scene, grains, cells, order)
    fixed, static = deposit.layer == Layer.FIXED, deposit.layer == Layer.STATIC
    assert fixed.sum() > 0.3 * len(grains) and static.any()
    # fixed grains lie under the static ones: the static layer is the pile's skin
    assert np.median(deposit.y[fixed]) > np.median(deposit.y[static])
    full = deposit_of(*prepare(tall_scene(), "full"))
    assert deposit.body_steps < full.body_steps


@pytest.mark.parametrize(("model", "engine"), PHYSICS)
def test_same_seed_same_deposit_bit_for_bit(model: str, engine: str) -> None:
    a = deposit_of(*prepare(small_scene(), model, engine))
    b = deposit_of(*prepare(small_scene(), model, engine))
    assert a.x.tobytes() == b.x.tobytes() and a.y.tobytes() == b.y.tobytes()


def test_friction_steepens_the_pile() -> None:
    """Fig. 9: piles grow steeper with friction (measured as height over base width)."""
    shape = []
    for friction in (0.1, 0.9):
        raw = small_scene(friction=friction)
        raw["window"] = {"width": 120, "height": 80, "init_height": 20}
        raw["segmentation"] = {"semi_major": [300, 300], "eccentricity": [0.9, 0.9]}
        surface = deposit_of(*prepare(raw, "three_layer")).surface
        shape.append(np.ptp(surface[10:-10]))
    assert shape[1] > 1.5 * shape[0], shape


@pytest.mark.parametrize(("model", "engine"), PHYSICS)
def test_progress_counts_grains_at_rest_not_grains_released(model: str, engine: str) -> None:
    scene, grains, cells, order = prepare(small_scene(), model, engine)
    calls: list[tuple[str, int, int]] = []
    simulate(
        scene,
        grains,
        cells,
        order,
        rng=np.random.default_rng(0),
        progress=lambda stage, done, total: calls.append((stage, done, total)),
    )
    n = len(grains)
    assert calls[-1][1:] == (n, n)
    assert all(0 <= done <= n and total == n for _, done, total in calls)
    all_released = [done for stage, done, _ in calls[:-1] if f"{n:,} released" in stage]
    assert all_released and all_released[0] < n  # grains still falling when the last leaves
    assert "fixed" in calls[-1][0] and "in the solver" in calls[0][0]


def test_a_squeezed_grain_is_held_back_for_a_few_cycles_only() -> None:
    """Two grains inside each other at rest on the floor stay dynamic while the solver
    may still push them apart, then join the static layer like a lone grain did at once."""
    scene, grains, _, _ = prepare(small_scene(), "three_layer")
    steps = stepping(scene)
    radius = np.asarray(scene.diameter_px())[grains.cls] / 2.0
    engine = make_engine(scene, steps, radius, np.ones(len(grains)))
    H = float(scene.window.height)
    rules = ThreeLayer(scene, Pile(engine, grains, radius, steps.static_speed, width=60, height=H))
    pile = rules.pile
    g = np.flatnonzero(radius == 0.5)[:3]
    x, height = np.array([10.0, 10.3, 40.0]), np.full(3, 0.5)  # a pair 0.7 d deep, a lone one
    layers = []
    for _ in range(SQUEEZED_CYCLES + 1):
        rules.cycle(g, x, height, np.zeros(3))
        layers.append(pile.layer[g].tolist())
    dynamic, static = int(Layer.DYNAMIC), int(Layer.STATIC)
    assert layers[:-1] == [[dynamic, dynamic, static]] * SQUEEZED_CYCLES
    assert layers[-1] == [static] * 3
