"""segment(): dispatch per region, grains only in their own region's cells, outlets."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sandpic.grains import Cells, GrainField, ShapeKind
from sandpic.scene import Initialization, PatternRow, Region, Scene, Segmentation, Window
from sandpic.segment import region_shapes, segment, sketch_of, sketch_path
from sandpic.segment.geometry import lowest_point, shape_distance
from sandpic.segment.sketch import Sketch

GridField = Callable[..., GrainField]  # the conftest fixture ``grid_field``
WINDOW = Window(width=200, height=140, init_height=70)
INIT = Initialization()
SMALL = Segmentation(semi_major=(10.0, 20.0))
PATTERN = Segmentation(method="pattern", rows=(PatternRow((12.0, 8.0), (0.6, 0.8)),), separator=2.0)
SKETCH = {"ridges": [[[60, 70], [70, 0]]], "arcs": [[[40, 50], [90, 45]], [[50, 20], [80, 18]]]}


def _two_regions(tmp_path: Path) -> Scene:
    (tmp_path / "s.json").write_text(json.dumps(SKETCH))
    sketch = Segmentation(method="sketch", semi_major=(15.0, 25.0), sketch=Path("s.json"))
    regions = (
        Region(0, 120, 0, 70, INIT, sketch),
        Region(120, 200, 0, 40, INIT, SMALL),
        Region(120, 200, 40, 70, INIT, PATTERN),
    )
    return Scene(window=WINDOW, regions=regions, source=tmp_path / "scene.toml")


def _rects(scene: Scene) -> list[tuple[int, int, int, int]]:
    return [(r.x0, r.x1, r.y0, r.y1) for r in scene.regions]


def test_grains_only_go_to_cells_of_their_own_region(tmp_path: Path, grid_field: GridField) -> None:
    scene = _two_regions(tmp_path)
    grains = grid_field(*_rects(scene))
    cells = segment(scene, grains, rng=np.random.default_rng(4))
    assert cells.grain_cell.dtype == np.int32 and cells.grain_cell.shape == (len(grains),)
    rng = np.random.default_rng(4)  # region_shapes draws in the same order as segment
    sizes = [len(region_shapes(scene, r, rng=rng)) for r in range(3)]
    assert sum(sizes) == len(cells)
    bounds = np.cumsum([0, *sizes])
    for r in range(3):
        mine = cells.grain_cell[grains.region == r]
        assert mine.min() >= bounds[r] and mine.max() < bounds[r + 1]
    for name in ("kind", "cx", "cy", "a", "b", "angle", "outlet_x", "outlet_y"):
        assert getattr(cells, name).shape == (len(cells),)


def test_the_cell_of_a_grain_contains_it_and_is_the_lowest_that_does(
    grid_field: GridField,
) -> None:
    scene = Scene(window=WINDOW, regions=(Region(0, 200, 0, 70, INIT, SMALL),))
    grains = grid_field(*_rects(scene))
    cells = segment(scene, grains, rng=np.random.default_rng(2))
    d = shape_distance(
        grains.x[:, None],
        grains.y[:, None],
        cells.kind,
        cells.cx,
        cells.cy,
        cells.a,
        cells.b,
        cells.angle,
    )
    inside = d <= 1.0
    assert inside.any(axis=1).all()  # random cover: every grain lies in some ellipse
    own = inside[np.arange(len(grains)), cells.grain_cell]
    assert own.all()
    lowest_cy = np.where(inside, cells.cy, -np.inf).max(axis=1)
    np.testing.assert_array_equal(cells.cy[cells.grain_cell], lowest_cy)


def test_outlets_are_bottom_centres_clipped_to_region_and_window(
    tmp_path: Path, grid_field: GridField
) -> None:
    scene = _two_regions(tmp_path)
    cells = segment(scene, grid_field(*_rects(scene)), rng=np.random.default_rng(5))
    rect = cells.kind == ShapeKind.RECT
    assert rect.any()
    low = np.where(rect, cells.cy + cells.b, lowest_point(cells.cy, cells.a, cells.b, cells.angle))
    np.testing.assert_array_equal(cells.outlet_x, np.clip(cells.cx, 0, 200))
    assert (cells.outlet_y <= low).all() and (cells.outlet_y <= 70).all()
    # unclipped outlets sit exactly on the lowest point
    free = low < 40
    np.testing.assert_array_equal(cells.outlet_y[free], low[free])
    assert ((cells.outlet_x >= 0) & (cells.outlet_x <= 200)).all()


def test_outlet_y_is_clipped_to_each_regions_bottom(grid_field: GridField) -> None:
    regions = (Region(0, 200, 0, 30, INIT, SMALL), Region(0, 200, 30, 70, INIT, SMALL))
    scene = Scene(window=WINDOW, regions=regions)
    grains = grid_field(*_rects(scene))
    cells = segment(scene, grains, rng=np.random.default_rng(6))
    n0 = int(cells.grain_cell[grains.region == 0].max()) + 1
    assert (cells.outlet_y[:n0] <= 30).all() and (cells.outlet_y[:n0] == 30).any()
    assert (cells.outlet_y[n0:] <= 70).all() and (cells.outlet_y[n0:] == 70).any()


def test_relative_sketch_paths_resolve_against_the_scene_file(tmp_path: Path) -> None:
    scene = _two_regions(tmp_path)
    assert sketch_path(scene, 0) == tmp_path / "s.json"
    sketch = sketch_of(scene, 0)
    assert isinstance(sketch, Sketch) and len(sketch.arcs) == 2
    assert sketch_of(scene, 1) is None and sketch_path(scene, 1) is None
    absolute = replace(scene.regions[0].segmentation, sketch=tmp_path / "s.json")
    moved = replace(
        scene,
        regions=(replace(scene.regions[0], segmentation=absolute),),
        source=Path("/elsewhere/scene.toml"),
    )
    assert sketch_path(moved, 0) == tmp_path / "s.json"


def test_same_seed_same_cells(tmp_path: Path, grid_field: GridField) -> None:
    scene = _two_regions(tmp_path)
    grains = grid_field(*_rects(scene))
    one = segment(scene, grains, rng=np.random.default_rng(11))
    two = segment(scene, grains, rng=np.random.default_rng(11))
    other = segment(scene, grains, rng=np.random.default_rng(12))
    for name in Cells.__dataclass_fields__:
        assert getattr(one, name).tobytes() == getattr(two, name).tobytes()
    assert len(one) != len(other) or not np.array_equal(one.cx, other.cx)


def test_errors_are_value_errors(grid_field: GridField) -> None:
    region = Region(0, 200, 0, 70, INIT, replace(SMALL, method="voronoi"))
    grains = grid_field((0, 200, 0, 70))
    with pytest.raises(ValueError, match="unknown segmentation method 'voronoi'"):
        segment(Scene(window=WINDOW, regions=(region,)), grains, rng=np.random.default_rng(0))
    no_sketch = Region(0, 200, 0, 70, INIT, replace(SMALL, method="sketch"))
    with pytest.raises(ValueError, match=r"needs segmentation\.sketch"):
        segment(Scene(window=WINDOW, regions=(no_sketch,)), grains, rng=np.random.default_rng(0))
    two = grid_field((0, 200, 0, 35), (0, 200, 35, 70))
    one_region = Scene(window=WINDOW, regions=(Region(0, 200, 0, 70, INIT, SMALL),))
    with pytest.raises(ValueError, match="has region 1"):
        segment(one_region, two, rng=np.random.default_rng(0))
