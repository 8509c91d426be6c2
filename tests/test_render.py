from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from sandpic.grains import Deposit, GrainField, Layer
from sandpic.render import render, resolve_path, save_png
from sandpic.scene import Rendering, Scene, Window

WIDTH, HEIGHT = 120, 80
BACKGROUND = (1, 2, 3)  # in no palette


def make_scene(**rendering) -> Scene:
    rendering.setdefault("background", BACKGROUND)
    return Scene(
        window=Window(width=WIDTH, height=HEIGHT, init_height=30), rendering=Rendering(**rendering)
    )


def make_pile(*, keep: float = 0.6, seed: int = 0) -> tuple[GrainField, Deposit]:
    """Grains on a random ``keep`` share of the pixels under a triangular surface."""
    rng = np.random.default_rng(seed)
    surface = np.maximum(5.0, 40.0 - 0.6 * np.abs(np.arange(WIDTH) - 60.0))
    rows, cols = np.mgrid[0:HEIGHT, 0:WIDTH]
    under = (HEIGHT - rows - 0.5) < surface[cols]
    chosen = under & (rng.random(under.shape) < keep)
    x = cols[chosen] + rng.random(chosen.sum())
    y = rows[chosen] + rng.random(chosen.sum())
    n = x.size
    colour = rng.integers(0, 4, n).astype(np.uint8)
    grains = GrainField(x.copy(), y.copy(), np.zeros(n, np.uint8), colour, np.zeros(n, np.int16))
    deposit = Deposit(
        x=x,
        y=y,
        layer=np.full(n, Layer.FIXED, np.uint8),
        release_index=rng.permutation(n).astype(np.int64),
        surface=surface,
        steps=1,
        body_steps=n,
        wall_time=0.0,
        model="test",
    )
    return grains, deposit


def below_surface(surface: np.ndarray) -> np.ndarray:
    rows = np.arange(HEIGHT)[:, None]
    return (HEIGHT - rows - 0.5) < surface[None, :]


def colours_of(picture: np.ndarray) -> set[tuple[int, ...]]:
    return {tuple(int(v) for v in c) for c in np.unique(picture.reshape(-1, 3), axis=0)}


def draw(scene, grains, deposit, seed=0):
    return render(scene, grains, deposit, rng=np.random.default_rng(seed))


def test_shape_dtype_and_colours_from_the_palette_or_background():
    scene = make_scene()
    grains, deposit = make_pile()
    picture = draw(scene, grains, deposit)
    assert picture.shape == (HEIGHT, WIDTH, 3) and picture.dtype == np.uint8
    assert colours_of(picture) <= set(scene.colours) | {BACKGROUND}


def test_no_holes_below_the_surface_and_background_above():
    scene = make_scene()
    grains, deposit = make_pile(keep=0.3)
    picture = draw(scene, grains, deposit)
    pile = below_surface(deposit.surface)
    is_background = (picture == BACKGROUND).all(axis=2)
    assert not is_background[pile].any()
    assert is_background[~pile].all()


def test_holes_take_the_colour_of_the_nearest_grain():
    scene = make_scene()
    # Two grains in a column of a flat 2-px pile: the empty pixel next to each copies it.
    x, y = np.array([10.5, 50.5]), np.array([HEIGHT - 0.5, HEIGHT - 0.5])
    grains = GrainField(
        x, y, np.zeros(2, np.uint8), np.array([0, 3], np.uint8), np.zeros(2, np.int16)
    )
    surface = np.full(WIDTH, 1.0)
    deposit = Deposit(x, y, np.full(2, 2, np.uint8), np.arange(2), surface, 1, 2, 0.0, "test")
    picture = draw(scene, grains, deposit)
    assert tuple(picture[HEIGHT - 1, 0]) == scene.colours[0]
    assert tuple(picture[HEIGHT - 1, 29]) == scene.colours[0]
    assert tuple(picture[HEIGHT - 1, 31]) == scene.colours[3]
    assert tuple(picture[HEIGHT - 1, WIDTH - 1]) == scene.colours[3]
    assert (picture[: HEIGHT - 1] == BACKGROUND).all()


