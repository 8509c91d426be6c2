"""Ellipse and rectangle helpers: the rotation convention and exact formulas."""

from __future__ import annotations

import numpy as np
import pytest

from sandpic.grains import ShapeKind
from sandpic.segment.geometry import (
    Shapes,
    ellipse_distance,
    ellipse_point,
    ellipse_tangent,
    half_extents,
    lowest_point,
    outline,
    rect_distance,
    shape_distance,
)


def _random_ellipses(n: int, seed: int = 0) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    cx, cy = rng.uniform(-50, 50, (2, n))
    a = rng.uniform(1, 40, n)
    b = a * rng.uniform(0.1, 1.0, n)
    angle = rng.uniform(-np.pi, np.pi, n)
    theta = rng.uniform(-np.pi, np.pi, n)
    return cx, cy, a, b, angle, theta


def test_points_at_any_parameter_lie_on_the_ellipse() -> None:
    cx, cy, a, b, angle, theta = _random_ellipses(500)
    px, py = ellipse_point(cx, cy, a, b, angle, theta)
    np.testing.assert_allclose(ellipse_distance(px, py, cx, cy, a, b, angle), 1.0, rtol=1e-12)
    inner = ellipse_distance(cx + 0.5 * (px - cx), cy + 0.5 * (py - cy), cx, cy, a, b, angle)
    np.testing.assert_allclose(inner, 0.25, rtol=1e-12)


def test_positive_angle_turns_the_major_axis_clockwise_on_screen() -> None:
    # y points down: angle pi/6 tilts the major axis towards +y (down-right on screen)
    phi = np.pi / 6
    end = (10 + 4 * np.cos(phi), 20 + 4 * np.sin(phi))
    assert float(ellipse_distance(*end, 10, 20, 4, 1, phi)) == pytest.approx(1.0)
    assert float(ellipse_distance(*end, 10, 20, 4, 1, -phi)) > 4.0
    top = ellipse_point(0.0, 0.0, 4.0, 2.0, 0.0, -np.pi / 2)
    assert [float(v) for v in top] == pytest.approx([0.0, -2.0])


def test_tangent_is_the_derivative_of_the_point() -> None:
    cx, cy, a, b, angle, theta = _random_ellipses(200, seed=1)
    h = 1e-6
    x1, y1 = ellipse_point(cx, cy, a, b, angle, theta + h)
    x0, y0 = ellipse_point(cx, cy, a, b, angle, theta - h)
    tx, ty = ellipse_tangent(a, b, angle, theta)
    np.testing.assert_allclose((x1 - x0) / (2 * h), tx, atol=1e-5 * a.max())
    np.testing.assert_allclose((y1 - y0) / (2 * h), ty, atol=1e-5 * a.max())


def test_lowest_point_and_extents_match_a_dense_outline() -> None:
    cx, cy, a, b, angle, _ = _random_ellipses(50, seed=2)
    hx, hy = half_extents(a, b, angle)
    low = lowest_point(cy, a, b, angle)
    for k in range(50):
        poly = outline(cx[k], cy[k], a[k], b[k], angle[k], k=20000)
        assert poly.shape == (20000, 2)
        assert poly[:, 1].max() == pytest.approx(low[k], abs=1e-6 * a[k])
        assert poly[:, 1].max() - cy[k] == pytest.approx(hy[k], abs=1e-6 * a[k])
        assert poly[:, 0].max() - cx[k] == pytest.approx(hx[k], abs=1e-6 * a[k])
    np.testing.assert_allclose(
        low, cy + np.sqrt(a**2 * np.sin(angle) ** 2 + b**2 * np.cos(angle) ** 2)
    )


def test_rectangles_use_the_chebyshev_distance() -> None:
    assert float(rect_distance(13.0, 11.0, 10.0, 10.0, 3.0, 2.0)) == 1.0
    assert float(rect_distance(11.0, 11.5, 10.0, 10.0, 4.0, 1.0)) == 2.25
    d = shape_distance(
        np.array([13.0, 13.0]),
        12.0,
        np.array([ShapeKind.RECT, ShapeKind.ELLIPSE]),
        10.0,
        10.0,
        3.0,
        2.0,
        0.0,
    )
    assert d.tolist() == [1.0, 2.0]
    corners = outline(10, 10, 3, 2, kind=ShapeKind.RECT)
    assert corners.tolist() == [[7, 8], [13, 8], [13, 12], [7, 12]]


def test_outline_and_shapes_reject_bad_input() -> None:
    with pytest.raises(ValueError, match="k >= 3"):
        outline(0, 0, 1, 1, k=2)
    with pytest.raises(ValueError, match="shape"):
        Shapes(np.zeros(2, np.uint8), *(np.zeros(2),) * 4, np.zeros(3))


def test_shapes_concat_keeps_order_and_kinds() -> None:
    s = Shapes.concat(
        [Shapes.ellipses([1.0, 2.0], 0.0, 3.0, 1.0), Shapes.rects(5.0, 6.0, 7.0, 8.0)]
    )
    assert len(s) == 3
    assert s.kind.tolist() == [ShapeKind.ELLIPSE, ShapeKind.ELLIPSE, ShapeKind.RECT]
    assert s.cx.tolist() == [1.0, 2.0, 5.0] and s.b.tolist() == [1.0, 1.0, 8.0]
    assert len(Shapes.concat([])) == 0
