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

__all__ = ["column_of", "cover", "fixed_mask", "raise_to", "slope_angle", "static_mask"]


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


def cover(
    top: NDArray[np.float64],
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    radius: NDArray[np.float64],
) -> None:
    """Raise ``top[j]`` to the highest point of each disc (centre ``(x, y)``, y = height)
    over column ``j``, in every column the disc reaches, in place. A polyline over ``top``
    then stays above the discs, flanks included (a disc may reach into the next column).

    Examples
    --------
    >>> import numpy as np
    >>> top = np.zeros(4)
    >>> cover(top, np.array([1.8]), np.array([2.0]), np.array([0.5]))
    >>> top.round(3).tolist()
    [0.0, 2.5, 2.458, 0.0]
    """
    width = top.shape[0]
    base = np.floor(x).astype(np.int64)
    for shift in (-1, 0, 1):
        j = base + shift
        dx = np.clip(x, j, j + 1) - x
        reach = (np.abs(dx) < radius) & (j >= 0) & (j < width)
        lift = y[reach] + np.sqrt(radius[reach] ** 2 - dx[reach] ** 2)
        np.maximum.at(top, j[reach], lift)
