import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from sandpic.debug import ARC, OUTLET, OUTLINE, RIDGE, debug_pictures, write_debug_pictures
from sandpic.grains import Cells, GrainField, ShapeKind
from sandpic.scene import Initialization, Physics, Region, Scene, Segmentation, Window
from sandpic.segment.geometry import ellipse_point

WIDTH, HEIGHT, INIT = 120, 80, 40


def make_inputs(**scene_options) -> tuple[Scene, GrainField, Cells]:
    """A rectangle cell (x 10..50, y 5..25) and a rotated ellipse cell over a 120 x 40 region."""
    rows, cols = np.mgrid[0:INIT, 0:WIDTH]
    x, y = cols.ravel() + 0.5, rows.ravel() + 0.5
    n = x.size
    colour = ((cols.ravel() // 10) % 4).astype(np.uint8)
    cells = Cells(
        kind=np.array([ShapeKind.RECT, ShapeKind.ELLIPSE], np.uint8),
        cx=np.array([30.0, 85.0]),
        cy=np.array([15.0, 20.0]),
        a=np.array([20.0, 30.0]),
        b=np.array([10.0, 12.0]),
        angle=np.array([0.0, 0.3]),
        outlet_x=np.array([30.0, 85.0]),
        outlet_y=np.array([25.0, 32.0]),
        grain_cell=(x >= 60).astype(np.int32),
    )
    scene = Scene(
        window=Window(width=WIDTH, height=HEIGHT, init_height=INIT),
        physics=Physics(outlet_width_mm=2.0),  # 10 px
        **scene_options,
    )
    grains = GrainField(x, y, np.zeros(n, np.uint8), colour, np.zeros(n, np.int16))
    return scene, grains, cells


def has(picture, colour, rows, cols):
    return bool((picture[rows, cols] == colour).all(axis=-1).any())


def test_pictures_are_window_sized_rgb():
    pictures = debug_pictures(*make_inputs())
    assert sorted(pictures) == ["cells", "initial"]
    for picture in pictures.values():
        assert picture.shape == (HEIGHT, WIDTH, 3) and picture.dtype == np.uint8


def test_initial_shows_each_grain_at_its_initial_pixel():
    scene, grains, cells = make_inputs()
    initial = debug_pictures(scene, grains, cells)["initial"]
    palette = np.asarray(scene.colours, np.uint8)
    rows, cols = grains.y.astype(int), grains.x.astype(int)
    np.testing.assert_array_equal(initial[rows, cols], palette[grains.colour])
    assert (initial[INIT:] == scene.rendering.background).all()


def test_cells_draws_outlines_in_black():
    scene, grains, cells = make_inputs()
    pictures = debug_pictures(scene, grains, cells)
    picture = pictures["cells"]
    # Rectangle edges: y = 5 and 25, x = 10 and 50 (within a pixel).
    assert has(picture, OUTLINE, slice(4, 6), 20)
    assert has(picture, OUTLINE, slice(24, 26), 20)
    assert has(picture, OUTLINE, 15, slice(9, 11))
    assert has(picture, OUTLINE, 15, slice(49, 51))
    # Rotated ellipse: black within a pixel of every outline point.
    for theta in np.linspace(0, 2 * np.pi, 24, endpoint=False):
        px, py = ellipse_point(85.0, 20.0, 30.0, 12.0, 0.3, theta)
        r, c = int(np.floor(py)), int(np.floor(px))
        under_outlet = abs(px - 85.0) < 7 and py > 28  # drawn over in orange
        if 1 <= r < INIT - 1 and 1 <= c < WIDTH - 1 and not under_outlet:
            assert has(picture, OUTLINE, slice(r - 1, r + 2), slice(c - 1, c + 2)), theta
    # Away from the outlines the grains show through.
    np.testing.assert_array_equal(picture[15, 20:40], pictures["initial"][15, 20:40])


def test_outlets_are_orange_segments_of_the_outlet_width():
    scene, grains, cells = make_inputs()
    picture = debug_pictures(scene, grains, cells)["cells"]
    orange = (picture == OUTLET).all(axis=2)
    rows, cols = np.nonzero(orange[20:30, :60])
    assert set(rows + 20) <= {23, 24, 25}
    assert 9 <= cols.max() - cols.min() + 1 <= 12
    assert abs((cols.max() + cols.min() + 1) / 2 - 30.0) <= 1.0
    assert orange[30:34, 60:].any()


def test_sketch_ridges_are_blue_and_arcs_green(tmp_path):
    sketch = {"ridges": [[[5.5, 38.5], [100.5, 2.5]]], "arcs": [[[20.5, 10.5], [60.5, 10.5]]]}
    (tmp_path / "sketch.json").write_text(json.dumps(sketch))
    region = Region(
        0,
        WIDTH,
        0,
        INIT,
        Initialization(),
        Segmentation(method="sketch", sketch=Path("sketch.json")),
    )
    scene, grains, cells = make_inputs(regions=(region,), source=tmp_path / "scene.toml")
    picture = debug_pictures(scene, grains, cells)["cells"]
    assert has(picture, RIDGE, slice(37, 40), slice(4, 8))
    assert has(picture, RIDGE, slice(1, 4), slice(99, 102))
    assert has(picture, ARC, slice(9, 12), slice(40, 45))
    without = debug_pictures(*make_inputs())["cells"]
    assert not (without == RIDGE).all(axis=2).any()


def test_write_debug_pictures_saves_pngs(tmp_path):
    scene, grains, cells = make_inputs()
    paths = write_debug_pictures(scene, grains, cells, tmp_path / "debug")
    assert sorted(p.name for p in paths) == ["cells.png", "initial.png"]
    pictures = debug_pictures(scene, grains, cells)
    for path in paths:
        np.testing.assert_array_equal(np.asarray(Image.open(path)), pictures[path.stem])


def test_grain_count_must_match_the_cells():
    scene, grains, cells = make_inputs()
    short = Cells(**{**vars(cells), "grain_cell": cells.grain_cell[:-1]})
    with pytest.raises(ValueError, match="grain_cell"):
        debug_pictures(scene, grains, short)
