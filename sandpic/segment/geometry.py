"""Geometry of segmentation cells: rotated ellipses and axis-aligned rectangles.

Conventions follow :class:`sandpic.grains.Cells`: window pixels, ``y`` down. An
ellipse has semi-axis ``a`` along its own x axis, which points along
``(cos(angle), sin(angle))`` in the window, and ``b`` along
``(-sin(angle), cos(angle))``; a positive ``angle`` therefore turns clockwise on
screen. The point at parameter ``theta`` is

    c + a cos(theta) u + b sin(theta) v,

so with ``angle = 0`` the parameter ``theta = -pi/2`` is the top of the ellipse and
``theta = pi/2`` its bottom. A rectangle has half-width ``a`` and half-height ``b``
and is never rotated.

All functions broadcast their array arguments like numpy ufuncs.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sandpic.grains import ShapeKind

__all__ = [
    "Shapes",
    "ellipse_distance",
    "ellipse_point",
    "ellipse_tangent",
    "half_extents",
    "lowest_point",
    "outline",
    "rect_distance",
    "shape_distance",
]

F64 = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Shapes:
    """Geometry of cells before grains are assigned to them.

    Attributes
    ----------
    kind : ndarray of uint8, shape (m,)
        :class:`ShapeKind` per shape.
    cx, cy, a, b, angle : ndarray of float64, shape (m,)
        Centre, semi-axes (half-width and half-height for rectangles) and rotation.
    """

    kind: NDArray[np.uint8]
    cx: F64
    cy: F64
    a: F64
    b: F64
    angle: F64

    def __post_init__(self) -> None:
        m = self.kind.shape
        for name in ("cx", "cy", "a", "b", "angle"):
            if getattr(self, name).shape != m or len(m) != 1:
                raise ValueError(f"Shapes.{name} must have shape {m}, the shape of kind")

    def __len__(self) -> int:
        return int(self.kind.shape[0])

    @classmethod
    def ellipses(
        cls, cx: ArrayLike, cy: ArrayLike, a: ArrayLike, b: ArrayLike, angle: ArrayLike = 0.0
    ) -> Shapes:
        """Ellipses from per-shape values (scalars are broadcast)."""
        return cls._build(ShapeKind.ELLIPSE, cx, cy, a, b, angle)

    @classmethod
    def rects(cls, cx: ArrayLike, cy: ArrayLike, a: ArrayLike, b: ArrayLike) -> Shapes:
        """Axis-aligned rectangles, half-width ``a`` and half-height ``b``."""
        return cls._build(ShapeKind.RECT, cx, cy, a, b, 0.0)

    @classmethod
    def _build(
        cls,
        kind: ShapeKind,
        cx: ArrayLike,
        cy: ArrayLike,
        a: ArrayLike,
        b: ArrayLike,
        angle: ArrayLike,
    ) -> Shapes:
        v = [
            np.array(u, np.float64)
            for u in np.broadcast_arrays(*map(np.atleast_1d, (cx, cy, a, b, angle)))
        ]
        return cls(np.full(v[0].shape, kind, np.uint8), v[0], v[1], v[2], v[3], v[4])

    @classmethod
    def concat(cls, parts: Sequence[Shapes]) -> Shapes:
        """All shapes of ``parts``, in order."""
        if not parts:
            empty = np.zeros(0)
            return cls(np.zeros(0, np.uint8), empty, empty, empty, empty, empty)
        v = [
            np.concatenate([getattr(p, name) for p in parts])
            for name in ("kind", "cx", "cy", "a", "b", "angle")
        ]
        return cls(v[0], v[1], v[2], v[3], v[4], v[5])


def ellipse_distance(
    x: ArrayLike,
    y: ArrayLike,
    cx: ArrayLike,
    cy: ArrayLike,
    a: ArrayLike,
    b: ArrayLike,
    angle: ArrayLike = 0.0,
) -> F64:
    """Normalised distance ``(x'/a)**2 + (y'/b)**2`` in the ellipse's frame (<= 1: inside).

    Examples
    --------
    >>> float(ellipse_distance(13.0, 10.0, 10.0, 10.0, 3.0, 1.0))
    1.0
    >>> float(ellipse_distance(10.0, 13.0, 10.0, 10.0, 3.0, 1.0, np.pi / 2))
    1.0
    """
    dx = np.subtract(x, cx)
    dy = np.subtract(y, cy)
    c, s = np.cos(angle), np.sin(angle)
    u = (dx * c + dy * s) / a
    v = (dy * c - dx * s) / b
    return np.asarray(u * u + v * v, np.float64)


def rect_distance(
    x: ArrayLike, y: ArrayLike, cx: ArrayLike, cy: ArrayLike, a: ArrayLike, b: ArrayLike
) -> F64:
    """Normalised distance ``max(|dx|/a, |dy|/b)**2`` to an axis-aligned rectangle (<= 1 inside)."""
    u = np.abs(np.subtract(x, cx)) / a
    v = np.abs(np.subtract(y, cy)) / b
    w = np.maximum(u, v)
    return np.asarray(w * w, np.float64)


def shape_distance(
    x: ArrayLike,
    y: ArrayLike,
    kind: ArrayLike,
    cx: ArrayLike,
    cy: ArrayLike,
    a: ArrayLike,
    b: ArrayLike,
    angle: ArrayLike,
) -> F64:
    """Normalised distance to an ellipse or rectangle, by ``kind`` (<= 1: inside)."""
    ell = ellipse_distance(x, y, cx, cy, a, b, angle)
    is_rect = np.asarray(kind) == ShapeKind.RECT
    if not is_rect.any():
        return ell
    return np.where(is_rect, rect_distance(x, y, cx, cy, a, b), ell)


def half_extents(a: ArrayLike, b: ArrayLike, angle: ArrayLike) -> tuple[F64, F64]:
    """Half-width and half-height of a rotated ellipse's bounding box.

    Examples
    --------
    >>> [float(v) for v in half_extents(3.0, 1.0, np.pi / 2)]
    [1.0, 3.0]
    """
    a2, b2 = np.square(a), np.square(b)
    c2, s2 = np.cos(angle) ** 2, np.sin(angle) ** 2
    return np.sqrt(a2 * c2 + b2 * s2), np.sqrt(a2 * s2 + b2 * c2)


def lowest_point(cy: ArrayLike, a: ArrayLike, b: ArrayLike, angle: ArrayLike) -> F64:
    """Window y of a rotated ellipse's lowest point, ``cy + sqrt(a^2 sin^2 + b^2 cos^2)``.

    Examples
    --------
    >>> float(lowest_point(10.0, 4.0, 2.0, 0.0))
    12.0
    """
    return np.asarray(np.add(cy, half_extents(a, b, angle)[1]), np.float64)


def ellipse_point(
    cx: ArrayLike,
    cy: ArrayLike,
    a: ArrayLike,
    b: ArrayLike,
    angle: ArrayLike,
    theta: ArrayLike,
) -> tuple[F64, F64]:
    """Window point of an ellipse at parameter ``theta`` (``-pi/2``: top when unrotated).

    Examples
    --------
    >>> [float(v) for v in ellipse_point(10.0, 10.0, 4.0, 2.0, 0.0, -np.pi / 2)]
    [10.0, 8.0]
    """
    c, s = np.cos(angle), np.sin(angle)
    p, q = np.multiply(a, np.cos(theta)), np.multiply(b, np.sin(theta))
    return np.add(cx, p * c - q * s), np.add(cy, p * s + q * c)


def ellipse_tangent(
    a: ArrayLike, b: ArrayLike, angle: ArrayLike, theta: ArrayLike
) -> tuple[F64, F64]:
    """Tangent ``d(point)/d(theta)`` of an ellipse at parameter ``theta`` (not normalised).

    Examples
    --------
    >>> [round(float(v), 12) for v in ellipse_tangent(4.0, 2.0, 0.0, -np.pi / 2)]
    [4.0, 0.0]
    """
    c, s = np.cos(angle), np.sin(angle)
    p, q = -np.multiply(a, np.sin(theta)), np.multiply(b, np.cos(theta))
    return p * c - q * s, p * s + q * c


def outline(
    cx: float,
    cy: float,
    a: float,
    b: float,
    angle: float = 0.0,
    *,
    kind: int = ShapeKind.ELLIPSE,
    k: int = 64,
) -> F64:
    """Closed outline of one cell for drawing: ``k`` points of an ellipse, or 4 rectangle corners.

    Returns
    -------
    ndarray of float64, shape (k, 2) or (4, 2)
        ``(x, y)`` vertices in window pixels, not repeating the first.

    Examples
    --------
    >>> outline(0.0, 0.0, 2.0, 1.0, k=4).round(12).tolist()
    [[2.0, 0.0], [0.0, 1.0], [-2.0, 0.0], [-0.0, -1.0]]
    """
    if kind == ShapeKind.RECT:
        return np.array(
            [[cx - a, cy - b], [cx + a, cy - b], [cx + a, cy + b], [cx - a, cy + b]], np.float64
        )
    if k < 3:
        raise ValueError(f"outline needs k >= 3 points, got {k}")
    theta = np.linspace(0.0, 2.0 * np.pi, k, endpoint=False)
    px, py = ellipse_point(cx, cy, a, b, angle, theta)
    return np.stack([px, py], axis=1)
