"""The paper's layer classification (Sec. 8.1, Algorithm 2) on per-column height fields.

Heights are px above the window floor; column ``j`` spans ``[j, j + 1)``, so the paper's
``j = floor(x + 0.5)`` for pixel-centred columns is ``floor(x)`` here, with the column's
centre at ``j + 0.5``.

- dynamic -> static: speed below the threshold and slope angle
  ``|theta| = |theta1 + theta2| / 2 < alpha``, with
  ``theta1 = atan((H_s[j+1] - y) / (x_{j+1} - x))`` and
  ``theta2 = atan((y - H_s[j-1]) / (x - x_{j-1}))``; ``H_s[j]`` rises to ``y``.
  Algorithm 2 as printed compares the signed ``theta``: on a slope falling to the right
  ``theta`` is negative, so every slow grain there would turn static however steep the
  slope, and a pile would not be its own mirror image. The magnitude keeps the rule the same
  on both sides; in a pit or on a crest the two sides cancel and ``theta`` is near 0.
- static -> fixed: ``H_s[j] - H_f[j] > thickness`` and ``y < H_s[j] - thickness``;
  ``H_f[j]`` rises to ``y``.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from sandpic.physics.neighbours import each_grain, threads_for

__all__ = ["Envelope", "column_of", "fixed_mask", "raise_to", "slope_angle", "static_mask"]


def column_of(x: NDArray[np.float64], width: int) -> NDArray[np.int64]:
    """Pixel column of each x, clipped into the window."""
    return np.clip(np.floor(x), 0, width - 1).astype(np.int64)


def slope_angle(
    x: NDArray[np.float64], y: NDArray[np.float64], h_static: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Algorithm 2's slope angle at grains ``(x, y)`` (y = height) against ``H_s``, radians.

    Examples
    --------
    >>> import numpy as np
    >>> hs = np.array([0.0, 1.0, 2.0, 3.0])
    >>> float(np.degrees(slope_angle(np.array([1.5]), np.array([1.0]), hs))[0])
    45.0
    """
    width = h_static.shape[0]
    j = column_of(x, width)
    right, left = np.minimum(j + 1, width - 1), np.maximum(j - 1, 0)
    # At the walls the missing neighbour is the grain's own column mirrored: flat ground.
    hr = np.where(j + 1 < width, h_static[right], y)
    hl = np.where(j - 1 >= 0, h_static[left], y)
    theta1 = np.arctan((hr - y) / (j + 1.5 - x))
    theta2 = np.arctan((y - hl) / (x - (j - 0.5)))
    return 0.5 * (theta1 + theta2)


def static_mask(
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    speed: NDArray[np.float64],
    h_static: NDArray[np.float64],
    *,
    threshold: float,
    alpha: float,
) -> NDArray[np.bool_]:
    """Which dynamic grains join the static layer (Algorithm 2, lines 1-12), the slope's
    angle compared by its magnitude (module docstring)."""
    return (speed < threshold) & (np.abs(slope_angle(x, y, h_static)) < alpha)


def fixed_mask(
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    h_static: NDArray[np.float64],
    h_fixed: NDArray[np.float64],
    *,
    thickness: float,
) -> NDArray[np.bool_]:
    """Which static grains join the fixed layer (Algorithm 2, lines 13-21)."""
    j = column_of(x, h_static.shape[0])
    return (h_static[j] - h_fixed[j] > thickness) & (y < h_static[j] - thickness)


def raise_to(h: NDArray[np.float64], x: NDArray[np.float64], y: NDArray[np.float64]) -> None:
    """``h[j] = max(h[j], y)`` for every grain, in place (unbuffered, repeated columns ok)."""
    np.maximum.at(h, column_of(x, h.shape[0]), y)


