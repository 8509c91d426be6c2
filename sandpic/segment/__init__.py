"""Segmentation (Sec. 5, 9, 10): cut each region into cells and give every grain one cell.

Each region is segmented by its own ``segmentation.method``:

- ``"ellipses"``: a random ellipse cover (:mod:`sandpic.segment.ellipses`);
- ``"sketch"``: ellipses under the arcs of a sketch file, the rest covered at
  random (:mod:`sandpic.segment.sketch`); a relative sketch path is resolved
  against the scene file's folder;
- ``"pattern"``: rows of two-ellipse units (:mod:`sandpic.segment.pattern`).

Cells of all regions are concatenated in region order; a grain only ever goes to
a cell of its own region (:mod:`sandpic.segment.assign`). Cells that got no
grain are kept: the physics handles empty cells. The outlet of a cell is the
centre of its bottom line: ``x = cx`` clipped to the window, ``y`` the cell's
lowest point, clipped to ``[0, region.y1]``.

A pile turned over (:mod:`sandpic.flip`) is segmented by :func:`segment_pile`: the random
ellipse cover of the rows its grains fill, whatever the regions' methods (a sketch or a
pattern shapes the first pour, which the artist controls; a turned pile breaks up as it
will), with the first region's ``semi_major`` and ``eccentricity``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sandpic.grains import Cells, GrainField, ShapeKind
from sandpic.scene import Scene, Segmentation
from sandpic.segment.assign import assign_grains
from sandpic.segment.ellipses import cover_ellipses
from sandpic.segment.geometry import Shapes, lowest_point
from sandpic.segment.pattern import pattern_shapes
from sandpic.segment.sketch import Sketch, load_sketch, sketch_ellipses

__all__ = ["METHODS", "region_shapes", "segment", "segment_pile", "sketch_of", "sketch_path"]

#: Segmentation methods a region may name.
METHODS = ("ellipses", "sketch", "pattern")


def sketch_path(scene: Scene, region_index: int) -> Path | None:
    """The sketch file of a region, resolved against the scene file's folder; None if unset."""
    path = scene.regions[region_index].segmentation.sketch
    if path is None:
        return None
    if not path.is_absolute() and scene.source is not None:
        path = scene.source.parent / path
    return path


def sketch_of(scene: Scene, region_index: int) -> Sketch | None:
    """The loaded sketch of a ``"sketch"`` region (for debug drawing), None for other methods."""
    if scene.regions[region_index].segmentation.method != "sketch":
        return None
    return _region_sketch(scene, region_index)


def _region_sketch(scene: Scene, region_index: int) -> Sketch:
    path = sketch_path(scene, region_index)
    if path is None:
        raise ValueError(f"regions[{region_index}]: method 'sketch' needs segmentation.sketch")
    return load_sketch(path)


def region_shapes(scene: Scene, region_index: int, *, rng: np.random.Generator) -> Shapes:
    """The cells of one region, by its segmentation method."""
    region = scene.regions[region_index]
    seg = region.segmentation
    if seg.method == "ellipses":
        return cover_ellipses(
            region.x0,
            region.x1,
            region.y0,
            region.y1,
            semi_major=seg.semi_major,
            eccentricity=seg.eccentricity,
            rng=rng,
        )
    if seg.method == "sketch":
        sketch = _region_sketch(scene, region_index)
        return sketch_ellipses(sketch, region, seg, rng=rng).shapes
    if seg.method == "pattern":
        return pattern_shapes(region, seg)
    raise ValueError(
        f"regions[{region_index}]: unknown segmentation method {seg.method!r}, "
        f"expected one of {', '.join(METHODS)}"
    )


