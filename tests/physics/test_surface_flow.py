import dataclasses
import math

import numpy as np
import pytest

from sandpic.grains import Cells, GrainField, Layer, Schedule, ShapeKind
from sandpic.physics.heightfield import grain_area
from sandpic.physics.surface_flow import CONSTANTS, Constants, angles, simulate
from sandpic.scene import Physics, Scene, Window


def make_inputs(
    *,
    width: int = 200,
    height: int = 120,
    init: int = 30,
    outlets: tuple[float, ...] = (100.5,),
    friction: float = 0.4,
    classes: tuple[int, ...] = (0, 1, 2, 3),
    seed: int = 0,
) -> tuple[Scene, GrainField, Cells, Schedule]:
    """Grains on every pixel of the top ``init`` rows of a strip around each outlet (one
    cell per outlet, 40 px wide: inside the 75 px outlet, so they fall straight down and
    land as one narrow stream), classes drawn from ``classes`` in the scene's fractions."""
    rng = np.random.default_rng(seed)
    m = len(outlets)
    xs = np.concatenate([np.arange(int(c) - 20, int(c) + 20) + 0.5 for c in outlets])
    rows, cols = np.meshgrid(np.arange(init) + 0.5, xs, indexing="ij")
    x, y = cols.ravel(), rows.ravel()
    n = x.size
    p = np.array([3 / 8, 3 / 8, 1 / 8, 1 / 8])[list(classes)]
    cls = rng.choice(np.array(classes), size=n, p=p / p.sum()).astype(np.uint8)
    colour = (rows.ravel() // 5 % 4).astype(np.uint8)
    cell = np.argmin(np.abs(x[:, None] - np.asarray(outlets)[None, :]), axis=1).astype(np.int32)
    cells = Cells(
        kind=np.full(m, ShapeKind.ELLIPSE, np.uint8),
        cx=np.asarray(outlets, np.float64),
        cy=np.full(m, init / 2),
        a=np.full(m, 20.0),
        b=np.full(m, init / 2),
        angle=np.zeros(m),
        outlet_x=np.asarray(outlets, np.float64),
        outlet_y=np.full(m, float(init)),
        grain_cell=cell,
    )
    distance = np.hypot(x - cells.outlet_x[cell], y - init)
    order = np.lexsort((rng.random(n), distance, cell)).astype(np.int64)
    scene = Scene(
        window=Window(width=width, height=height, init_height=init),
        physics=Physics(model="surface_flow", friction=friction),
    )
    grains = GrainField(x, y, cls, colour, np.zeros(n, np.int16))
    return scene, grains, cells, Schedule(np.arange(m, dtype=np.int32), order)


def run(scene, grains, cells, schedule, seed=1, **options):
    return simulate(scene, grains, cells, schedule, rng=np.random.default_rng(seed), **options)


def flank_deg(surface, smooth=1):
    """Fig. 9's flank angle (bench_physics.slope_angles): median slope between 20 % and
    80 % of the pile's height; with ``smooth`` > 1 of the running mean over that many
    columns (the pile's shape, not the roughness of its top grains)."""
    h = np.convolve(np.asarray(surface), np.ones(smooth) / smooth, mode="same")
    band = (h > h.min() + 0.2 * np.ptp(h)) & (h < h.min() + 0.8 * np.ptp(h))
    return math.degrees(math.atan(np.median(np.abs(np.gradient(h))[band])))


#: Constants with sharp capture (a grain stops where it first finds its angle).
SHARP = Constants(
    saturation=0.6, friction_scale=0.0, size_deg=8.0, rough_deg=0.0, capture=(50.0, 50.0)
)


def test_every_grain_is_kept_inside_the_window_and_stacked_in_its_column():
    scene, grains, cells, schedule = make_inputs(outlets=(50.5, 150.5))
    deposit = run(scene, grains, cells, schedule)
    n = len(grains)
    assert len(deposit) == n
    assert np.isfinite(deposit.x).all() and np.isfinite(deposit.y).all()
    assert (deposit.x >= 0).all() and (deposit.x < scene.window.width).all()
    assert (deposit.y >= 0).all() and (deposit.y < scene.window.height).all()
    assert (deposit.layer == Layer.FIXED).all()
    np.testing.assert_array_equal(deposit.release_index, schedule.release_index())
    assert deposit.model == "surface_flow" and deposit.body_steps == n
    # The surface is the top of the highest grain of each column, as the body models'.
    column = np.floor(deposit.x).astype(int)
    above = scene.window.height - deposit.y
    radius = 0.5 * np.asarray(scene.diameter_px())[grains.cls]
    top = np.zeros(scene.window.width)
    np.maximum.at(top, column, above + radius)
    np.testing.assert_array_equal(deposit.surface, top)
    # Each column's grains stack: its highest centre sits half a share under their area.
    area = grain_area(scene, grains.cls)
    held = np.bincount(column, weights=area, minlength=scene.window.width)
    highest = np.zeros(scene.window.width)
    share = np.zeros(scene.window.width)
    for i in np.argsort(above):
        highest[column[i]], share[column[i]] = above[i], area[i]
    filled = held > 0
    np.testing.assert_allclose((highest + share / 2)[filled], held[filled], rtol=1e-9)


@pytest.mark.parametrize(("classes", "species"), [((0, 1), 0), ((2, 3), 1)])
def test_each_species_piles_at_its_own_angle(classes, species):
    scene, grains, cells, schedule = make_inputs(classes=classes, init=40)
    surface = run(scene, grains, cells, schedule, constants=SHARP).surface
    own = angles(scene.physics, SHARP)[species, species]
    assert flank_deg(surface) == pytest.approx(own, abs=3.0)


def test_small_grains_pile_steeper_than_large_ones():
    found = []
    for classes in ((0, 1), (2, 3)):
        scene, grains, cells, schedule = make_inputs(classes=classes, init=40)
        found.append(flank_deg(run(scene, grains, cells, schedule, constants=SHARP).surface))
    large, small = found
    assert small > large + 4.0


@pytest.mark.parametrize("constants", [CONSTANTS, SHARP])
def test_large_grains_run_further_down_the_slope_than_small_ones(constants):
    scene, grains, cells, schedule = make_inputs(init=40)
    deposit = run(scene, grains, cells, schedule, constants=constants)
    distance = np.abs(deposit.x - cells.outlet_x[0])
    large = grains.cls < 2
    assert distance[large].mean() > distance[~large].mean() + 2.0


def test_equal_species_do_not_segregate():
    # The test above can fail: with the same angles and capture for both species, the
    # large and small grains end as far from the outlet on average.
    same = Constants(
        saturation=0.6, friction_scale=0.0, size_deg=0.0, rough_deg=0.0, capture=(1.0, 1.0)
    )
    scene, grains, cells, schedule = make_inputs(init=40)
    deposit = run(scene, grains, cells, schedule, constants=same)
    distance = np.abs(deposit.x - cells.outlet_x[0])
    large = grains.cls < 2
    assert distance[large].mean() == pytest.approx(distance[~large].mean(), abs=1.0)


def test_same_seed_same_deposit_and_the_seed_matters():
    scene, grains, cells, schedule = make_inputs(outlets=(50.5, 150.5))
    first, again, other = (run(scene, grains, cells, schedule, seed=s) for s in (5, 5, 6))
    for name in ("x", "y", "surface", "layer", "release_index"):
        np.testing.assert_array_equal(getattr(first, name), getattr(again, name))
    assert first.steps == again.steps
    assert not np.array_equal(first.surface, other.surface)


def test_friction_acts_flatter_to_steeper():
    found = []
    for friction in (0.1, 0.4, 0.9):
        scene, grains, cells, schedule = make_inputs(friction=friction, init=40)
        found.append(flank_deg(run(scene, grains, cells, schedule).surface, smooth=9))
    assert found[0] < found[1] - 3.0
    assert found[1] < found[2] + 1.0  # the angle saturates at high friction
    # No friction: a low mound (grains stop only in pits and on level cells).
    hump = []
    for friction in (0.0, 0.4):
        h = run(*make_inputs(friction=friction, init=40)).surface
        hump.append(h[90:110].mean() - np.r_[h[:20], h[-20:]].mean())
    assert hump[0] < 0.5 * hump[1]


def test_angles_from_friction_and_repose():
    table = angles(Physics(friction=0.4), CONSTANTS)
    assert table.shape == (2, 2)
    c = CONSTANTS
    theta0 = math.degrees(math.atan(c.saturation * 0.4 / (0.4 + c.friction_scale)))
    assert table[1, 1] == pytest.approx(theta0 + c.size_deg / 2)
    assert table[0, 0] == pytest.approx(theta0 - c.size_deg / 2 + c.rough_deg)
    fixed = angles(Physics(friction=0.4, repose_deg=30.0), CONSTANTS)
    assert fixed[1, 1] == pytest.approx(30.0 + c.size_deg / 2)
    with pytest.raises(ValueError, match="friction"):
        angles(Physics(friction=-1.0), CONSTANTS)


def test_overflow_and_inconsistent_inputs_raise():
    # Loose large grains between the walls: their pile is thicker than the region they left.
    scene, grains, cells, schedule = make_inputs(
        width=40, height=31, init=30, outlets=(20.5,), classes=(0, 1)
    )
    scene = dataclasses.replace(scene, physics=Physics(model="surface_flow", packing=0.5))
    with pytest.raises(ValueError, match="pile overflows the window"):
        run(scene, grains, cells, schedule)
    with pytest.raises(ValueError, match="same length"):
        run(scene, grains, cells, Schedule(schedule.cell_order, schedule.grain_order[:-1]))


def test_a_settling_grain_stays_on_a_step_lower_than_its_tolerance():
    # Every grain settles; with a tolerance it moves only down steps higher than that,
    # so the top is rougher column to column.
    scene, grains, cells, schedule = make_inputs(outlets=(50.5, 150.5))
    rough = []
    for tolerance in (0.0, 1.5):
        c = dataclasses.replace(SHARP, settle=(1.0, 1.0), tolerance=(tolerance, tolerance))
        surface = run(scene, grains, cells, schedule, constants=c).surface
        filled = surface > 0
        rough.append(np.abs(np.diff(surface[filled])).mean())
    assert rough[1] > rough[0] + 0.3
