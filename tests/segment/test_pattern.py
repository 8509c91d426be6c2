"""Regular pattern rows (Sec. 10, Fig. 18)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from sandpic.grains import ShapeKind
from sandpic.scene import Initialization, PatternRow, Region, Segmentation
from sandpic.segment.assign import assign_grains
from sandpic.segment.geometry import Shapes
from sandpic.segment.pattern import pattern_shapes

ROWS = (PatternRow((20.0, 12.0), (0.6, 0.8)), PatternRow((9.0, 15.0), (0.3, 0.9)))
SEG = Segmentation(method="pattern", rows=ROWS)
REGION = Region(0, 200, 0, 70, Initialization(), SEG)


def _b(row: PatternRow) -> np.ndarray:
    return np.array(row.semi_major) * np.sqrt(1 - np.square(row.eccentricity))


def _rows(s: Shapes) -> list[np.ndarray]:
    """Indices of each row's ellipses, bottom row first (rows share one centre y)."""
    ell = np.flatnonzero(s.kind == ShapeKind.ELLIPSE)
    ys = sorted(set(s.cy[ell].tolist()), reverse=True)
    return [ell[s.cy[ell] == y] for y in ys]


def test_rows_repeat_the_two_ellipse_unit_along_x() -> None:
    s = pattern_shapes(REGION, SEG)
    rows = _rows(s)
    assert len(rows) >= 3
    bottom = 70.0
    for k, idx in enumerate(rows):
        row = ROWS[k % 2]
        a, b = np.array(row.semi_major), _b(row)
        height = 2 * b.max()
        np.testing.assert_allclose(s.cy[idx], bottom - height / 2)
        # sizes alternate a1, a2, a1, ... from the left edge, ellipses touching
        np.testing.assert_array_equal(s.a[idx], a[np.arange(idx.size) % 2])
        np.testing.assert_allclose(s.b[idx], b[np.arange(idx.size) % 2])
        left, right = s.cx[idx] - s.a[idx], s.cx[idx] + s.a[idx]
        assert left[0] == 0.0
        np.testing.assert_allclose(left[1:], right[:-1])
        # the row reaches past the right edge, and no ellipse starts beyond it
        assert right[-1] >= 200 and left[-1] < 200
        assert (s.angle[idx] == 0).all()
        bottom -= height
    assert bottom <= 0 < bottom + 2 * _b(ROWS[(len(rows) - 1) % 2]).max()
    assert (s.kind == ShapeKind.ELLIPSE).all()


@pytest.mark.parametrize("separator", [2.0, 5.0])
def test_separators_lie_between_rows_iff_separator_is_positive(separator: float) -> None:
    seg = replace(SEG, separator=separator)
    s = pattern_shapes(REGION, seg)
    rects = np.flatnonzero(s.kind == ShapeKind.RECT)
    rows = _rows(s)
    assert rects.size == len(rows) - 1
    np.testing.assert_allclose(s.a[rects], 100.0)
    np.testing.assert_allclose(s.cx[rects], 100.0)
    np.testing.assert_allclose(s.b[rects], separator / 2)
    for k, r in enumerate(rects):
        below, above = rows[k], rows[k + 1]
        top_below = s.cy[below[0]] - 2 * _b(ROWS[k % 2]).max() / 2
        bottom_above = s.cy[above[0]] + 2 * _b(ROWS[(k + 1) % 2]).max() / 2
        assert s.cy[r] + s.b[r] == pytest.approx(top_below)
        assert s.cy[r] - s.b[r] == pytest.approx(bottom_above)
        # cells are listed bottom-up: row k, then its separator, then row k + 1
        assert below.max() < r < above.min()
    plain = pattern_shapes(REGION, replace(SEG, separator=0.0))
    assert not (plain.kind == ShapeKind.RECT).any()


def test_region_offsets_and_single_row_patterns() -> None:
    seg = Segmentation(method="pattern", rows=(PatternRow((10.0, 10.0), (0.0, 0.0)),))
    s = pattern_shapes(Region(30, 95, 10, 50, Initialization(), seg), seg)
    # circles of radius 10 in rows of height 20: rows at y 40 and 20, x 40, 60, 80, 100
    assert sorted(set(s.cy.tolist())) == [20.0, 40.0]
    assert s.cx[s.cy == 40].tolist() == [40.0, 60.0, 80.0, 100.0]


def test_every_grain_gets_a_cell_of_the_pattern() -> None:
    s = pattern_shapes(REGION, replace(SEG, separator=3.0))
    j, i = np.mgrid[0:70, 0:200]
    cell = assign_grains(i.ravel() + 0.5, j.ravel() + 0.5, s)
    assert cell.min() >= 0 and cell.max() < len(s)
    rects = np.flatnonzero(s.kind == ShapeKind.RECT)
    assert np.isin(rects, cell).all()  # every separator holds grains


@pytest.mark.parametrize(
    ("seg", "message"),
    [
        (replace(SEG, rows=()), "at least one row"),
        (replace(SEG, separator=-1.0), "separator"),
        (replace(SEG, rows=(PatternRow((0.0, 5.0), (0.5, 0.5)),)), "semi_major"),
        (replace(SEG, rows=(PatternRow((5.0, 5.0), (0.5, 1.0)),)), "eccentricity"),
    ],
)
def test_bad_patterns_raise(seg: Segmentation, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        pattern_shapes(REGION, seg)
