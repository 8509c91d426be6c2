from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from sandpic.grains import GrainField
from sandpic.initialize import fill_cells, halftone, initialize, load_gray, tessellate
from sandpic.scene import GrainClasses, Initialization, Region, Scene, Segmentation, Window

WINDOW = Window(200, 140, 70)


def _scene(*regions: Region, **kwargs) -> Scene:
    return Scene(window=WINDOW, regions=regions, **kwargs)


def _region(x0: int, x1: int, y0: int, y1: int, **init) -> Region:
    return Region(x0, x1, y0, y1, Initialization(**init), Segmentation())


def _picture(path: Path, size: tuple[int, int] = (50, 30)) -> Path:
    y, x = np.mgrid[0 : size[1], 0 : size[0]]
    rgb = np.stack([x * 5 % 256, y * 8 % 256, (x + y) * 3 % 256], axis=-1).astype(np.uint8)
    Image.fromarray(rgb).save(path)
    return path


def _two_regions(tmp_path: Path) -> Scene:
    return _scene(
        _region(0, 120, 0, 70, tessellation="rows"),
        _region(120, 200, 10, 50, method="halftone", image=_picture(tmp_path / "p.png")),
    )


def test_one_grain_per_pixel_of_every_region(tmp_path: Path) -> None:
    scene = _two_regions(tmp_path)
    grains = initialize(scene, rng=np.random.default_rng(0))
    assert len(grains) == 120 * 70 + 80 * 40
    i, j = np.floor(grains.x), grains.y - 0.5
    assert np.array_equal(j, np.round(j))  # row centres; x anywhere in the pixel
    covered = np.zeros((WINDOW.init_height, WINDOW.width), dtype=int)
    np.add.at(covered, (j.astype(int), i.astype(int)), 1)
    expected = np.zeros_like(covered)
    expected[0:70, 0:120] = 1
    expected[10:50, 120:200] = 1
    assert np.array_equal(covered, expected)


def test_layout_dtypes_and_region_index(tmp_path: Path) -> None:
    grains = initialize(_two_regions(tmp_path), rng=np.random.default_rng(0))
    assert grains.x.dtype == np.float64 and grains.y.dtype == np.float64
    assert grains.cls.dtype == np.uint8 and grains.colour.dtype == np.uint8
    assert grains.region.dtype == np.int16
    n0 = 120 * 70
    assert (grains.region[:n0] == 0).all() and (grains.region[n0:] == 1).all()
    # Row-major within each region.
    assert np.array_equal(np.floor(grains.x[:n0]), np.tile(np.arange(120), 70))
    assert np.array_equal(grains.y[:n0], np.repeat(np.arange(70) + 0.5, 120))
    assert np.array_equal(np.floor(grains.x[n0:]), np.tile(np.arange(120, 200), 40))
    assert np.array_equal(grains.y[n0:], np.repeat(np.arange(10, 50) + 0.5, 80))
    assert grains.cls.max() <= 3
    assert np.array_equal(grains.cls, grains.colour)


@pytest.mark.parametrize("invert", [False, True])
def test_halftone_region_is_the_halftoned_picture(tmp_path: Path, invert: bool) -> None:
    path = _picture(tmp_path / "p.png")
    scene = _scene(_region(20, 180, 5, 65, method="halftone", image=path, invert=invert))
    grains = initialize(scene, rng=np.random.default_rng(0))
    level = halftone(load_gray(path, size=(160, 60))).ravel()
    assert np.array_equal(grains.cls, 3 - level if invert else level)


def test_relative_image_resolved_against_scene_file(tmp_path: Path) -> None:
    (tmp_path / "pictures").mkdir()
    _picture(tmp_path / "pictures" / "p.png")
    region = _region(0, 200, 0, 70, method="halftone", image=Path("pictures/p.png"))
    scene = _scene(region, source=tmp_path / "scene.toml")
    grains = initialize(scene, rng=np.random.default_rng(0))
    level = halftone(load_gray(tmp_path / "pictures" / "p.png", size=(200, 70)))
    assert np.array_equal(grains.cls, level.ravel())


@pytest.mark.parametrize("kind", ["uniform", "rows", "strips"])
def test_tessellation_region_is_algorithm_1_on_the_cells(kind: str) -> None:
    init = {"cell_width": (12.0, 40.0), "cell_height": (5.0, 15.0), "dominant": 0.7}
    scene = _scene(_region(10, 190, 0, 60, tessellation=kind, **init))
    grains = initialize(scene, rng=np.random.default_rng(42))

    rng = np.random.default_rng(42)
    if kind == "uniform":
        labels = tessellate.uniform(60, 180, cell_width=12.0, cell_height=5.0)
    elif kind == "rows":
        labels = tessellate.rows(60, 180, cell_width=(12, 40), cell_height=(5, 15), rng=rng)
    else:
        labels = tessellate.strips(60, 180, cell_height=(5, 15), rng=rng)
    cls, _ = fill_cells(labels, weights=scene.grains.fraction, dominant=0.7, rng=rng)
    assert np.array_equal(grains.cls, cls.ravel())
    # At most two classes per cell.
    pairs = np.unique(np.stack([labels.ravel(), grains.cls]), axis=1)
    assert np.bincount(pairs[0]).max() <= 2


