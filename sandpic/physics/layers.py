"""The paper's layer classification (Sec. 8.1, Algorithm 2) on per-column height fields.

Heights are px above the window floor; column ``j`` spans ``[j, j + 1)``, so the paper's
``j = floor(x + 0.5)`` for pixel-centred columns is ``floor(x)`` here, with the column's
centre at ``j + 0.5``.

- dynamic -> static: speed below the threshold and slope angle
  ``theta = (theta1 + theta2) / 2 < alpha``, with ``theta1 = atan((H_s[j+1] - y) / (x_{j+1} - x))``
  and ``theta2 = atan((y - H_s[j-1]) / (x - x_{j-1}))``; ``H_s[j]`` rises to ``y``.
- static -> fixed: ``H_s[j] - H_f[j] > thickness`` and ``y < H_s[j] - thickness``;
  ``H_f[j]`` rises to ``y``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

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
    """Which dynamic grains join the static layer (Algorithm 2, lines 1-12)."""
    return (speed < threshold) & (slope_angle(x, y, h_static) < alpha)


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

    def knots_of(
        self, x: NDArray[np.float64], radius: NDArray[np.float64]
    ) -> list[tuple[NDArray[np.int64], NDArray[np.bool_]]]:
        """For each offset, the knot of every disc at that offset from its first knot,
        and which discs reach it: a disc reaches the knots within its radius and the
        next knot out on each side (there, at its centre's height: the polyline then
        falls beside the disc's equator, not across its lower half)."""
        k = self.KNOTS_PER_PX
        reach_out = radius + 1.0 / k
        first = np.floor((x - reach_out) * k).astype(np.int64) + 1
        spans = int(np.ceil(2.0 * float(reach_out.max()) * k)) + 1 if radius.size else 0
        out = []
        for offset in range(spans):
            knot = first + offset
            reach = (knot / k < x + reach_out) & (knot >= 0) & (knot < self.x.shape[0])
            out.append((np.clip(knot, 0, self.x.shape[0] - 1), reach))
        return out

    def raise_over(
        self, x: NDArray[np.float64], y: NDArray[np.float64], radius: NDArray[np.float64]
    ) -> None:
        """Raise the envelope over discs centred at ``(x, y)`` (y = height), in place."""
        for knot, reach in self.knots_of(x, radius):
            dx = self.x[knot[reach]] - x[reach]
            lift = y[reach] + np.sqrt(np.maximum(radius[reach] ** 2 - dx**2, 0.0))
            np.maximum.at(self.heights, knot[reach], lift)

    def at(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Height of the polyline through the knots at each ``x``."""
        return np.interp(x, self.x, self.heights)

    def column_tops(self) -> NDArray[np.float64]:
        """Highest knot over each pixel column (its two edges included)."""
        k = self.KNOTS_PER_PX
        inner = self.heights[:-1].reshape(self.width, k).max(axis=1)
        return np.maximum(inner, self.heights[k::k])
