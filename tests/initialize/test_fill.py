import numpy as np
import pytest
from scipy import stats

from sandpic.initialize.fill import fill_cells

N_CELLS, PER_CELL = 20_000, 25
LABELS = np.repeat(np.arange(N_CELLS, dtype=np.int32), PER_CELL).reshape(400, -1)
P_LEVEL = 1e-3  # fixed seeds: each check is deterministic, and would pass for 999 seeds in 1000


def _classes_per_cell(seed: int, weights=(3 / 8, 3 / 8, 1 / 8, 1 / 8)):
    """Dominant and other class of every cell: the draws for both come before the
    per-grain draws, so dominant=1 and dominant=0 runs with one seed reveal them."""
    main = fill_cells(LABELS, weights=weights, dominant=1.0, rng=seed)[0].reshape(N_CELLS, -1)
    other = fill_cells(LABELS, weights=weights, dominant=0.0, rng=seed)[0].reshape(N_CELLS, -1)
    assert (main == main[:, :1]).all() and (other == other[:, :1]).all()
    return main[:, 0], other[:, 0]


@pytest.mark.parametrize("weights", [(3 / 8, 3 / 8, 1 / 8, 1 / 8), (0.1, 0.2, 0.3, 0.4)])
def test_dominant_class_frequencies(weights) -> None:
    main, _ = _classes_per_cell(5, weights)
    counts = np.bincount(main, minlength=4)
    assert stats.chisquare(counts, N_CELLS * np.asarray(weights)).pvalue > P_LEVEL


def test_weights_are_relative() -> None:
    a = fill_cells(LABELS, weights=(3, 3, 1, 1), rng=9)[0]
    b = fill_cells(LABELS, weights=(3 / 8, 3 / 8, 1 / 8, 1 / 8), rng=9)[0]
    assert np.array_equal(a, b)


def test_other_class_uniform_among_the_other_three() -> None:
    main, other = _classes_per_cell(6)
    assert (other != main).all()
    assert other.max() <= 3
    for m in range(4):
        seen = np.bincount(other[main == m], minlength=4)
        assert seen[m] == 0
        rest = np.delete(seen, m)
        assert stats.chisquare(rest).pvalue > P_LEVEL


def test_per_grain_dominant_share() -> None:
    dominant = 0.8
    main, other = _classes_per_cell(7)
    cls, colour = fill_cells(LABELS, dominant=dominant, rng=7)
    per_cell = cls.reshape(N_CELLS, -1)
    is_main = per_cell == main[:, None]
    assert (is_main | (per_cell == other[:, None])).all()  # only Cm and Cn in a cell
    n = is_main.size
    assert abs(is_main.mean() - dominant) < 5 * np.sqrt(dominant * (1 - dominant) / n)
    # The share does not depend on the cell's dominant class.
    for m in range(4):
        share = is_main[main == m]
        assert abs(share.mean() - dominant) < 5 * np.sqrt(dominant * (1 - dominant) / share.size)
    assert np.array_equal(cls, colour) and cls is not colour


def test_shape_dtype_and_determinism() -> None:
    labels = np.arange(12, dtype=np.int32).reshape(3, 4) // 2
    a = fill_cells(labels, rng=np.random.default_rng(3))
    b = fill_cells(labels, rng=np.random.default_rng(3))
    for x in a:
        assert x.shape == (3, 4) and x.dtype == np.uint8
    assert a[0].tobytes() == b[0].tobytes() and a[1].tobytes() == b[1].tobytes()
    c = fill_cells(LABELS, rng=np.random.default_rng(4))[0]
    d = fill_cells(LABELS, rng=np.random.default_rng(5))[0]
    assert c.tobytes() != d.tobytes()


@pytest.mark.parametrize(
    "kwargs",
    [
        {"labels": np.zeros(5, dtype=np.int32)},
        {"labels": np.zeros((2, 2), dtype=np.float64)},
        {"labels": np.full((2, 2), -1, dtype=np.int32)},
        {"weights": (0.5, 0.5, 0.0)},
        {"weights": (0.5, 0.5, -0.1, 0.1)},
        {"weights": (0, 0, 0, 0)},
        {"dominant": 1.2},
    ],
)
def test_bad_input_raises(kwargs) -> None:
    labels = kwargs.pop("labels", np.zeros((2, 2), dtype=np.int32))
    with pytest.raises(ValueError):
        fill_cells(labels, rng=0, **kwargs)
