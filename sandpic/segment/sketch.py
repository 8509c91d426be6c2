"""Sketch-guided segmentation (Sec. 5.2).

A sketch file (:mod:`sandpic.sketch_file`) holds ridge lines and arcs.

Placement (our reading of the paper, see DESIGN.md "Reading the paper"):

- every arc is intersected with every ridge (segment against segment); only
  intersections inside the region (bounds inclusive) place an ellipse;
- ``A_m = width / n`` where ``n`` counts the ridges whose lowest point lies in the
  bottom quarter of the region or below it (at least 1);
- one axis-aligned ellipse per intersection ``P``:
  ``a = max(0.5 * A_m - alpha * h, min_semi_major)`` with ``h = y1 - P_y`` the
  height of ``P`` above the region's bottom, eccentricity uniform in
  ``eccentricity``, centre ``(P_x, P_y + b)`` in window y (the paper's
  ``O_y = P_y - b`` with y up): the ellipse's top touches ``P``;
- along each ridge, intersections are taken bottom-up; when two neighbours are
  more than ``insert_gap * b`` apart (``b`` of the lower one's ellipse), two narrow
  ellipses are inserted on the lower ellipse's upper left and upper right: centred
  on it at parameter ``theta = -pi/2 -+ delta`` (see
  :mod:`sandpic.segment.geometry`; ``-pi/2`` is the top) with ``delta`` uniform in
  :data:`INSERT_DELTA_DEG` for each side independently, rotated along the tangent
  there, semi-major ``insert_scale * a``, eccentricity uniform in
  ``insert_eccentricity``;
- the rest of the region is covered by random ellipses
  (:func:`~sandpic.segment.ellipses.cover_ellipses`), so no grain is left out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sandpic.scene import Region, Segmentation
from sandpic.segment.ellipses import check_eccentricity, check_ranges, cover_ellipses
from sandpic.segment.geometry import Shapes, ellipse_point, ellipse_tangent
from sandpic.sketch_file import Sketch, load_sketch, parse_sketch

__all__ = [
    "INSERT_DELTA_DEG",
    "Intersections",
    "Sketch",
    "SketchLayout",
    "find_intersections",
    "load_sketch",
    "parse_sketch",
    "sketch_ellipses",
]

#: Range of the parameter angle, in degrees from the top of the lower ellipse, at
#: which each inserted narrow ellipse is centred (one to the left, one to the right).
INSERT_DELTA_DEG = (30.0, 60.0)

#: Intersections of one arc with one ridge closer than this (px) are one point
#: (an arc crossing at a shared polyline vertex would otherwise count twice).
_SAME_POINT = 1e-6

#: Largest number of (arc segment, ridge segment) pairs intersected at once.
_PAIR_BUDGET = 1 << 20


@dataclass(frozen=True, eq=False)
class Intersections:
    """Arc-ridge intersections, ordered by arc, then ridge, then position along the arc.

    Attributes
    ----------
    x, y : ndarray of float64, shape (n,)
        Points in window pixels.
    arc, ridge : ndarray of int64, shape (n,)
        Which arc and which ridge of the sketch cross there.
    """

    x: NDArray[np.float64]
    y: NDArray[np.float64]
    arc: NDArray[np.int64]
    ridge: NDArray[np.int64]

    def __len__(self) -> int:
        return int(self.x.shape[0])


@dataclass(frozen=True, eq=False)
class SketchLayout:
    """The cells of a sketch-guided region and how they were placed.

    Attributes
    ----------
    shapes : Shapes
        All cells: ``n_main`` ellipses (one per entry of ``points``, in that order),
        then ``n_inserted`` narrow ellipses (left then right, per lower ellipse),
        then the random cover.
    points : Intersections
        The intersections inside the region, one per main ellipse.
    n_main, n_inserted : int
        Counts of the two kinds of sketch ellipses.
    inserted_on : ndarray of int64, shape (n_inserted,)
        Index of the main ellipse each inserted ellipse sits on.
    """

    shapes: Shapes
    points: Intersections
    n_main: int
    n_inserted: int
    inserted_on: NDArray[np.int64]


def _segments(
    lines: tuple[NDArray[np.float64], ...],
) -> tuple[
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.int64],
    NDArray[np.bool_],
    NDArray[np.float64],
]:
    """Start points, direction vectors, line ids, last-segment flags, polyline parameter."""
    if not lines:
        z = np.zeros((0, 2))
        return z, z, np.zeros(0, np.int64), np.zeros(0, bool), np.zeros(0)
    start = np.concatenate([p[:-1] for p in lines])
    vec = np.concatenate([np.diff(p, axis=0) for p in lines])
    ids = np.concatenate([np.full(len(p) - 1, i, np.int64) for i, p in enumerate(lines)])
    last = np.concatenate([np.arange(len(p) - 1) == len(p) - 2 for p in lines])
    seg = np.concatenate([np.arange(len(p) - 1, dtype=np.float64) for p in lines])
    return start, vec, ids, last, seg


def find_intersections(sketch: Sketch) -> Intersections:
    """Every crossing of an arc with a ridge (vectorised segment-segment intersection).

    Segments are half-open (the end point belongs to the next segment, except for
    a polyline's last), so a crossing at a shared vertex counts once. Parallel
    segments never intersect.

    Examples
    --------
    >>> ridge = [[10, 20], [10, 10], [10, 0]]
    >>> s = parse_sketch({"ridges": [ridge], "arcs": [[[0, 5], [20, 15]]]})
    >>> i = find_intersections(s)
    >>> i.x.tolist(), i.y.tolist(), i.arc.tolist(), i.ridge.tolist()
    ([10.0], [10.0], [0], [0])
    """
    p, r, arc_id, arc_last, arc_seg = _segments(sketch.arcs)
    q, s, ridge_id, ridge_last, _ = _segments(sketch.ridges)
    xs, ys, arcs, ridges, along = [], [], [], [], []
    step = max(1, _PAIR_BUDGET // max(1, q.shape[0]))
    for start in range(0, p.shape[0], step):
        sl = slice(start, start + step)
        pp, rr = p[sl, None, :], r[sl, None, :]
        qp = q[None, :, :] - pp
        denom = rr[..., 0] * s[None, :, 1] - rr[..., 1] * s[None, :, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (qp[..., 0] * s[None, :, 1] - qp[..., 1] * s[None, :, 0]) / denom
            u = (qp[..., 0] * rr[..., 1] - qp[..., 1] * rr[..., 0]) / denom
        ok = (
            (denom != 0)
            & (t >= 0)
            & ((t < 1) | ((t <= 1) & arc_last[sl, None]))
            & (u >= 0)
            & ((u < 1) | ((u <= 1) & ridge_last[None, :]))
        )
        ia, ir = np.nonzero(ok)
        tt = t[ia, ir]
        xs.append(p[sl][ia, 0] + tt * r[sl][ia, 0])
        ys.append(p[sl][ia, 1] + tt * r[sl][ia, 1])
        arcs.append(arc_id[sl][ia])
        ridges.append(ridge_id[ir])
        along.append(arc_seg[sl][ia] + tt)
    if not xs:
        empty = np.zeros(0)
        return Intersections(empty, empty, np.zeros(0, np.int64), np.zeros(0, np.int64))
    x, y, w = np.concatenate(xs), np.concatenate(ys), np.concatenate(along)
    a, g = np.concatenate(arcs), np.concatenate(ridges)
    order = np.lexsort((w, g, a))
    x, y, a, g = x[order], y[order], a[order], g[order]
    dup = np.zeros(x.shape[0], bool)
    dup[1:] = (
        (a[1:] == a[:-1]) & (g[1:] == g[:-1]) & (np.hypot(np.diff(x), np.diff(y)) < _SAME_POINT)
    )
    keep = ~dup
    return Intersections(x[keep], y[keep], a[keep], g[keep])


def sketch_ellipses(
    sketch: Sketch, region: Region, seg: Segmentation, *, rng: np.random.Generator
) -> SketchLayout:
    """Cells of a sketch-guided region (Sec. 5.2; the rules are in the module docstring).

    Parameters
    ----------
    sketch : Sketch
        Ridges and arcs in window pixels.
    region : Region
        The rectangle to segment (only its bounds are used).
    seg : Segmentation
        ``alpha``, ``min_semi_major``, ``eccentricity``, ``insert_gap``,
        ``insert_scale``, ``insert_eccentricity`` for the sketch ellipses and
        ``semi_major``, ``eccentricity`` for the cover.
    rng : numpy.random.Generator
        Draws eccentricities, insertion angles and the cover, in that order.
    """
    check_ranges(seg.semi_major, seg.eccentricity)
    check_eccentricity(seg.insert_eccentricity, name="insert_eccentricity")
    if not (seg.min_semi_major > 0 and seg.insert_scale > 0):
        raise ValueError("min_semi_major and insert_scale must be > 0")
    if not (seg.insert_gap >= 0 and seg.alpha >= 0):
        raise ValueError("insert_gap and alpha must be >= 0")
    x0, x1, y0, y1 = region.x0, region.x1, region.y0, region.y1
    found = find_intersections(sketch)
    inside = (found.x >= x0) & (found.x <= x1) & (found.y >= y0) & (found.y <= y1)
    pts = Intersections(found.x[inside], found.y[inside], found.arc[inside], found.ridge[inside])
    n = len(pts)

    bottom_quarter = y1 - 0.25 * (y1 - y0)
    n_bottom = sum(float(r[:, 1].max()) >= bottom_quarter for r in sketch.ridges)
    a_max = (x1 - x0) / max(1, n_bottom)
    a = np.maximum(0.5 * a_max - seg.alpha * (y1 - pts.y), seg.min_semi_major)
    e = rng.uniform(*seg.eccentricity, size=n)
    b = a * np.sqrt(1.0 - e * e)
    main = Shapes.ellipses(pts.x, pts.y + b, a, b, 0.0)

    # Neighbouring intersections along each ridge, bottom-up: (lower, upper) pairs.
    by_ridge = np.lexsort((-pts.y, pts.ridge))
    same = pts.ridge[by_ridge[1:]] == pts.ridge[by_ridge[:-1]]
    lower, upper = by_ridge[:-1][same], by_ridge[1:][same]
    gap = np.hypot(pts.x[upper] - pts.x[lower], pts.y[upper] - pts.y[lower])
    on = lower[gap > seg.insert_gap * b[lower]]
    delta = np.deg2rad(rng.uniform(*INSERT_DELTA_DEG, size=(on.size, 2)))
    theta = (-0.5 * np.pi + delta * np.array([-1.0, 1.0])).reshape(-1)
    on2 = np.repeat(on, 2)
    qx, qy = ellipse_point(main.cx[on2], main.cy[on2], a[on2], b[on2], main.angle[on2], theta)
    tx, ty = ellipse_tangent(a[on2], b[on2], main.angle[on2], theta)
    angle = (np.arctan2(ty, tx) + 0.5 * np.pi) % np.pi - 0.5 * np.pi
    ins_a = seg.insert_scale * a[on2]
    ins_e = rng.uniform(*seg.insert_eccentricity, size=on2.size)
    inserted = Shapes.ellipses(qx, qy, ins_a, ins_a * np.sqrt(1.0 - ins_e * ins_e), angle)

    placed = Shapes.concat([main, inserted])
    cover = cover_ellipses(
        x0,
        x1,
        y0,
        y1,
        semi_major=seg.semi_major,
        eccentricity=seg.eccentricity,
        rng=rng,
        placed=placed,
    )
    return SketchLayout(
        shapes=Shapes.concat([placed, cover]),
        points=pts,
        n_main=n,
        n_inserted=len(inserted),
        inserted_on=on2.astype(np.int64),
    )