def test_scene_fractions_weigh_the_dominant_class() -> None:
    scene = _scene(
        _region(0, 200, 0, 70, dominant=1.0),
        grains=GrainClasses(fraction=(0.0, 0.0, 0.0, 1.0)),
    )
    assert (initialize(scene, rng=np.random.default_rng(1)).cls == 3).all()


def test_same_seed_same_bytes(tmp_path: Path) -> None:
    scene = _two_regions(tmp_path)
    a = initialize(scene, rng=np.random.default_rng(8))
    b = initialize(scene, rng=np.random.default_rng(8))
    c = initialize(scene, rng=np.random.default_rng(9))
    for name in ("x", "y", "cls", "colour", "region"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes()
    assert a.cls.tobytes() != c.cls.tobytes()


@pytest.mark.parametrize(
    ("regions", "match"),
    [
        ((_region(0, 200, 0, 70, method="poster"),), "'poster'"),
        ((_region(0, 200, 0, 70, tessellation="hexagons"),), "'hexagons'"),
        ((_region(0, 200, 0, 70, method="halftone"),), "needs an image"),
        ((_region(0, 200, 0, 70, method="halftone", image=Path("/no/such.png")),), r"such\.png"),
        ((_region(0, 201, 0, 70),), "not inside"),
        ((_region(0, 200, 0, 71),), "not inside"),
        ((_region(10, 10, 0, 70),), "not inside"),
        ((_region(0, 100, 0, 70), _region(99, 200, 0, 70)), "overlaps"),
        ((), "no regions"),
    ],
)
def test_bad_scene_raises(regions: tuple[Region, ...], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        initialize(_scene(*regions), rng=np.random.default_rng(0))


def _jittered(tmp_path: Path, jitter: float, seed: int = 0) -> tuple[Scene, GrainField]:
    scene = replace(_two_regions(tmp_path), grains=GrainClasses(jitter=jitter))
    return scene, initialize(scene, rng=np.random.default_rng(seed))


def test_a_grain_starts_across_its_pixel_at_random_inside_the_window(tmp_path: Path) -> None:
    """``grains.jitter`` 1: x is uniform across the pixel (held inside the window by the
    grain's radius), so the grains of a pixel column are not on one vertical line;
    ``jitter`` 0.5 keeps them within a quarter pixel of the centre."""
    scene, grains = _jittered(tmp_path, 1.0)
    r = np.asarray(scene.diameter_px())[grains.cls] / 2
    offset = grains.x - (np.floor(grains.x) + 0.5)
    inside = (grains.x > r + 1e-9) & (grains.x < scene.window.width - r - 1e-9)
    assert (np.abs(offset) <= 0.5).all()
    assert (grains.x >= r).all() and (grains.x <= scene.window.width - r).all()
    assert np.quantile(np.abs(offset[inside]), 0.9) > 0.4  # spread across the pixel
    assert np.unique(np.round(grains.x[np.floor(grains.x) == 50], 9)).size > 60  # 70 rows
    _, half = _jittered(tmp_path, 0.5)
    assert np.abs(half.x - (np.floor(half.x) + 0.5)).max() <= 0.25


def test_jitter_0_starts_every_grain_at_its_pixel_centre_and_draws_nothing(
    tmp_path: Path,
) -> None:
    """The same classes as with jitter (the draws come after the regions'), x at the
    centres; the same seed gives the same positions."""
    _, centred = _jittered(tmp_path, 0.0)
    _, moved = _jittered(tmp_path, 1.0)
    _, again = _jittered(tmp_path, 1.0)
    assert np.array_equal(centred.x - 0.5, np.floor(centred.x))
    assert np.array_equal(centred.cls, moved.cls)
    assert np.array_equal(moved.x, again.x)
    assert not np.array_equal(moved.x, _jittered(tmp_path, 1.0, seed=1)[1].x)


def test_a_walls_pixel_column_starts_spread_across_not_on_the_radius(tmp_path: Path) -> None:
    """A draw that would put a grain through a wall is mirrored at its radius: no grain of
    the wall's pixel columns starts at exactly ``x = r`` (held there, half of each would
    start on one vertical line and fall into a stack), and they stay inside the window."""
    scene, grains = _jittered(tmp_path, 1.0)
    r = np.asarray(scene.diameter_px())[grains.cls] / 2
    width = scene.window.width
    for column, wall in ((0, r), (width - 1, width - r)):
        mine = np.floor(grains.x) == column
        assert mine.sum() >= 40  # 70 rows at the left, 40 at the right
        assert not np.isclose(grains.x[mine], wall[mine]).any()
        assert np.unique(np.round(grains.x[mine], 9)).size == mine.sum()
    assert (grains.x >= r).all() and (grains.x <= width - r).all()
