"""Initialization (Sec. 4): one grain per pixel of every region, with class and colour.

A region is initialised by halftoning a picture (Sec. 4.2, :mod:`.halftone`) or by
tessellating it into rectangles (Sec. 4.3, :mod:`.tessellate`) filled by
Algorithm 1 (Sec. 4.4, :mod:`.fill`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from sandpic.grains import GrainField
from sandpic.initialize import tessellate
from sandpic.initialize.fill import fill_cells
from sandpic.initialize.halftone import halftone, load_gray
from sandpic.scene import Region, Scene

__all__ = ["fill_cells", "halftone", "initialize", "load_gray", "tessellate"]


def initialize(scene: Scene, *, rng: np.random.Generator) -> GrainField:
    """Grains of the scene's initialization regions.

    Regions are taken in order; within a region, grains are row-major (one per
    pixel, in window coordinates). Halftone level ``k``
    gives class and colour ``k`` (S(k+1), C(k+1)), or ``3 - k`` with ``invert``.
    Tessellated regions draw from ``rng`` in region order; halftoned ones do not.

    A grain starts at its pixel's row centre, and across the pixel at random: at
    ``x + u * grains.jitter`` from the pixel's centre ``x``, ``u`` uniform on
    [-0.5, 0.5) (one draw per grain, after the regions'). A draw that would put the grain
    through a wall (nearer it than its radius) is mirrored at the radius back into the
    window, so that the wall's pixel column stays spread across: held at the radius, half of
    it would start on one vertical line. Grains on one vertical line would land each on the
    last one's top, where a disc that does not roll stays (``docs/physics.md``, "Towers and
    chains").

    Parameters
    ----------
    scene : Scene
        ``scene.regions`` (at least one, inside the initialization region, not
        overlapping); ``scene.grains.fraction`` weighs the dominant classes.
        A relative ``image`` path is resolved against ``scene.source``'s folder.
    rng : numpy.random.Generator
        Source of every random choice.

    Returns
    -------
    GrainField
        ``region`` holds the region index of each grain.

    Raises
    ------
    ValueError
        On a region outside the initialization region or overlapping another,
        an unknown method or tessellation, or a halftone region without a
        readable image.

    Examples
    --------
    >>> import numpy as np
    >>> from sandpic.scene import Initialization, Region, Scene, Segmentation, Window
    >>> region = Region(0, 40, 0, 20, Initialization(), Segmentation())
    >>> scene = Scene(window=Window(40, 40, 20), regions=(region,))
    >>> grains = initialize(scene, rng=np.random.default_rng(0))
    >>> len(grains), float(grains.y[-1]), bool(0.5 <= grains.x[0] < 1.0)
    (800, 19.5, True)
    """
    _check_regions(scene)
    x, y, cls = [], [], []
    for region in scene.regions:
        height, width = region.y1 - region.y0, region.x1 - region.x0
        x.append(np.tile(region.x0 + 0.5 + np.arange(width, dtype=np.float64), height))
        y.append(np.repeat(region.y0 + 0.5 + np.arange(height, dtype=np.float64), width))
        cls.append(_region_classes(scene, region, rng).ravel())
    counts = [len(c) for c in cls]
    classes = np.concatenate(cls)
    return GrainField(
        x=_jittered(scene, np.concatenate(x), classes, rng),
        y=np.concatenate(y),
        cls=classes,
        colour=classes.copy(),
        region=np.repeat(np.arange(len(counts), dtype=np.int16), counts),
    )


def _jittered(
    scene: Scene, x: NDArray[np.float64], cls: NDArray[np.uint8], rng: np.random.Generator
) -> NDArray[np.float64]:
    """``x`` moved across its pixel by ``grains.jitter`` (:func:`initialize`)."""
    jitter = scene.grains.jitter
    if not jitter:
        return x
    r = np.asarray(scene.diameter_px())[cls] / 2.0
    moved = x + rng.uniform(-0.5, 0.5, x.shape[0]) * jitter
    right = scene.window.width - r
    moved = np.where(moved < r, 2.0 * r - moved, moved)  # mirrored at the radius
    moved = np.where(moved > right, 2.0 * right - moved, moved)
    return np.clip(moved, r, right)  # a window narrower than a grain's reach


def _region_classes(scene: Scene, region: Region, rng: np.random.Generator) -> NDArray[np.uint8]:
    """Class (= colour) index per pixel of one region, shape (height, width)."""
    init = region.initialization
    height, width = region.y1 - region.y0, region.x1 - region.x0
    if init.method == "halftone":
        if init.image is None:
            raise ValueError("initialization method 'halftone' needs an image")
        path = Path(init.image)
        if scene.source is not None and not path.is_absolute():
            path = scene.source.parent / path
        level = halftone(load_gray(path, size=(width, height)), levels=4)
        return (3 - level) if init.invert else level
    if init.method == "tessellation":
        labels = _tessellation_labels(region, rng)
        cls, _ = fill_cells(labels, weights=scene.grains.fraction, dominant=init.dominant, rng=rng)
        return cls
    raise ValueError(f"unknown initialization method {init.method!r}")


def _tessellation_labels(region: Region, rng: np.random.Generator) -> NDArray[np.int32]:
    init = region.initialization
    height, width = region.y1 - region.y0, region.x1 - region.x0
    if init.tessellation == "uniform":
        return tessellate.uniform(
            height, width, cell_width=init.cell_width[0], cell_height=init.cell_height[0]
        )
    if init.tessellation == "rows":
        return tessellate.rows(
            height, width, cell_width=init.cell_width, cell_height=init.cell_height, rng=rng
        )
    if init.tessellation == "strips":
        return tessellate.strips(height, width, cell_height=init.cell_height, rng=rng)
    raise ValueError(f"unknown tessellation {init.tessellation!r}")


def _check_regions(scene: Scene) -> None:
    window = scene.window
    if not scene.regions:
        raise ValueError("the scene has no regions")
    covered = np.zeros((window.init_height, window.width), dtype=bool)
    for k, r in enumerate(scene.regions):
        if not (0 <= r.x0 < r.x1 <= window.width and 0 <= r.y0 < r.y1 <= window.init_height):
            raise ValueError(
                f"region {k} ({r.x0}..{r.x1} x {r.y0}..{r.y1}) is not inside the "
                f"initialization region {window.width} x {window.init_height}"
            )
        if covered[r.y0 : r.y1, r.x0 : r.x1].any():
            raise ValueError(f"region {k} overlaps an earlier region")
        covered[r.y0 : r.y1, r.x0 : r.x1] = True
