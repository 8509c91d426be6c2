import dataclasses

import numpy as np
import pytest

from sandpic.grains import Cells, GrainField, Schedule, ShapeKind
from sandpic.physics import heightfield, simulate
from sandpic.scene import Physics, Scene, Window


def make_inputs(model: str = "heightfield") -> tuple[Scene, GrainField, Cells, Schedule]:
    """Two rectangular cells side by side over the top 10 rows of a 40 x 30 window."""
    rows, cols = np.mgrid[0:10, 0:40]
    x, y = cols.ravel() + 0.5, rows.ravel() + 0.5
    n = x.size
    cell = (x >= 20).astype(np.int32)
    cells = Cells(
        kind=np.full(2, ShapeKind.RECT, np.uint8),
        cx=np.array([10.0, 30.0]),
        cy=np.full(2, 5.0),
        a=np.full(2, 10.0),
        b=np.full(2, 5.0),
        angle=np.zeros(2),
        outlet_x=np.array([10.0, 30.0]),
        outlet_y=np.full(2, 10.0),
        grain_cell=cell,
    )
    order = np.lexsort((np.hypot(x - cells.outlet_x[cell], y - 10.0), cell)).astype(np.int64)
    scene = Scene(window=Window(width=40, height=30, init_height=10), physics=Physics(model=model))
    grains = GrainField(
        x, y, np.zeros(n, np.uint8), (cell % 4).astype(np.uint8), np.zeros(n, np.int16)
    )
    return scene, grains, cells, Schedule(np.arange(2, dtype=np.int32), order)


def test_simulate_dispatches_on_the_scene_model():
    scene, grains, cells, schedule = make_inputs()
    deposit = simulate(scene, grains, cells, schedule, rng=np.random.default_rng(3))
    direct = heightfield.simulate(scene, grains, cells, schedule, rng=np.random.default_rng(3))
    assert deposit.model == "heightfield"
    for field in dataclasses.fields(deposit):
        if field.name != "wall_time":
            np.testing.assert_array_equal(getattr(deposit, field.name), getattr(direct, field.name))


def test_simulate_forwards_progress():
    scene, grains, cells, schedule = make_inputs()
    calls = []
    simulate(
        scene,
        grains,
        cells,
        schedule,
        rng=np.random.default_rng(0),
        progress=lambda *a: calls.append(a),
    )
    assert calls and calls[-1] == ("simulate", len(grains), len(grains))


def test_unknown_model_is_named():
    scene, grains, cells, schedule = make_inputs(model="quantum")
    with pytest.raises(ValueError, match=r"'quantum'.*heightfield"):
        simulate(scene, grains, cells, schedule, rng=np.random.default_rng(0))
