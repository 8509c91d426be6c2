"""The pymunk deposit models on the hard cases of the physics issue, in every model.

Every case checks: no NaN, no grain outside the window, every grain of the region in the
deposit (with its class and colour, counts per class equal), final overlap between grains
under 0.3 diameter, and the kinetic energy decayed to rest. Windows are small so the
suite stays fast.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from sandpic import parse_scene, pipeline
from sandpic.grains import Cells, Deposit, GrainField, Layer, Schedule, ShapeKind
from sandpic.physics import simulate
from sandpic.physics.stability import CASES, failures, small_scene
from sandpic.scene import STATIC_SPEED, Scene

MODELS = ("full", "bcre", "three_layer", "heightfield")
PHYSICS = ("full", "bcre", "three_layer")


def prepare(raw: dict) -> tuple[Scene, GrainField, Cells, Schedule]:
    scene = parse_scene(raw)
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


def with_model(scene: Scene, model: str) -> Scene:
    """``scene`` run by ``model`` at that model's own default static speed, as a scene file
    naming the model gets it (no test scene sets one)."""
    speed = STATIC_SPEED.get(model, scene.physics.static_speed)
    return replace(scene, physics=replace(scene.physics, model=model, static_speed=speed))


def deposit_of(scene, grains, cells, order, model: str) -> Deposit:
    scene = with_model(scene, model)
    return simulate(scene, grains, cells, order, rng=np.random.default_rng(0))


def tall_scene() -> dict:
    """The small scene in a 40 x 120 window with a 60 px region (2,400 grains)."""
    return {**small_scene(), "window": {"width": 40, "height": 120, "init_height": 60}}


def check(scene: Scene, grains: GrainField, deposit: Deposit) -> None:
    """The hard cases' checks, at rest judged by the deposit's model's static speed."""
    assert failures(with_model(scene, deposit.model), grains, deposit) == []


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("case", list(CASES))
def test_hard_case(case: str, model: str) -> None:
    scene, grains, cells, order = prepare(CASES[case])
    deposit = deposit_of(scene, grains, cells, order, model)
    check(scene, grains, deposit)
    if case == "pile more than 100 grains deep":
        assert len(np.unique(grains.cls)) == 4
        if model != "heightfield":
            mean_diameter = np.asarray(scene.diameter_px())[grains.cls].mean()
            assert deposit.surface.min() > 100 * mean_diameter


KNOWN_OVERLAP = pytest.mark.xfail(
    strict=True,
    reason="known defect: three_layer fixes grains while a deep pile squeezes them into "
    "each other (README: Known defect)",
)


@pytest.mark.parametrize(
    "model", ["full", "bcre", pytest.param("three_layer", marks=KNOWN_OVERLAP)]
)
def test_a_tall_narrow_pile_keeps_its_grains_apart(model: str) -> None:
    """The tall scene, with the hard cases' checks."""
    scene, grains, cells, order = prepare(tall_scene())
    check(scene, grains, deposit_of(scene, grains, cells, order, model))


@pytest.mark.parametrize(
    "model", ["full", "bcre", pytest.param("three_layer", marks=KNOWN_OVERLAP), "heightfield"]
)
def test_special_cells(model: str) -> None:
    """An outlet at the window's edge, a cell of one grain, a cell with none, and a very
    tall narrow ellipse, in one scene."""
    scene, grains, _, _ = prepare(small_scene())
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
    check(scene, grains, deposit_of(scene, grains, cells, order, model))


def test_three_layer_fixes_grains_and_leaves_a_static_skin() -> None:
    scene, grains, cells, order = prepare(tall_scene())
    deposit = deposit_of(scene, grains, cells, order, "three_layer")
    fixed, static = deposit.layer == Layer.FIXED, deposit.layer == Layer.STATIC
    assert fixed.sum() > 0.3 * len(grains) and static.any()
    # fixed grains lie under the static ones: the static layer is the pile's skin
    assert np.median(deposit.y[fixed]) > np.median(deposit.y[static])
    full = deposit_of(scene, grains, cells, order, "full")
    assert deposit.body_steps < full.body_steps


def test_same_seed_same_deposit_bit_for_bit() -> None:
    scene, grains, cells, order = prepare(small_scene())
    for model in PHYSICS:
        a = deposit_of(scene, grains, cells, order, model)
        b = deposit_of(scene, grains, cells, order, model)
        assert a.x.tobytes() == b.x.tobytes() and a.y.tobytes() == b.y.tobytes()


def test_friction_steepens_the_pile() -> None:
    """Fig. 9: piles grow steeper with friction (measured as height over base width)."""
    shape = []
    for friction in (0.1, 0.9):
        raw = small_scene(friction=friction)
        raw["window"] = {"width": 120, "height": 80, "init_height": 20}
        raw["segmentation"] = {"semi_major": [300, 300], "eccentricity": [0.9, 0.9]}
        scene, grains, cells, order = prepare(raw)
        surface = deposit_of(scene, grains, cells, order, "three_layer").surface
        shape.append(np.ptp(surface[10:-10]))
    assert shape[1] > 1.5 * shape[0], shape


@pytest.mark.parametrize("model", PHYSICS)
def test_progress_counts_grains_at_rest_not_grains_released(model: str) -> None:
    scene, grains, cells, order = prepare(small_scene())
    scene = replace(scene, physics=replace(scene.physics, model=model))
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
