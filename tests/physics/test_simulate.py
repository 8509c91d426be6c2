import numpy as np
import pytest

from sandpic.grains import Cells, Deposit, GrainField, Schedule, ShapeKind
from sandpic.physics import MODELS, simulate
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


#: The models the README documents (``physics.model``).
DOCUMENTED = ("heightfield", "bcre", "three_layer", "full")


@pytest.fixture(scope="module")
def deposits() -> dict[str, Deposit]:
    """``simulate`` of the same two cells with each documented model named by the scene."""
    out = {}
    for model in DOCUMENTED:
        scene, grains, cells, schedule = make_inputs(model)
        out[model] = simulate(scene, grains, cells, schedule, rng=np.random.default_rng(3))
    return out


@pytest.mark.parametrize("model", DOCUMENTED)
def test_simulate_runs_the_model_the_scene_names(deposits: dict[str, Deposit], model: str) -> None:
    """Each documented model is registered, and ``simulate`` runs the one the scene's
    ``physics.model`` names: its deposit carries that name and every grain."""
    assert model in MODELS
    assert deposits[model].model == model and len(deposits[model]) == 400


@pytest.mark.parametrize("model", DOCUMENTED[1:])
def test_the_pymunk_models_do_not_deposit_as_the_heightfield(
    deposits: dict[str, Deposit], model: str
) -> None:
    """A dispatch that ran one model whatever the scene named would give every model the
    same deposit: the heightfield pours each cell's grains as cones at its outlet, the
    pymunk models let them fall and collide in the solver."""
    a, b = deposits["heightfield"], deposits[model]
    assert not (np.array_equal(a.x, b.x) and np.array_equal(a.y, b.y))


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
