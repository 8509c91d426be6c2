"""Falling order (Sec. 6): bottom row first, random within rows, grains by outlet distance."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from sandpic.grains import Cells, GrainField
from sandpic.order import cell_rows, schedule
from sandpic.scene import Initialization, Region, Scene, Segmentation, Window
from sandpic.segment import segment

WINDOW = Window(width=200, height=140, init_height=70)


def _grid(x0: int, x1: int, y0: int, y1: int) -> GrainField:
    j, i = np.mgrid[y0:y1, x0:x1]
    n = i.size
    z = np.zeros(n, np.uint8)
    return GrainField(i.ravel() + 0.5, j.ravel() + 0.5, z, z, np.zeros(n, np.int16))


def _cells(cy: list[float], b: list[float], grain_cell: np.ndarray | None = None) -> Cells:
    m = len(cy)
    z = np.zeros(m)
    cx = 10.0 * np.arange(m)
    return Cells(
        np.zeros(m, np.uint8),
        cx,
        np.array(cy),
        2 * np.array(b),
        np.array(b),
        z,
        cx,
        np.array(cy) + np.array(b),
        np.zeros(0, np.int32) if grain_cell is None else grain_cell,
    )


@pytest.fixture(scope="module")
def scene_cells() -> tuple[Scene, GrainField, Cells]:
    seg = Segmentation(semi_major=(10.0, 20.0))
    scene = Scene(window=WINDOW, regions=(Region(0, 200, 0, 70, Initialization(), seg),))
    grains = _grid(0, 200, 0, 70)
    return scene, grains, segment(scene, grains, rng=np.random.default_rng(1))


def test_rows_start_half_a_half_height_above_the_first_cell() -> None:
    # first (lowest) cell at 60 with b = 8: the row takes cy >= 56
    cells = _cells([60.0, 56.0, 55.9, 50.0, 30.0, 28.0, 60.0], [8, 2, 20, 1, 4, 4, 1])
    assert cell_rows(cells).tolist() == [0, 0, 1, 1, 2, 2, 0]


def test_bottom_row_opens_first(scene_cells: tuple[Scene, GrainField, Cells]) -> None:
    scene, grains, cells = scene_cells
    s = schedule(scene, grains, cells, rng=np.random.default_rng(0))
    assert sorted(s.cell_order.tolist()) == list(range(len(cells)))
    rows = cell_rows(cells)
    assert (np.diff(rows[s.cell_order]) >= 0).all()
    assert rows.max() > 2
    assert cells.cy[s.cell_order[0]] >= cells.cy.max() - 0.5 * cells.b.max()
    # every row sits above the previous one
    first_cy = [cells.cy[rows == r].max() for r in range(rows.max() + 1)]
    assert (np.diff(first_cy) < 0).all()


def test_grains_fall_cell_by_cell_nearest_the_outlet_first(
    scene_cells: tuple[Scene, GrainField, Cells],
) -> None:
    scene, grains, cells = scene_cells
    s = schedule(scene, grains, cells, rng=np.random.default_rng(0))
    order = s.grain_order
    assert order.dtype == np.int64 and sorted(order.tolist()) == list(range(len(grains)))
    rank = np.empty(len(cells), np.int64)
    rank[s.cell_order] = np.arange(len(cells))
    cell = cells.grain_cell[order]
    assert (np.diff(rank[cell]) >= 0).all()
    d = np.hypot(grains.x[order] - cells.outlet_x[cell], grains.y[order] - cells.outlet_y[cell])
    same = cell[1:] == cell[:-1]
    assert (np.diff(d)[same] >= 0).all()
    index = s.release_index()
    assert (index[order] == np.arange(len(grains))).all()


def test_rows_are_shuffled_at_random_but_by_the_seed() -> None:
    cells = _cells([50.0, 50.0, 50.0, 20.0, 20.0], [5, 5, 5, 5, 5], np.zeros(0, np.int32))
    none = GrainField(*(np.zeros(0, t) for t in (float, float, np.uint8, np.uint8, np.int16)))
    orders = [
        tuple(schedule(Scene(), none, cells, rng=np.random.default_rng(k)).cell_order)
        for k in range(600)
    ]
    counts = Counter(o[:3] for o in orders)
    assert all(set(o[:3]) == {0, 1, 2} and set(o[3:]) == {3, 4} for o in orders)
    # the 6 orders of the bottom row are equally likely: about 100 each (sd ~ 9)
    assert len(counts) == 6 and all(60 < c < 140 for c in counts.values())
    again = schedule(Scene(), none, cells, rng=np.random.default_rng(5)).cell_order
    assert tuple(again) == orders[5]


def test_equal_distances_are_broken_at_random_but_by_the_seed() -> None:
    # one cell with its outlet at (10, 10): the centre grain first, then 12 grains that all
    # lie exactly 5 px away (3-4-5 triangles), a set of exact ties
    dx = np.array([0, 5, -5, 0, 0, 3, 3, -3, -3, 4, 4, -4, -4], float)
    dy = np.array([0, 0, 0, 5, -5, 4, -4, 4, -4, 3, -3, 3, -3], float)
    x, y = 10 + dx, 10 + dy
    n = x.size
    assert (np.hypot(x[1:] - 10, y[1:] - 10) == 5.0).all()
    z = np.zeros(n, np.uint8)
    grains = GrainField(x, y, z, z, np.zeros(n, np.int16))
    cells = Cells(
        np.zeros(1, np.uint8),
        *(np.array([v]) for v in (10.0, 5.0, 8.0, 5.0, 0.0, 10.0, 10.0)),
        grain_cell=np.zeros(n, np.int32),
    )

    def order(seed: int) -> tuple[int, ...]:
        s = schedule(Scene(), grains, cells, rng=np.random.default_rng(seed))
        return tuple(s.grain_order.tolist())

    first = order(0)
    assert first[0] == 0 and sorted(first[1:]) == list(range(1, n))
    assert order(0) == first
    assert order(1) != first
    assert len({order(k) for k in range(20)}) == 20


def test_cells_without_grains_still_open(scene_cells: tuple[Scene, GrainField, Cells]) -> None:
    _, grains, _ = scene_cells
    cells = _cells([60.0, 30.0, 40.0], [10, 10, 10], np.zeros(len(grains), np.int32))
    s = schedule(Scene(), grains, cells, rng=np.random.default_rng(0))
    assert s.cell_order.tolist()[0] == 0 and sorted(s.cell_order.tolist()) == [0, 1, 2]
    assert s.grain_order.shape == (len(grains),)


def test_schedule_is_deterministic_and_checks_shapes(
    scene_cells: tuple[Scene, GrainField, Cells],
) -> None:
    scene, grains, cells = scene_cells
    one = schedule(scene, grains, cells, rng=np.random.default_rng(3))
    two = schedule(scene, grains, cells, rng=np.random.default_rng(3))
    assert one.grain_order.tobytes() == two.grain_order.tobytes()
    assert one.cell_order.tobytes() == two.cell_order.tobytes()
    other = schedule(scene, grains, cells, rng=np.random.default_rng(4))
    assert not np.array_equal(one.grain_order, other.grain_order)
    short = _cells([10.0], [5.0], np.zeros(3, np.int32))
    with pytest.raises(ValueError, match="grain_cell has shape"):
        schedule(scene, grains, short, rng=np.random.default_rng(0))
    bad = _cells([10.0], [5.0], np.full(len(grains), 2, np.int32))
    with pytest.raises(ValueError, match="must index"):
        schedule(scene, grains, bad, rng=np.random.default_rng(0))
