"""Random ellipse cover of a rectangle (Sec. 5.1).

Ellipses are axis-aligned (major axis horizontal, as in the paper's figures),
with semi-major axis ``a`` uniform in ``semi_major`` and eccentricity ``e``
uniform in ``eccentricity`` (``b = a * sqrt(1 - e**2)``). Each new ellipse is
centred on a pixel centre chosen uniformly among those still uncovered, until
every pixel centre of the rectangle lies in at least one ellipse. Ellipses may
reach beyond the rectangle, even beyond the window.

Coverage is tracked on a boolean mask of the rectangle's pixel centres; each
ellipse updates only its bounding-box slice. Uncovered pixels are drawn by
walking one random permutation of all pixels and skipping covered ones (the
first uncovered pixel of a uniform permutation is uniform among the uncovered),
scanned in vectorised chunks.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from sandpic.grains import ShapeKind
from sandpic.segment.geometry import Shapes, half_extents, shape_distance

__all__ = ["check_eccentricity", "check_ranges", "cover_ellipses"]

_ELLIPSE, _RECT = int(ShapeKind.ELLIPSE), int(ShapeKind.RECT)


def check_ranges(semi_major: tuple[float, float], eccentricity: tuple[float, float]) -> None:
    """Raise ValueError unless ``0 < lo <= hi`` for the semi-major axis range and
    :func:`check_eccentricity` holds."""
    lo, hi = semi_major
    if not (0 < lo <= hi and math.isfinite(hi)):
        raise ValueError(f"semi_major must satisfy 0 < lo <= hi, got {semi_major}")
    check_eccentricity(eccentricity, name="eccentricity")


def check_eccentricity(value: tuple[float, float], *, name: str) -> None:
    """Raise ValueError unless the range satisfies ``0 <= lo <= hi < 1``."""
    lo, hi = value
    if not (0 <= lo <= hi < 1):
        raise ValueError(f"{name} must satisfy 0 <= lo <= hi < 1, got {value}")


def cover_ellipses(
    x0: int,
    x1: int,
    y0: int,
    y1: int,
    *,
    semi_major: tuple[float, float],
    eccentricity: tuple[float, float],
    rng: np.random.Generator | int | None = None,
    placed: Shapes | None = None,
) -> Shapes:
    """Random axis-aligned ellipses covering every pixel centre of ``[x0, x1) x [y0, y1)``.

    Parameters
    ----------
    x0, x1, y0, y1 : int
        The rectangle in window pixels, end exclusive.
    semi_major, eccentricity : (float, float)
        Uniform ranges of the semi-major axis (pixels) and of the eccentricity.
    rng : numpy.random.Generator
        Source of every random choice.
    placed : Shapes, optional
        Cells already placed (the sketch's ellipses): what they cover needs no new ellipse.

    Returns
    -------
    Shapes
        The new ellipses only, in placement order.

    Examples
    --------
    >>> s = cover_ellipses(0, 40, 0, 20, semi_major=(5, 8), eccentricity=(0.5, 0.6), rng=1)
    >>> bool(len(s) > 0 and (s.a >= 5).all() and (s.angle == 0).all())
    True
    """
    check_ranges(semi_major, eccentricity)
    if x1 <= x0 or y1 <= y0:
        raise ValueError(f"empty rectangle x [{x0}, {x1}), y [{y0}, {y1})")
    rng = np.random.default_rng(rng)
    width, height = x1 - x0, y1 - y0
    xs = np.arange(width, dtype=np.float64) + (x0 + 0.5)
    ys = np.arange(height, dtype=np.float64) + (y0 + 0.5)
    covered = np.zeros((height, width), bool)
    if placed is not None:
        for k in range(len(placed)):
            _mark(
                covered,
                xs,
                ys,
                int(placed.kind[k]),
                float(placed.cx[k]),
                float(placed.cy[k]),
                float(placed.a[k]),
                float(placed.b[k]),
                float(placed.angle[k]),
            )
    flat = covered.reshape(-1)
    perm = rng.permutation(flat.size)
    pos = 0
    cxs: list[float] = []
    cys: list[float] = []
    axs: list[float] = []
    bxs: list[float] = []
    while True:
        pixel = -1
        step = 64
        while pos < perm.size:
            chunk = perm[pos : pos + step]
            free = np.flatnonzero(~flat[chunk])
            if free.size:
                pixel = int(chunk[free[0]])
                pos += int(free[0]) + 1
                break
            pos += chunk.size
            step = min(4 * step, 1 << 16)
        if pixel < 0:
            break
        cx, cy = float(xs[pixel % width]), float(ys[pixel // width])
        a = float(rng.uniform(*semi_major))
        e = float(rng.uniform(*eccentricity))
        b = a * math.sqrt(1.0 - e * e)
        _mark(covered, xs, ys, _ELLIPSE, cx, cy, a, b, 0.0)
        cxs.append(cx)
        cys.append(cy)
        axs.append(a)
        bxs.append(b)
    return Shapes.ellipses(cxs, cys, axs, bxs, 0.0)


def _mark(
    covered: NDArray[np.bool_],
    xs: NDArray[np.float64],
    ys: NDArray[np.float64],
    kind: int,
    cx: float,
    cy: float,
    a: float,
    b: float,
    angle: float,
) -> None:
    """Set ``covered`` where the pixel centres ``(xs, ys)`` lie in one shape."""
    if kind == _RECT:
        hx, hy = a, b
    else:
        hx, hy = (float(v) for v in half_extents(a, b, angle))
    c0 = max(0, math.ceil(cx - hx - xs[0]))
    c1 = min(xs.size, math.floor(cx + hx - xs[0]) + 1)
    r0 = max(0, math.ceil(cy - hy - ys[0]))
    r1 = min(ys.size, math.floor(cy + hy - ys[0]) + 1)
    if c0 >= c1 or r0 >= r1:
        return
    if kind == _RECT or angle != 0.0:
        d = shape_distance(xs[None, c0:c1], ys[r0:r1, None], kind, cx, cy, a, b, angle)
    else:  # axis-aligned ellipse: separable, the common case
        d = np.square((xs[None, c0:c1] - cx) / a) + np.square((ys[r0:r1, None] - cy) / b)
    covered[r0:r1, c0:c1] |= d <= 1.0
