import numpy as np
import pytest

from sandpic.initialize.tessellate import rows, strips, uniform


def _boxes(labels: np.ndarray) -> np.ndarray:
    """Per cell (x0, x1, y0, y1), end exclusive, after checking the cells are numbered
    0..m-1 row by row from the top and each one is a full rectangle."""
    assert labels.dtype == np.int32
    flat = labels.ravel()
    values, first = np.unique(flat, return_index=True)
    assert values.tolist() == list(range(len(values)))  # no gaps
    assert np.all(np.diff(first) > 0)  # numbered in row-major order of first pixel
    y, x = np.divmod(np.arange(flat.size), labels.shape[1])
    m = len(values)
    x0, y0 = np.full(m, labels.size), np.full(m, labels.size)
    x1, y1 = np.zeros(m, dtype=int), np.zeros(m, dtype=int)
    np.minimum.at(x0, flat, x)
    np.minimum.at(y0, flat, y)
    np.maximum.at(x1, flat, x + 1)
    np.maximum.at(y1, flat, y + 1)
    assert np.array_equal(np.bincount(flat), (x1 - x0) * (y1 - y0))  # rectangles
    return np.stack([x0, x1, y0, y1], axis=1)


def _row_bands(boxes: np.ndarray) -> np.ndarray:
    """(y0, y1) of each row of cells, top to bottom."""
    return np.unique(boxes[:, 2:], axis=0)


def test_uniform_exact_grid() -> None:
    labels = uniform(100, 90, cell_width=30, cell_height=40)
    boxes = _boxes(labels)
    assert labels.shape == (100, 90)
    assert len(boxes) == 9
    assert boxes[:, 0].tolist() == [0, 30, 60] * 3
    assert boxes[:, 1].tolist() == [30, 60, 90] * 3
    assert boxes[:, 2].tolist() == [0] * 3 + [40] * 3 + [80] * 3
    assert boxes[:, 3].tolist() == [40] * 3 + [80] * 3 + [100] * 3  # last row clipped


def test_uniform_fractional_size_clips_last_cells() -> None:
    boxes = _boxes(uniform(35, 100, cell_width=12.5, cell_height=10))
    widths, heights = boxes[:, 1] - boxes[:, 0], boxes[:, 3] - boxes[:, 2]
    assert set(widths.tolist()) <= {12, 13}
    assert len(boxes) == 8 * 4
    assert heights.tolist() == [10] * 24 + [5] * 8


def test_rows_tile_the_region_with_growing_rows() -> None:
    height, width, top, bottom = 350, 1000, 8.0, 30.0
    boxes = _boxes(rows(height, width, cell_width=(30, 90), cell_height=(top, bottom), rng=1))
    bands = _row_bands(boxes)
    # Rows stack without gaps from the top to the bottom of the region.
    assert bands[0, 0] == 0 and bands[-1, 1] == height
    assert np.array_equal(bands[1:, 0], bands[:-1, 1])
    band_heights = np.diff(bands, axis=1).ravel()
    assert np.all(np.diff(band_heights) >= 0)  # non-decreasing top to bottom
    # As many rows as fit, heights linear from top to bottom, stretched by s >= 1 to fill
    # the region; pixel rounding moves a boundary by at most half a pixel.
    n_rows = int(2 * height // (top + bottom))
    stretch = height / (n_rows * (top + bottom) / 2)
    assert len(band_heights) == n_rows
    assert 1 <= stretch <= 1 / (1 - (top + bottom) / (2 * height))  # one row short at most
    assert np.all(np.abs(band_heights - np.linspace(top, bottom, n_rows) * stretch) <= 1)
    # Every row spans the full width.
    for y0, _ in bands:
        in_row = boxes[boxes[:, 2] == y0]
        assert in_row[0, 0] == 0 and in_row[-1, 1] == width
        assert np.array_equal(in_row[1:, 0], in_row[:-1, 1])


def test_rows_widths_uniform_in_range() -> None:
    low, high = 30.0, 90.0
    boxes = _boxes(rows(350, 1000, cell_width=(low, high), cell_height=(8, 30), rng=2))
    inner = boxes[boxes[:, 1] < 1000]  # the last cell of each row is clipped
    widths = inner[:, 1] - inner[:, 0]
    assert widths.min() >= low - 1 and widths.max() <= high + 1
    # Mean of a uniform width, to 5 standard errors (pixel rounding is unbiased).
    se = (high - low) / np.sqrt(12) / np.sqrt(len(widths))
    assert abs(widths.mean() - (low + high) / 2) < 5 * se + 0.5
    # Spread of a uniform: standard deviation (high - low) / sqrt(12) = 17.3, to 15 %.
    assert widths.std() == pytest.approx((high - low) / np.sqrt(12), rel=0.15)


def test_rows_constant_height_is_a_regular_grid_of_rows() -> None:
    bands = _row_bands(_boxes(rows(100, 200, cell_width=(20, 40), cell_height=(10, 10), rng=3)))
    assert np.diff(bands, axis=1).ravel().tolist() == [10] * 10


def test_strips_span_full_width_with_heights_in_range() -> None:
    height, width, low, high = 350, 300, 8.0, 30.0
    labels = strips(height, width, cell_height=(low, high), rng=4)
    boxes = _boxes(labels)
    assert np.all(boxes[:, 0] == 0) and np.all(boxes[:, 1] == width)
    assert np.array_equal(labels, np.repeat(labels[:, :1], width, axis=1))
    heights = boxes[:, 3] - boxes[:, 2]
    assert heights[:-1].min() >= low - 1 and heights[:-1].max() <= high + 1
    assert heights[-1] <= high + 1  # the last strip is clipped
    assert boxes[-1, 3] == height


@pytest.mark.parametrize(
    "make",
    [
        lambda rng: rows(120, 300, cell_width=(10, 50), cell_height=(5, 20), rng=rng),
        lambda rng: strips(120, 300, cell_height=(5, 20), rng=rng),
    ],
)
def test_same_seed_same_bytes(make) -> None:
    a = make(np.random.default_rng(11))
    b = make(np.random.default_rng(11))
    c = make(np.random.default_rng(12))
    assert a.tobytes() == b.tobytes()
    assert a.tobytes() != c.tobytes()


@pytest.mark.parametrize(
    "call",
    [
        lambda: uniform(10, 10, cell_width=0.5, cell_height=2),
        lambda: uniform(0, 10, cell_width=2, cell_height=2),
        lambda: rows(10, 10, cell_width=(5, 2), cell_height=(2, 3)),
        lambda: rows(10, 10, cell_width=(2, 5), cell_height=(0.5, 3)),
        lambda: strips(10, 10, cell_height=(0, 3)),
        lambda: strips(10, -1, cell_height=(2, 3)),
    ],
)
def test_bad_sizes_raise(call) -> None:
    with pytest.raises(ValueError):
        call()
