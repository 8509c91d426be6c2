"""Regular patterns (Sec. 9, 10, Fig. 18): rows of a two-ellipse unit repeated along x.

Rows are stacked from the region's bottom upward, cycling through
``Segmentation.rows``. A row with semi-major axes ``(a1, a2)`` and eccentricities
``(e1, e2)`` has height ``2 * max(b1, b2)``; its unit is an ``a1`` ellipse and an
``a2`` ellipse side by side, and units follow each other without gaps from the
region's left edge ``x0`` (width ``2 * (a1 + a2)`` each), every ellipse centred
on the row's mid-line. The last unit may stick out on the right; an ellipse
that would start at or beyond the region's right edge is left out, since it
could hold no grain. With ``separator > 0`` a full-width rectangle
``separator`` px thick lies between neighbouring rows (the next row starts above
it). Rows continue until one reaches the region's top.
"""

from __future__ import annotations

import math

import numpy as np

from sandpic.scene import Region, Segmentation
from sandpic.segment.geometry import Shapes

__all__ = ["pattern_shapes"]


def pattern_shapes(region: Region, seg: Segmentation) -> Shapes:
    """Pattern rows covering ``region``, bottom row first, each row left to right.

    Returns
    -------
    Shapes
        Row by row: that row's ellipses, then (between rows, when
        ``seg.separator > 0``) the separating rectangle.

    Examples
    --------
    >>> from sandpic.scene import Initialization, PatternRow
    >>> seg = Segmentation(method="pattern", rows=(PatternRow((6.0, 4.0), (0.0, 0.0)),))
    >>> s = pattern_shapes(Region(0, 30, 0, 20, Initialization(), seg), seg)
    >>> s.cx.tolist(), s.a.tolist()
    ([6.0, 16.0, 26.0, 6.0, 16.0, 26.0], [6.0, 4.0, 6.0, 6.0, 4.0, 6.0])
    >>> s.cy.tolist()
    [14.0, 14.0, 14.0, 2.0, 2.0, 2.0]
    """
    if not seg.rows:
        raise ValueError("pattern segmentation needs at least one row")
    if not (seg.separator >= 0 and math.isfinite(seg.separator)):
        raise ValueError(f"separator must be >= 0, got {seg.separator}")
    for i, row in enumerate(seg.rows):
        if not all(0 < a < math.inf for a in row.semi_major):
            raise ValueError(f"rows[{i}].semi_major must be positive, got {row.semi_major}")
        if not all(0 <= e < 1 for e in row.eccentricity):
            raise ValueError(f"rows[{i}].eccentricity must be in [0, 1), got {row.eccentricity}")
    x0, x1, y0, y1 = region.x0, region.x1, region.y0, region.y1
    parts: list[Shapes] = []
    bottom = float(y1)
    k = 0
    while True:
        row = seg.rows[k % len(seg.rows)]
        a = np.array(row.semi_major, np.float64)
        b = a * np.sqrt(1.0 - np.square(np.array(row.eccentricity, np.float64)))
        height = 2.0 * float(b.max())
        unit = 2.0 * float(a.sum())
        units = np.arange(math.ceil((x1 - x0) / unit))
        start = x0 + unit * units
        cx = np.stack([start + a[0], start + 2.0 * a[0] + a[1]], axis=1).reshape(-1)
        size = np.tile([0, 1], units.size)
        keep = cx - a[size] < x1
        parts.append(Shapes.ellipses(cx[keep], bottom - 0.5 * height, a[size][keep], b[size][keep]))
        top = bottom - height
        if top <= y0:
            break
        if seg.separator > 0:
            half = 0.5 * seg.separator
            parts.append(Shapes.rects(0.5 * (x0 + x1), top - half, 0.5 * (x1 - x0), half))
            top -= seg.separator
        bottom = top
        k += 1
    return Shapes.concat(parts)
