"""Grain-to-cell assignment against a brute-force reference of the rule."""

from __future__ import annotations

import numpy as np
import pytest

from sandpic.grains import ShapeKind
from sandpic.segment import assign
from sandpic.segment.assign import assign_grains
from sandpic.segment.geometry import Shapes, shape_distance


def _reference(x: np.ndarray, y: np.ndarray, s: Shapes) -> np.ndarray:
    d = shape_distance(x[:, None], y[:, None], s.kind, s.cx, s.cy, s.a, s.b, s.angle)
    out = np.empty(x.size, np.int64)
    for g in range(x.size):
        inside = np.flatnonzero(d[g] <= 1.0)
        if inside.size:
            top = inside[s.cy[inside] == s.cy[inside].max()]
            out[g] = top.min()
        else:
            out[g] = int(np.argmin(d[g]))
    return out


def _mixed_shapes(seed: int) -> Shapes:
    rng = np.random.default_rng(seed)
    m = 40
    cy = rng.choice([10.0, 20.0, 30.0, 40.0], m)  # many equal centre heights: ties
    kind = rng.choice([ShapeKind.ELLIPSE, ShapeKind.RECT], m, p=[0.8, 0.2]).astype(np.uint8)
    a = rng.uniform(2, 15, m)
    angle = np.where(kind == ShapeKind.RECT, 0.0, rng.uniform(-np.pi, np.pi, m))
    return Shapes(kind, rng.uniform(-10, 70, m), cy, a, a * rng.uniform(0.2, 1, m), angle)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_matches_the_rule_on_grid_and_scattered_grains(seed: int) -> None:
    s = _mixed_shapes(seed)
    j, i = np.mgrid[0:50, 0:60]
    grid_x, grid_y = i.ravel() + 0.5, j.ravel() + 0.5
    got = assign_grains(grid_x, grid_y, s)
    assert got.dtype == np.int32
    np.testing.assert_array_equal(got, _reference(grid_x, grid_y, s))
    rng = np.random.default_rng(100 + seed)
    sx, sy = rng.uniform(-5, 65, 1500), rng.uniform(-5, 55, 1500)
    np.testing.assert_array_equal(assign_grains(sx, sy, s), _reference(sx, sy, s))


def test_lower_cell_takes_the_shared_grains() -> None:
    s = Shapes.ellipses([10.0, 10.0, 10.0], [10.0, 14.0, 14.0], 8.0, 6.0)
    x, y = np.array([10.0, 10.0, 10.0]), np.array([5.0, 12.0, 19.0])
    # grain at y=12 is in all three; cells 1 and 2 tie on cy, the lower index wins
    assert assign_grains(x, y, s).tolist() == [0, 1, 1]


def test_batching_does_not_change_the_result(monkeypatch: pytest.MonkeyPatch) -> None:
    s = _mixed_shapes(5)
    j, i = np.mgrid[0:50, 0:60]
    x, y = i.ravel() + 0.5, j.ravel() + 0.5
    whole = assign_grains(x, y, s)
    monkeypatch.setattr(assign, "PAIR_BUDGET", 97)
    monkeypatch.setattr(assign, "NEAREST_CHUNK", 13)
    np.testing.assert_array_equal(assign_grains(x, y, s), whole)


def test_edge_cases_and_errors() -> None:
    s = Shapes.ellipses(0.0, 0.0, 1.0, 1.0)
    assert assign_grains(np.zeros(0), np.zeros(0), s).shape == (0,)
    assert assign_grains([100.0], [100.0], s).tolist() == [0]
    with pytest.raises(ValueError, match="zero cells"):
        assign_grains([1.0], [1.0], Shapes.concat([]))
    with pytest.raises(ValueError, match="equal length"):
        assign_grains([1.0, 2.0], [1.0], s)
