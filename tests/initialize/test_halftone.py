import numpy as np
import pytest
from PIL import Image

from sandpic.initialize.halftone import halftone, load_gray

H, W = 350, 1000  # the paper's initialization region


def _images() -> dict[str, np.ndarray]:
    y, x = np.mgrid[0:H, 0:W]
    return {
        "ramp_x": np.broadcast_to(np.linspace(0, 255, W), (H, W)).astype(np.uint8),
        "ramp_y": np.broadcast_to(np.linspace(0, 255, H)[:, None], (H, W)).astype(np.uint8),
        "noise": np.random.default_rng(7).integers(0, 256, (H, W), dtype=np.uint8),
        "mid_grey": np.full((H, W), 128, dtype=np.uint8),
        "smooth": (127.5 + 127.5 * np.sin(x / 70) * np.cos(y / 40)).astype(np.uint8),
    }


def _grey(level: np.ndarray, levels: int) -> np.ndarray:
    return level.astype(np.float64) * (255 / (levels - 1))


@pytest.mark.parametrize("name", list(_images()))
def test_mean_grey_preserved(name: str) -> None:
    gray = _images()[name]
    # Measured |error| <= 0.1 on these; Pillow's integer error arithmetic allows ~1 in general.
    assert _grey(halftone(gray), 4).mean() == pytest.approx(gray.mean(), abs=0.5)


def test_mean_grey_preserved_for_every_constant() -> None:
    h, w, levels = 120, 200, 4
    half_step = 255 / (levels - 1) / 2
    # Truncating the diffused error to integers loses < 1 grey level per pixel; error
    # leaving through the right and bottom edges is at most a quantization error
    # (half a step, plus 4 for Pillow's 6-bit colour lookup) per edge pixel.
    bound = 1 + (half_step + 4) * (h + w) / (h * w)
    for value in range(256):
        level = halftone(np.full((h, w), value, dtype=np.uint8), levels=levels)
        assert abs(_grey(level, levels).mean() - value) < bound, value


def test_local_means_preserved() -> None:
    gray = _images()["smooth"][:336, :992]
    out = _grey(halftone(gray), 4)
    b = 16
    blocks = (gray.shape[0] // b, b, gray.shape[1] // b, b)
    diff = out.reshape(blocks).mean(axis=(1, 3)) - gray.reshape(blocks).mean(axis=(1, 3))
    # Error crossing a block's 4 b edge pixels, half a step each, spread over b * b pixels.
    assert np.abs(diff).max() < 4 * b * (255 / 3 / 2) / b**2 + 1


@pytest.mark.parametrize("levels", [2, 4, 6, 16])
def test_only_levels_values_and_shape(levels: int) -> None:
    gray = _images()["ramp_x"][:50]
    out = halftone(gray, levels=levels)
    assert out.shape == gray.shape
    assert out.dtype == np.uint8
    assert np.unique(out).tolist() == list(range(levels))


def test_black_and_white_are_extreme_levels() -> None:
    assert (halftone(np.zeros((30, 40), dtype=np.uint8)) == 0).all()
    assert (halftone(np.full((30, 40), 255, dtype=np.uint8), levels=6) == 5).all()


def test_darker_picture_gives_lower_levels() -> None:
    means = [halftone(np.full((40, 60), v, dtype=np.uint8)).mean() for v in range(0, 256, 15)]
    assert np.all(np.diff(means) > 0)


@pytest.mark.parametrize(
    ("gray", "levels"),
    [
        (np.zeros((3, 4, 3), dtype=np.uint8), 4),
        (np.zeros((3, 4), dtype=np.float64), 4),
        (np.zeros((0, 4), dtype=np.uint8), 4),
        (np.zeros((3, 4), dtype=np.uint8), 1),
        (np.zeros((3, 4), dtype=np.uint8), 257),
    ],
)
def test_bad_input_raises(gray: np.ndarray, levels: int) -> None:
    with pytest.raises(ValueError):
        halftone(gray, levels=levels)


def test_load_gray_converts_and_resizes(tmp_path) -> None:
    rgb = np.zeros((20, 30, 3), dtype=np.uint8)
    rgb[:, 15:] = (255, 0, 0)
    path = tmp_path / "half_red.png"
    Image.fromarray(rgb).save(path)

    same = load_gray(path, size=(30, 20))
    assert same.shape == (20, 30) and same.dtype == np.uint8
    assert (same[:, :15] == 0).all()
    assert (same[:, 15:] == 76).all()  # ITU-R 601 luma of pure red: 0.299 * 255

    resized = load_gray(path, size=(60, 10))
    assert resized.shape == (10, 60)
    assert (resized[:, :25] == 0).all() and (resized[:, 35:] == 76).all()


def test_load_gray_unreadable_raises_value_error(tmp_path) -> None:
    missing = tmp_path / "missing.png"
    with pytest.raises(ValueError, match=r"missing\.png"):
        load_gray(missing, size=(10, 10))
    junk = tmp_path / "junk.png"
    junk.write_text("not a picture")
    with pytest.raises(ValueError, match=r"junk\.png"):
        load_gray(junk, size=(10, 10))
    Image.new("L", (4, 4)).save(tmp_path / "ok.png")
    with pytest.raises(ValueError, match="positive"):
        load_gray(tmp_path / "ok.png", size=(0, 4))