def test_later_releases_paint_on_top():
    scene = make_scene()
    x, y = np.array([3.2, 3.7, 8.5]), np.array([HEIGHT - 0.4, HEIGHT - 0.6, HEIGHT - 0.5])
    grains = GrainField(
        x, y, np.zeros(3, np.uint8), np.array([1, 2, 0], np.uint8), np.zeros(3, np.int16)
    )
    for release, winner in (([0, 1, 2], 2), ([1, 0, 2], 1)):
        deposit = Deposit(
            x, y, np.full(3, 2, np.uint8), np.array(release), np.zeros(WIDTH), 1, 3, 0.0, "test"
        )
        assert tuple(draw(scene, grains, deposit)[HEIGHT - 1, 3]) == scene.colours[winner]


def test_grains_above_the_surface_still_count_as_pile():
    # A physics model's surface may lag behind its grains: the column under them is filled.
    scene = make_scene()
    grains, deposit = make_pile(keep=1.0)
    low = Deposit(**{**vars(deposit), "surface": np.zeros(WIDTH)})
    picture = draw(scene, grains, low)
    is_background = (picture == BACKGROUND).all(axis=2)
    np.testing.assert_array_equal(is_background, ~below_surface(deposit.surface))


def write_mask(path: Path, size=(WIDTH, HEIGHT)) -> Path:
    mask = np.full((size[1], size[0]), 255, np.uint8)
    mask[:, : size[0] // 2] = 0  # left half is a figure
    Image.fromarray(mask).save(path)
    return path


@pytest.mark.parametrize("size", [(WIDTH, HEIGHT), (WIDTH // 2, HEIGHT // 2)])
def test_figure_mask_draws_c1_and_c2_with_ratio_p(tmp_path, size):
    scene = make_scene(figure_mask=write_mask(tmp_path / "mask.png", size), figure_p=0.7)
    grains, deposit = make_pile(keep=0.8)
    grains = GrainField(
        grains.x, grains.y, grains.cls, np.full(len(grains), 3, np.uint8), grains.region
    )
    picture = draw(scene, grains, deposit)
    pile = below_surface(deposit.surface)
    left, right = pile.copy(), pile.copy()
    left[:, WIDTH // 2 :] = False
    right[:, : WIDTH // 2] = False
    figure = picture[left]
    c1 = (figure == scene.colours[0]).all(axis=1)
    c2 = (figure == scene.colours[1]).all(axis=1)
    assert (c1 | c2).all()
    k = figure.shape[0]
    assert abs(c1.mean() - 0.7) < 5 * np.sqrt(0.7 * 0.3 / k)
    assert (picture[right] == scene.colours[3]).all()


def test_same_seed_same_picture(tmp_path):
    scene = make_scene(figure_mask=write_mask(tmp_path / "mask.png"))
    grains, deposit = make_pile()
    np.testing.assert_array_equal(draw(scene, grains, deposit, 4), draw(scene, grains, deposit, 4))
    assert not np.array_equal(draw(scene, grains, deposit, 4), draw(scene, grains, deposit, 5))


def test_mirror_stacks_the_band_under_its_flip():
    grains, deposit = make_pile()
    plain = draw(make_scene(), grains, deposit)
    picture = draw(make_scene(mirror=True), grains, deposit)
    band = HEIGHT - int(np.flatnonzero(below_surface(deposit.surface).any(axis=1))[0])
    assert 2 * band <= HEIGHT
    np.testing.assert_array_equal(picture[HEIGHT - band :], plain[HEIGHT - band :])
    np.testing.assert_array_equal(
        picture[HEIGHT - 2 * band : HEIGHT - band], plain[HEIGHT - band :][::-1]
    )
    assert (picture[: HEIGHT - 2 * band] == BACKGROUND).all()


def test_mirror_crops_a_tall_band_at_the_top():
    scene = make_scene(mirror=True)
    grains, deposit = make_pile()
    tall = Deposit(**{**vars(deposit), "surface": np.full(WIDTH, 60.0)})
    picture = draw(scene, grains, tall)
    assert picture.shape == (HEIGHT, WIDTH, 3)
    plain = draw(make_scene(), grains, tall)
    # The band is rows 20..79; above it only 20 rows of its flip fit (the mirror of 20..39).
    np.testing.assert_array_equal(picture[20:], plain[20:])
    np.testing.assert_array_equal(picture[:20], plain[39:19:-1])


def gradient() -> np.ndarray:
    rows, cols = np.mgrid[0:HEIGHT, 0:WIDTH]
    return np.stack([rows * 3, cols * 2, (rows + cols) % 256], axis=2).astype(np.uint8)


def test_background_image_shows_above_the_pile(tmp_path):
    sky = gradient()
    Image.fromarray(sky).save(tmp_path / "sky.png")
    scene = Scene(
        window=Window(width=WIDTH, height=HEIGHT, init_height=30),
        rendering=Rendering(background_image=Path("sky.png")),
        source=tmp_path / "scene.toml",
    )
    grains, deposit = make_pile()
    picture = draw(scene, grains, deposit)
    above = ~below_surface(deposit.surface)
    np.testing.assert_array_equal(picture[above], sky[above])
    assert colours_of(picture[~above][None]) <= set(scene.colours)


def test_background_image_is_resized_to_the_window(tmp_path):
    Image.new("RGB", (30, 20), (200, 10, 10)).save(tmp_path / "red.png")
    scene = make_scene(background_image=tmp_path / "red.png")
    grains, deposit = make_pile()
    picture = draw(scene, grains, deposit)
    assert tuple(picture[0, 0]) == (200, 10, 10)


@pytest.mark.parametrize("key", ["background_image", "figure_mask"])
def test_unreadable_images_name_the_file(tmp_path, key):
    (tmp_path / "bad.png").write_text("not a picture")
    grains, deposit = make_pile()
    for name in ("bad.png", "missing.png"):
        scene = make_scene(**{key: tmp_path / name})
        with pytest.raises(ValueError, match=rf"{key}.*{name}"):
            draw(scene, grains, deposit)


def test_deposit_must_match_the_grains():
    grains, deposit = make_pile()
    short = Deposit(**{**vars(deposit), "surface": np.zeros(WIDTH - 1)})
    with pytest.raises(ValueError, match="surface"):
        draw(make_scene(), grains, short)


def test_resolve_path():
    scene = Scene(source=Path("/scenes/a/scene.toml"))
    assert resolve_path(scene, Path("img/sky.png")) == Path("/scenes/a/img/sky.png")
    assert resolve_path(scene, Path("/abs/sky.png")) == Path("/abs/sky.png")
    assert resolve_path(Scene(), Path("sky.png")) == Path("sky.png")


def test_save_png_round_trip_creates_folders(tmp_path):
    picture = gradient()
    target = save_png(picture, tmp_path / "a" / "b" / "out.png")
    assert target == tmp_path / "a" / "b" / "out.png"
    np.testing.assert_array_equal(np.asarray(Image.open(target)), picture)
    assert sorted(p.name for p in target.parent.iterdir()) == ["out.png"]


def test_failed_save_leaves_nothing(tmp_path):
    (tmp_path / "out.png").mkdir()  # cannot be replaced by a file
    with pytest.raises(OSError):
        save_png(gradient(), tmp_path / "out.png")
    assert [p.name for p in tmp_path.iterdir()] == ["out.png"]
    assert (tmp_path / "out.png").is_dir()
    with pytest.raises(ValueError, match="uint8"):
        save_png(gradient().astype(np.float64), tmp_path / "x.png")
    assert not (tmp_path / "x.png").exists()
