"""Debug pictures of the stages before physics, to look at rather than read (Fig. 2a-f).

``"initial"`` shows every grain's colour at its initial position (the halftone or
the filled tessellation, Fig. 2b/2d) over the background; ``"cells"`` draws on
it the segmentation (Fig. 2e/2f): cell outlines in black, outlets as short orange
segments as wide as ``physics.outlet_width_mm``, and for sketch-guided regions
the sketch's ridge lines in blue and arcs in green.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw

from sandpic.grains import Cells, GrainField
from sandpic.render import resolve_path, save_png
from sandpic.scene import Scene
from sandpic.segment.geometry import outline

__all__ = ["debug_pictures", "write_debug_pictures"]

OUTLINE = (0, 0, 0)
OUTLET = (255, 140, 0)
RIDGE = (30, 60, 255)
ARC = (0, 170, 60)


def _initial(scene: Scene, grains: GrainField) -> NDArray[np.uint8]:
    """Window picture with each grain's colour at its initial pixel."""
    width, height = scene.window.width, scene.window.height
    picture = np.empty((height, width, 3), dtype=np.uint8)
    picture[:] = np.asarray(scene.rendering.background, np.uint8)
    col = np.clip(np.floor(grains.x), 0, width - 1).astype(np.intp)
    row = np.clip(np.floor(grains.y), 0, height - 1).astype(np.intp)
    picture[row, col] = np.asarray(scene.colours, np.uint8)[grains.colour]
    return picture


def _polyline(
    draw: ImageDraw.ImageDraw,
    points: NDArray[np.float64],
    colour: tuple[int, int, int],
    *,
    closed: bool,
    width: int = 1,
) -> None:
    """Draw window-pixel points (pixel ``(i, j)`` spans ``[i, i+1)``) with Pillow,
    whose integer coordinates are pixel centres."""
    xy = [(float(px) - 0.5, float(py) - 0.5) for px, py in points]
    if closed:
        xy.append(xy[0])
    if len(xy) >= 2:
        draw.line(xy, fill=colour, width=width)


def debug_pictures(scene: Scene, grains: GrainField, cells: Cells) -> dict[str, NDArray[np.uint8]]:
    """The initial grains and the segmentation drawn over them.

    Parameters
    ----------
    scene : Scene
        Window, colours, background, outlet width and regions (for sketches).
    grains : GrainField
        Initial grains.
    cells : Cells
        Segmentation cells and outlets.

    Returns
    -------
    dict of str to ndarray of uint8, shape (height, width, 3)
        ``"initial"`` and ``"cells"``.

    Examples
    --------
    >>> import numpy as np
    >>> from sandpic.grains import Cells, GrainField
    >>> from sandpic.scene import Scene, Window
    >>> scene = Scene(window=Window(width=8, height=6, init_height=3))
    >>> grains = GrainField(np.array([0.5]), np.array([0.5]), np.zeros(1, np.uint8),
    ...                     np.zeros(1, np.uint8), np.zeros(1, np.int16))
    >>> one = np.ones(1)
    >>> cells = Cells(np.ones(1, np.uint8), 4 * one, 2 * one, 2 * one, one, 0 * one,
    ...               4 * one, 3 * one, np.zeros(1, np.int32))
    >>> pictures = debug_pictures(scene, grains, cells)
    >>> sorted(pictures), pictures["cells"].shape
    (['cells', 'initial'], (6, 8, 3))
    """
    n = len(grains)
    if cells.grain_cell.shape != (n,):
        raise ValueError(f"cells.grain_cell has shape {cells.grain_cell.shape}, expected ({n},)")
    initial = _initial(scene, grains)
    image = Image.fromarray(initial.copy())
    draw = ImageDraw.Draw(image)
    for kind, cx, cy, a, b, angle in zip(
        cells.kind.tolist(),
        cells.cx.tolist(),
        cells.cy.tolist(),
        cells.a.tolist(),
        cells.b.tolist(),
        cells.angle.tolist(),
        strict=True,
    ):
        k = min(720, max(16, math.ceil(math.pi * (a + b))))
        _polyline(draw, outline(cx, cy, a, b, angle, kind=kind, k=k), OUTLINE, closed=True)
    half = 0.5 * scene.physics.outlet_width_mm / scene.window.mm_per_px
    for ox, oy in zip(cells.outlet_x.tolist(), cells.outlet_y.tolist(), strict=True):
        segment = np.array([[ox - half, oy], [ox + half, oy]])
        _polyline(draw, segment, OUTLET, closed=False, width=2)
    sketches = [
        region.segmentation.sketch
        for region in scene.regions
        if region.segmentation.method == "sketch" and region.segmentation.sketch is not None
    ]
    if sketches:
        from sandpic.segment.sketch import load_sketch

        for path in sketches:
            sketch = load_sketch(resolve_path(scene, path))
            for ridge in sketch.ridges:
                _polyline(draw, ridge, RIDGE, closed=False, width=2)
            for arc in sketch.arcs:
                _polyline(draw, arc, ARC, closed=False, width=2)
    return {"initial": initial, "cells": np.array(image, dtype=np.uint8)}


def write_debug_pictures(
    scene: Scene, grains: GrainField, cells: Cells, out_dir: str | os.PathLike[str]
) -> list[Path]:
    """Save :func:`debug_pictures` as ``out_dir/<name>.png``; returns the files written."""
    folder = Path(out_dir)
    return [
        save_png(picture, folder / f"{name}.png")
        for name, picture in debug_pictures(scene, grains, cells).items()
    ]