class Envelope:
    """Upper envelope of the grains that left the solver: the highest point of any of
    their discs at knots ``1 / KNOTS_PER_PX`` px apart, and their centres' height at the
    first knot beyond each side. A polyline through the knots cuts into a disc's upper
    half by under 0.04 px (a 0.5 px disc spans two knots or more), and rises only within
    a knot of a disc: a grain beside the settled ones is not under it.

    Examples
    --------
    >>> import numpy as np
    >>> e = Envelope(2)
    >>> e.raise_over(np.array([1.0]), np.array([2.0]), np.array([0.5]))
    >>> e.heights.round(3).tolist()
    [0.0, 0.0, 2.0, 2.433, 2.5, 2.433, 2.0, 0.0, 0.0]
    >>> e.column_tops().round(3).tolist()
    [2.5, 2.5]
    """

    KNOTS_PER_PX = 4

    def __init__(self, width: int) -> None:
        self.width = width
        self.x = np.arange(width * self.KNOTS_PER_PX + 1) / self.KNOTS_PER_PX
        self.heights = np.zeros(self.x.shape[0])

    def copy(self) -> Envelope:
        other = Envelope.__new__(Envelope)
        other.width, other.x, other.heights = self.width, self.x, self.heights.copy()
        return other

    def raise_over(
        self, x: NDArray[np.float64], y: NDArray[np.float64], radius: NDArray[np.float64]
    ) -> None:
        """Raise the envelope over discs centred at ``(x, y)`` (y = height), in place.

        A disc reaches the knots within its radius and the next knot out on each side
        (there, at its centre's height: the polyline then falls beside the disc's equator,
        not across its lower half)."""
        _raise_over(self.heights, _f64(x), _f64(y), _f64(radius), self.KNOTS_PER_PX)

    def lowest_near(
        self, x: NDArray[np.float64], radius: NDArray[np.float64], value: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Per knot, the lowest ``value`` of the discs that reach it or a knot beside it
        (infinite where none do)."""
        k = self.KNOTS_PER_PX
        return _lowest_near(self.heights.shape[0], _f64(x), _f64(radius), _f64(value), k)

    def reaches_above(
        self,
        x: NDArray[np.float64],
        radius: NDArray[np.float64],
        value: NDArray[np.float64],
        per_knot: NDArray[np.float64],
    ) -> NDArray[np.bool_]:
        """Which discs reach a knot whose ``per_knot`` their ``value`` exceeds (disc by disc,
        on every thread from ``neighbours.PARALLEL_IN_LOOP`` discs: :meth:`Pile.settle`
        calls it in a loop)."""
        k = self.KNOTS_PER_PX
        with threads_for(x.shape[0], in_loop=True):
            return _reaches_above(_f64(x), _f64(radius), _f64(value), _f64(per_knot), k)

    def beneath(
        self,
        x: NDArray[np.float64],
        radius: NDArray[np.float64],
        height: NDArray[np.float64],
        *,
        unless: NDArray[np.bool_],
        raised_from: Envelope | None = None,
    ) -> NDArray[np.bool_]:
        """Which grains, ``unless`` one, have their centre under the polyline at ``x`` or
        half a radius to either side (disc by disc, on every thread from
        ``neighbours.PARALLEL_IN_LOOP`` grains: :meth:`Pile.settle` calls it in a loop).

        With ``raised_from``, an envelope this one was raised from, only the grains whose
        three points fall beside a knot that the raising changed are looked at: the rest are
        beneath this envelope exactly when they are beneath that one, which ``unless`` must
        then hold.

        Examples
        --------
        >>> import numpy as np
        >>> e = Envelope(4)
        >>> e.raise_over(np.array([2.0]), np.array([1.0]), np.array([0.5]))
        >>> x, r, h = np.array([1.0, 2.0, 2.4]), np.full(3, 0.5), np.array([1.2, 1.2, 1.2])
        >>> e.beneath(x, r, h, unless=np.zeros(3, bool)).tolist()
        [False, True, True]
        """
        k, heights = self.KNOTS_PER_PX, self.heights
        before = heights if raised_from is None else raised_from.heights
        changed_only = raised_from is not None
        with threads_for(x.shape[0], in_loop=True):
            return _beneath(
                _f64(x), _f64(radius), _f64(height), heights, before, unless, changed_only, k
            )

    def at(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Height of the polyline through the knots at each ``x`` (``np.interp`` to the
        bit, found by index: the knots are evenly spaced)."""
        return _polyline_at(_f64(x), self.heights, self.KNOTS_PER_PX)

    def column_tops(self) -> NDArray[np.float64]:
        """Highest knot over each pixel column (its two edges included)."""
        k = self.KNOTS_PER_PX
        inner = self.heights[:-1].reshape(self.width, k).max(axis=1)
        return np.maximum(inner, self.heights[k::k])


@numba.njit(cache=True, inline="always")
def _height_at(xi: float, heights: NDArray[np.float64], per_px: int) -> float:
    """``np.interp(xi, arange(len(heights)) / per_px, heights)`` with the same arithmetic:
    the knot left of ``xi`` is ``floor(xi * per_px)`` (exact: ``per_px`` is a power of
    two)."""
    last = heights.shape[0] - 1
    end = last / per_px
    if xi > end or xi == end:
        return heights[last]
    if xi < 0.0:
        return heights[0]
    j = math.floor(xi * per_px)
    left = j / per_px
    if left == xi:
        return heights[j]
    slope = (heights[j + 1] - heights[j]) / ((j + 1) / per_px - left)
    return slope * (xi - left) + heights[j]


@numba.njit(cache=True)
def _polyline_at(
    x: NDArray[np.float64], heights: NDArray[np.float64], per_px: int
) -> NDArray[np.float64]:  # pragma: no cover - compiled
    """:func:`_height_at` at every ``x``."""
    out = np.empty(x.shape[0])
    for i in range(x.shape[0]):
        out[i] = _height_at(x[i], heights, per_px)
    return out


@numba.njit(cache=True, inline="always")
def _knot_of(xi: float, count: int, per_px: int) -> int:
    """The knot left of ``xi``, clipped into the ``count`` knots."""
    return min(max(math.floor(xi * per_px), 0), count - 1)


@each_grain
def _beneath(
    x: NDArray[np.float64],
    radius: NDArray[np.float64],
    height: NDArray[np.float64],
    heights: NDArray[np.float64],
    before: NDArray[np.float64],
    unless: NDArray[np.bool_],
    changed_only: bool,
    per_px: int,
) -> NDArray[np.bool_]:  # pragma: no cover - compiled
    """:meth:`Envelope.beneath` of the polyline through ``heights``: with ``changed_only``,
    only the grains whose points fall beside a knot that differs from ``before``."""
    count = heights.shape[0]
    changed_before = np.zeros(count + 1, np.int64)  # knots changed left of each knot
    for k in range(count):
        changed_before[k + 1] = changed_before[k] + (heights[k] != before[k])
    out = np.zeros(x.shape[0], np.bool_)
    for i in numba.prange(x.shape[0]):
        if unless[i]:
            continue
        left, right = x[i] - radius[i] / 2, x[i] + radius[i] / 2
        first = _knot_of(left, count, per_px)
        last = min(_knot_of(right, count, per_px) + 1, count - 1)
        if changed_only and changed_before[last + 1] == changed_before[first]:
            continue
        sides = max(_height_at(left, heights, per_px), _height_at(right, heights, per_px))
        out[i] = height[i] < max(sides, _height_at(x[i], heights, per_px))
    return out


def _f64(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """``a`` as the contiguous float64 array the kernels are compiled for."""
    return np.ascontiguousarray(a, np.float64)


@numba.njit(cache=True, inline="always")
def _knots_reached(x: float, radius: float, per_px: int, count: int) -> tuple[int, int]:
    """The knots ``[first, stop)`` of ``count`` that a disc reaches
    (:meth:`Envelope.raise_over`)."""
    reach_out = radius + 1.0 / per_px
    first = math.floor((x - reach_out) * per_px) + 1
    end = x + reach_out
    stop = first
    while stop / per_px < end:
        stop += 1
    return max(first, 0), min(stop, count)


@numba.njit(cache=True)
def _raise_over(
    heights: NDArray[np.float64],
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    radius: NDArray[np.float64],
    per_px: int,
) -> None:  # pragma: no cover - compiled
    for i in range(x.shape[0]):
        first, stop = _knots_reached(x[i], radius[i], per_px, heights.shape[0])
        for knot in range(first, stop):
            dx = knot / per_px - x[i]
            lift = y[i] + math.sqrt(max(radius[i] ** 2 - dx**2, 0.0))
            heights[knot] = max(heights[knot], lift)


@numba.njit(cache=True)
def _lowest_near(
    count: int,
    x: NDArray[np.float64],
    radius: NDArray[np.float64],
    value: NDArray[np.float64],
    per_px: int,
) -> NDArray[np.float64]:  # pragma: no cover - compiled
    lowest = np.full(count, np.inf)
    for i in range(x.shape[0]):
        first, stop = _knots_reached(x[i], radius[i], per_px, count)
        if first >= stop:
            continue
        for knot in range(max(first - 1, 0), min(stop + 1, count)):
            lowest[knot] = min(lowest[knot], value[i])
    return lowest


@each_grain
def _reaches_above(
    x: NDArray[np.float64],
    radius: NDArray[np.float64],
    value: NDArray[np.float64],
    per_knot: NDArray[np.float64],
    per_px: int,
) -> NDArray[np.bool_]:  # pragma: no cover - compiled
    """:meth:`Envelope.reaches_above`, disc by disc over ``numba.prange``; a disc that
    reaches no knot with a finite ``per_knot`` exceeds none (found by a count of them)."""
    count = per_knot.shape[0]
    finite_before = np.zeros(count + 1, np.int64)  # finite knots left of each knot
    for k in range(count):
        finite_before[k + 1] = finite_before[k] + (per_knot[k] < np.inf)
    above = np.zeros(x.shape[0], np.bool_)
    for i in numba.prange(x.shape[0]):
        first, stop = _knots_reached(x[i], radius[i], per_px, count)
        if first >= stop or finite_before[stop] == finite_before[first]:
            continue
        for knot in range(first, stop):
            if value[i] > per_knot[knot]:
                above[i] = True
                break
    return above