def segment(scene: Scene, grains: GrainField, *, rng: np.random.Generator) -> Cells:
    """Cells of every region, every grain assigned to one cell of its own region.

    Examples
    --------
    >>> from sandpic.scene import Initialization, Region, Segmentation, Window
    >>> seg = Segmentation(semi_major=(4.0, 6.0))
    >>> scene = Scene(window=Window(20, 20, 10),
    ...               regions=(Region(0, 20, 0, 10, Initialization(), seg),))
    >>> j, i = np.divmod(np.arange(200), 20)
    >>> field = GrainField(i + 0.5, j + 0.5, np.zeros(200, np.uint8),
    ...                    np.zeros(200, np.uint8), np.zeros(200, np.int16))
    >>> cells = segment(scene, field, rng=np.random.default_rng(0))
    >>> bool(cells.grain_cell.max() < len(cells) and (cells.outlet_y <= 10).all())
    True
    """
    n = len(grains)
    grain_cell = np.full(n, -1, np.int32)
    parts: list[Shapes] = []
    region_bottom: list[float] = []
    offset = 0
    for r, region in enumerate(scene.regions):
        shapes = region_shapes(scene, r, rng=rng)
        members = np.flatnonzero(grains.region == r)
        if members.size:
            if len(shapes) == 0:
                raise ValueError(f"regions[{r}]: segmentation produced no cells")
            cell = assign_grains(grains.x[members], grains.y[members], shapes)
            grain_cell[members] = offset + cell
        parts.append(shapes)
        region_bottom.extend([float(region.y1)] * len(shapes))
        offset += len(shapes)
    stray = np.flatnonzero(grain_cell < 0)
    if stray.size:
        raise ValueError(
            f"grain {int(stray[0])} has region {int(grains.region[stray[0]])}, "
            f"but the scene has {len(scene.regions)} regions"
        )
    s = Shapes.concat(parts)
    rect = s.kind == ShapeKind.RECT
    lowest = np.where(rect, s.cy + s.b, lowest_point(s.cy, s.a, s.b, s.angle))
    return _cells(scene, s, grain_cell, np.clip(lowest, 0.0, np.array(region_bottom)))


def segment_pile(scene: Scene, grains: GrainField, *, rng: np.random.Generator) -> Cells:
    """Cells of a turned-over pile (module docstring): a random ellipse cover of the band
    of rows between its highest and lowest grain, across the window, every grain assigned
    by the rule of :mod:`sandpic.segment.assign`. A cell's outlet is the centre of its bottom
    line, but no lower than its lowest grain: the pile's underside is uneven, and a cell
    opens where its grains end.

    Examples
    --------
    >>> from sandpic.scene import Window
    >>> scene = Scene(window=Window(40, 40, 10))
    >>> x = np.tile(np.arange(40) + 0.5, 6)
    >>> y = np.repeat(np.arange(6) + 0.5, 40) + (x > 20)  # a step in the underside
    >>> pile = GrainField(x, y, *(np.zeros(240, t) for t in (np.uint8, np.uint8, np.int16)))
    >>> cells = segment_pile(scene, pile, rng=np.random.default_rng(0))
    >>> lowest = np.zeros(len(cells)); np.maximum.at(lowest, cells.grain_cell, y)
    >>> used = np.unique(cells.grain_cell)
    >>> bool((cells.outlet_y[used] <= lowest[used] + 0.5).all())
    True
    """
    if len(grains) == 0:
        raise ValueError("a turned pile needs grains")
    seg = scene.regions[0].segmentation if scene.regions else Segmentation()
    top = int(np.floor(grains.y.min()))
    bottom = int(np.ceil(grains.y.max()))
    shapes = cover_ellipses(
        0,
        scene.window.width,
        top,
        max(bottom, top + 1),
        semi_major=seg.semi_major,
        eccentricity=seg.eccentricity,
        rng=rng,
    )
    cell = assign_grains(grains.x, grains.y, shapes)
    lowest_grain = np.full(len(shapes), -np.inf)
    np.maximum.at(lowest_grain, cell, grains.y + 0.5)
    lowest_grain[np.isinf(lowest_grain)] = bottom  # a cell without grains: the band's bottom
    lowest = lowest_point(shapes.cy, shapes.a, shapes.b, shapes.angle)
    return _cells(scene, shapes, cell, np.clip(lowest, 0.0, lowest_grain))


def _cells(scene: Scene, shapes: Shapes, grain_cell: np.ndarray, outlet_y: np.ndarray) -> Cells:
    """The cells of ``shapes``, their outlets at ``outlet_y`` below their centres (clipped
    to the window)."""
    return Cells(
        kind=shapes.kind,
        cx=shapes.cx,
        cy=shapes.cy,
        a=shapes.a,
        b=shapes.b,
        angle=shapes.angle,
        outlet_x=np.clip(shapes.cx, 0.0, float(scene.window.width)),
        outlet_y=outlet_y,
        grain_cell=grain_cell,
    )
