"""Random ellipse cover: full coverage, parameter ranges, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from sandpic.segment.ellipses import cover_ellipses
from sandpic.segment.geometry import Shapes, ellipse_distance

RECT = (0, 200, 0, 70)


def _pixel_centres(x0: int, x1: int, y0: int, y1: int) -> tuple[np.ndarray, np.ndarray]:
    j, i = np.mgrid[y0:y1, x0:x1]
    return i.ravel() + 0.5, j.ravel() + 0.5


def _covered(s: Shapes, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    d = ellipse_distance(x[:, None], y[:, None], s.cx, s.cy, s.a, s.b, s.angle)
    return (d <= 1.0).any(axis=1)


@pytest.mark.parametrize(
    ("rect", "semi_major"),
    [(RECT, (10.0, 20.0)), (RECT, (60.0, 140.0)), ((37, 91, 13, 40), (3.0, 5.0))],
)
def test_every_pixel_centre_is_covered(
    rect: tuple[int, int, int, int], semi_major: tuple[float, float]
) -> None:
    s = cover_ellipses(*rect, semi_major=semi_major, eccentricity=(0.45, 0.65), rng=3)
    assert _covered(s, *_pixel_centres(*rect)).all()


def test_semi_axes_and_eccentricities_in_range_and_axis_aligned() -> None:
    s = cover_ellipses(*RECT, semi_major=(10.0, 20.0), eccentricity=(0.45, 0.65), rng=4)
    assert len(s) > 50
    assert ((s.a >= 10) & (s.a <= 20)).all()
    e = np.sqrt(1 - (s.b / s.a) ** 2)
    assert ((e >= 0.45 - 1e-12) & (e <= 0.65 + 1e-12)).all()
    assert (s.angle == 0).all() and (s.kind == 0).all()
    # uniform draws: the mean semi-major axis is near 15 (sd of the mean < 0.4 here)
    assert abs(s.a.mean() - 15.0) < 1.5
    assert abs(e.mean() - 0.55) < 0.03


def test_centres_are_pixel_centres_of_the_rectangle_and_distinct() -> None:
    x0, x1, y0, y1 = 37, 91, 13, 40
    s = cover_ellipses(x0, x1, y0, y1, semi_major=(4.0, 6.0), eccentricity=(0.5, 0.6), rng=5)
    assert ((s.cx > x0) & (s.cx < x1) & (s.cy > y0) & (s.cy < y1)).all()
    assert (s.cx % 1 == 0.5).all() and (s.cy % 1 == 0.5).all()
    assert len({(float(x), float(y)) for x, y in zip(s.cx, s.cy, strict=True)}) == len(s)
    # each centre was uncovered when it was drawn: no earlier ellipse contains it
    for k in range(1, len(s)):
        earlier = ellipse_distance(s.cx[k], s.cy[k], s.cx[:k], s.cy[:k], s.a[:k], s.b[:k])
        assert (earlier > 1.0).all()


def test_same_seed_same_cover_other_seed_other_cover() -> None:
    def cover(seed: int) -> Shapes:
        rng = np.random.default_rng(seed)
        return cover_ellipses(*RECT, semi_major=(10.0, 20.0), eccentricity=(0.45, 0.65), rng=rng)

    a, b, c = cover(9), cover(9), cover(10)
    for name in ("cx", "cy", "a", "b"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes()
    assert len(a) != len(c) or not np.array_equal(a.cx, c.cx)


def test_placed_shapes_count_as_coverage() -> None:
    everything = Shapes.rects(100.0, 35.0, 100.0, 35.0)
    none = cover_ellipses(
        *RECT, semi_major=(10.0, 20.0), eccentricity=(0.5, 0.6), rng=1, placed=everything
    )
    assert len(none) == 0
    left = Shapes.rects(50.0, 35.0, 50.0, 35.0)  # covers x < 100
    right = cover_ellipses(
        *RECT, semi_major=(10.0, 20.0), eccentricity=(0.5, 0.6), rng=1, placed=left
    )
    assert (right.cx > 100).all()
    x, y = _pixel_centres(*RECT)
    assert _covered(right, x[x > 100], y[x > 100]).all()
    tilted = Shapes.ellipses(100.0, 35.0, 60.0, 10.0, np.pi / 5)
    rest = cover_ellipses(
        *RECT, semi_major=(10.0, 20.0), eccentricity=(0.5, 0.6), rng=1, placed=tilted
    )
    inside = ellipse_distance(rest.cx, rest.cy, 100.0, 35.0, 60.0, 10.0, np.pi / 5) <= 1.0
    assert not inside.any()


@pytest.mark.parametrize(
    ("semi_major", "eccentricity"),
    [
        ((0.0, 5.0), (0.5, 0.6)),
        ((6.0, 5.0), (0.5, 0.6)),
        ((5.0, 6.0), (0.5, 1.0)),
        ((5.0, 6.0), (0.7, 0.6)),
    ],
)
def test_bad_ranges_raise(
    semi_major: tuple[float, float], eccentricity: tuple[float, float]
) -> None:
    with pytest.raises(ValueError):
        cover_ellipses(*RECT, semi_major=semi_major, eccentricity=eccentricity, rng=0)


def test_empty_rectangle_raises() -> None:
    with pytest.raises(ValueError, match="empty rectangle"):
        cover_ellipses(5, 5, 0, 10, semi_major=(1.0, 2.0), eccentricity=(0.1, 0.2), rng=0)
