import math

import numpy as np
import pytest

from sandpic.grains import Cells, GrainField, Layer, Schedule, ShapeKind
from sandpic.physics.heightfield import MAX_REPOSE_DEG, grain_area, pour, repose_slope, simulate
from sandpic.scene import GrainClasses, Physics, Scene, Window


def make_inputs(
    *,
    width: int = 120,
    height: int = 80,
    init: int = 30,
    outlets: tuple[float, ...] = (20.5, 60.5, 100.5),
    friction: float = 0.4,
    repose_deg: float | None = None,
    seed: int = 0,
    kind: ShapeKind = ShapeKind.ELLIPSE,
) -> tuple[Scene, GrainField, Cells, Schedule]:
    """Grains on every pixel of the top ``init`` rows, cut into vertical strips (one per outlet)."""
    rng = np.random.default_rng(seed)
    m = len(outlets)
    rows, cols = np.mgrid[0:init, 0:width]
    x, y = cols.ravel() + 0.5, rows.ravel() + 0.5
    n = x.size
    cls = rng.choice(4, size=n, p=[3 / 8, 3 / 8, 1 / 8, 1 / 8]).astype(np.uint8)
    colour = ((rows.ravel() // 5 + cols.ravel() // 15) % 4).astype(np.uint8)
    edges = np.linspace(0, width, m + 1)
    cell = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, m - 1).astype(np.int32)
    half = np.diff(edges) / 2
    cells = Cells(
        kind=np.full(m, kind, np.uint8),
        cx=edges[:-1] + half,
        cy=np.full(m, init / 2),
        a=half,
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
        physics=Physics(friction=friction, repose_deg=repose_deg),
    )
    grains = GrainField(x, y, cls, colour, np.zeros(n, np.int16))
    return scene, grains, cells, Schedule(np.arange(m, dtype=np.int32), order)


def run(scene, grains, cells, schedule, seed=1, **options):
    return simulate(scene, grains, cells, schedule, rng=np.random.default_rng(seed), **options)


def heights(scene, deposit):
    return scene.window.height - deposit.y


def test_every_grain_lands_inside_the_window():
    scene, grains, cells, schedule = make_inputs()
    deposit = run(scene, grains, cells, schedule)
    n = len(grains)
    assert len(deposit) == n
    assert np.isfinite(deposit.x).all() and np.isfinite(deposit.y).all()
    assert (deposit.x >= 0).all() and (deposit.x < scene.window.width).all()
    assert (deposit.y >= 0).all() and (deposit.y < scene.window.height).all()
    assert (deposit.layer == Layer.FIXED).all()
    np.testing.assert_array_equal(deposit.release_index, schedule.release_index())
    assert deposit.body_steps == n
    assert deposit.model == "heightfield"
    assert deposit.surface.shape == (scene.window.width,)
    # 1 % batches of three cells of 1200 grains: 12 grains each, 100 batches per cell.
    assert deposit.steps == 300
    assert deposit.wall_time > 0


def test_surface_holds_exactly_the_grains_area():
    scene, grains, cells, schedule = make_inputs()
    deposit = run(scene, grains, cells, schedule)
    assert deposit.surface.sum() == pytest.approx(grain_area(scene, grains.cls).sum(), rel=1e-9)
    assert (deposit.surface >= 0).all()


@pytest.mark.parametrize("friction", [0.1, 0.4, 0.9, 3.0])
def test_slope_never_exceeds_the_angle_of_repose(friction):
    scene, grains, cells, schedule = make_inputs(friction=friction)
    deposit = run(scene, grains, cells, schedule)
    assert np.abs(np.diff(deposit.surface)).max() <= friction + 1e-9


def test_grains_lie_under_the_surface_of_their_column():
    scene, grains, cells, schedule = make_inputs()
    deposit = run(scene, grains, cells, schedule)
    column = np.floor(deposit.x).astype(int)
    assert (heights(scene, deposit) <= deposit.surface[column] + 1e-9).all()


def test_later_grains_lie_above_earlier_ones_in_their_column():
    # One grain per batch: every grain is poured on top of all grains before it.
    scene, grains, cells, schedule = make_inputs(init=10, width=60, outlets=(10.5, 40.5))
    deposit = run(scene, grains, cells, schedule, batch_fraction=1e-6)
    assert deposit.steps == len(grains)
    column = np.floor(deposit.x).astype(int)
    by_column = np.lexsort((deposit.release_index, column))
    same = column[by_column][1:] == column[by_column][:-1]
    rise = np.diff(heights(scene, deposit)[by_column])
    assert (rise[same] > 0).all()


def test_zero_friction_gives_a_flat_layer():
    scene, grains, cells, schedule = make_inputs(friction=0.0)
    deposit = run(scene, grains, cells, schedule)
    expected = grain_area(scene, grains.cls).sum() / scene.window.width
    np.testing.assert_allclose(deposit.surface, expected, rtol=1e-9)


def test_higher_friction_gives_a_taller_narrower_pile():
    results = []
    for friction in (0.3, 0.9):
        scene, grains, cells, schedule = make_inputs(outlets=(60.5,), friction=friction, init=20)
        surface = run(scene, grains, cells, schedule).surface
        results.append((surface.max(), np.count_nonzero(surface > 0)))
    (low_top, low_width), (high_top, high_width) = results
    assert high_top > 1.5 * low_top
    assert high_width < low_width


def test_single_pile_is_a_cone_with_its_apex_at_the_outlet():
    scene, grains, cells, schedule = make_inputs(outlets=(60.5,), init=10)
    surface = run(scene, grains, cells, schedule).surface
    assert int(surface.argmax()) == 60
    support = np.flatnonzero(surface > 0)
    inner = support[1:-1]  # the two edge columns are only partly covered
    np.testing.assert_allclose(np.abs(np.diff(surface[inner])), 0.4, rtol=1e-9)


def test_empty_and_one_grain_cells():
    scene, grains, cells, schedule = make_inputs(outlets=(20.5, 60.5, 100.5))
    # Cell 1 loses all grains but one to cell 0; cell 2 keeps none of its own.
    cell = cells.grain_cell.copy()
    ones = np.flatnonzero(cell == 1)
    cell[ones[1:]] = 0
    cell[cell == 2] = 0
    cells = Cells(**{**vars(cells), "grain_cell": cell})
    distance = np.hypot(grains.x - cells.outlet_x[cell], grains.y - 30)
    # The lone grain first, onto the empty floor under its outlet.
    order = np.lexsort((distance, np.array([1, 0, 2])[cell])).astype(np.int64)
    schedule = Schedule(np.array([1, 0, 2], np.int32), order)
    deposit = run(scene, grains, cells, schedule)
    assert np.isfinite(deposit.y).all()
    assert deposit.steps == 100 + 1
    lone = ones[0]
    assert math.floor(deposit.x[lone]) == 60
    assert deposit.release_index[lone] == 0
    assert deposit.surface.sum() == pytest.approx(grain_area(scene, grains.cls).sum(), rel=1e-9)


def test_no_grains_at_all():
    scene, grains, cells, schedule = make_inputs(init=0)
    deposit = run(scene, grains, cells, schedule)
    assert len(deposit) == 0 and deposit.steps == 0
    assert (deposit.surface == 0).all()


@pytest.mark.parametrize("outlet", [0.0, 119.99, 150.0, -30.0])
def test_outlet_at_or_beyond_the_edge_piles_against_the_wall(outlet):
    scene, grains, cells, schedule = make_inputs(outlets=(outlet,), init=10)
    deposit = run(scene, grains, cells, schedule)
    wall = 0 if outlet < 60 else scene.window.width - 1
    assert int(deposit.surface.argmax()) == wall
    assert (deposit.x >= 0).all() and (deposit.x < scene.window.width).all()
    assert np.abs(np.diff(deposit.surface)).max() <= 0.4 + 1e-9
    assert deposit.surface.sum() == pytest.approx(grain_area(scene, grains.cls).sum(), rel=1e-9)


def test_same_seed_same_deposit_and_the_seed_matters():
    scene, grains, cells, schedule = make_inputs()
    first, again, other = (run(scene, grains, cells, schedule, seed=s) for s in (5, 5, 6))
    for name in ("x", "y", "surface", "layer", "release_index"):
        np.testing.assert_array_equal(getattr(first, name), getattr(again, name))
    assert not np.array_equal(first.x, other.x)
    np.testing.assert_array_equal(first.surface, other.surface)


def test_overflow_raises():
    scene, grains, cells, schedule = make_inputs(height=12, init=10, outlets=(60.5,), friction=5.0)
    with pytest.raises(ValueError, match="pile overflows the window"):
        run(scene, grains, cells, schedule)


def test_progress_is_reported_a_bounded_number_of_times():
    scene, grains, cells, schedule = make_inputs()
    calls: list[tuple[str, int, int]] = []
    run(scene, grains, cells, schedule, progress=lambda *a: calls.append(a))
    n = len(grains)
    assert 10 <= len(calls) <= 51
    assert calls[-1] == ("simulate", n, n)
    done = [c[1] for c in calls]
    assert done == sorted(done) and all(c[0] == "simulate" and c[2] == n for c in calls)


def test_inconsistent_inputs_raise():
    scene, grains, cells, schedule = make_inputs()
    short = Schedule(schedule.cell_order, schedule.grain_order[:-1])
    with pytest.raises(ValueError, match="same length"):
        run(scene, grains, cells, short)
    with pytest.raises(ValueError, match="batch_fraction"):
        run(scene, grains, cells, schedule, batch_fraction=0.0)


def test_repose_slope():
    assert repose_slope(Physics(friction=0.0)) == 0.0
    assert repose_slope(Physics(friction=0.7)) == pytest.approx(0.7)
    assert repose_slope(Physics(friction=0.7, repose_deg=30.0)) == pytest.approx(
        math.tan(math.pi / 6)
    )
    capped = math.tan(math.radians(MAX_REPOSE_DEG))
    assert repose_slope(Physics(friction=1e6)) == pytest.approx(capped)
    assert repose_slope(Physics(repose_deg=89.0)) == pytest.approx(capped)
    with pytest.raises(ValueError, match="friction"):
        repose_slope(Physics(friction=-0.1))
    with pytest.raises(ValueError, match="repose"):
        repose_slope(Physics(repose_deg=90.0))


def test_grain_area_uses_diameter_and_packing():
    scene = Scene(physics=Physics(packing=0.5))
    area = grain_area(scene, np.array([0, 1, 2, 3], np.uint8))
    np.testing.assert_allclose(area, np.pi * np.array([1.0, 1.0, 0.25, 0.25]) / 4 / 0.5)
    with pytest.raises(ValueError, match="packing"):
        grain_area(Scene(physics=Physics(packing=0.0)), np.zeros(1, np.uint8))
    with pytest.raises(ValueError, match="diameters"):
        grain_area(
            Scene(grains=GrainClasses(diameter_mm=(0.2, 0.0, 0.1, 0.1))), np.zeros(1, np.uint8)
        )


def lipschitz_surface(rng, width, slope):
    steps = rng.uniform(-slope, slope, width - 1)
    h = np.concatenate([[0.0], np.cumsum(steps)])
    return h - h.min() + rng.uniform(0, 5)


@pytest.mark.parametrize("seed", range(5))
def test_pour_conserves_area_and_the_slope_limit(seed):
    rng = np.random.default_rng(seed)
    slope = rng.uniform(0.1, 1.5)
    h = lipschitz_surface(rng, 200, slope)
    area = rng.uniform(1, 500)
    new = pour(h, int(rng.integers(0, 200)), area, slope=slope)
    assert (new >= h).all()
    assert (new - h).sum() == pytest.approx(area, rel=1e-9)
    assert np.abs(np.diff(new)).max() <= slope + 1e-9
    changed = np.flatnonzero(new > h)
    assert (np.diff(changed) == 1).all()  # one connected run


def test_pour_does_not_jump_over_a_ridge():
    # A ridge of slope 0.5 and height 5 at column 15; sand poured in the valley at 2.
    h = np.maximum(0.0, 5.0 - 0.5 * np.abs(np.arange(30) - 15.0))
    new = pour(h, 2, 20.0, slope=0.5)
    assert new[7] > h[7]  # the valley filled up to the ridge's flank
    np.testing.assert_array_equal(new[15:], h[15:])
    assert (new - h).sum() == pytest.approx(20.0)


def test_pour_checks_its_arguments():
    with pytest.raises(ValueError, match="column"):
        pour(np.zeros(5), 5, 1.0, slope=1.0)
    with pytest.raises(ValueError, match="shape"):
        pour(np.zeros((2, 2)), 0, 1.0, slope=1.0)
    with pytest.raises(ValueError, match=">= 0"):
        pour(np.zeros(5), 0, -1.0, slope=1.0)


def test_a_rectangle_cell_falls_straight_down_as_a_layer():
    """A thin separating rectangle (Sec. 10) drops where it is: a layer, not a cone."""
    surfaces = {}
    for kind in (ShapeKind.RECT, ShapeKind.ELLIPSE):
        scene, grains, cells, schedule = make_inputs(outlets=(60.5,), init=6, kind=kind)
        surfaces[kind] = run(scene, grains, cells, schedule).surface
    layer, cone = surfaces[ShapeKind.RECT], surfaces[ShapeKind.ELLIPSE]
    assert np.ptp(layer[20:100]) < 2.5  # flat away from the walls
    assert np.ptp(cone[20:100]) > 10.0
    assert layer.sum() == pytest.approx(cone.sum())
