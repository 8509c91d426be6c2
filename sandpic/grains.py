"""The data that flows through the pipeline: grains, cells, falling order, deposit.

Coordinates are window pixels, origin at the top-left corner, ``y`` pointing
down (image convention); a grain initialised at pixel ``(i, j)`` sits at
``(i + 0.5, j + 0.5)``. Heights (pile surface, ``H_s``, ``H_f``) are measured in
pixels upward from the window's floor. Classes and colours are indices 0..3
for the paper's S1..S4 and C1..C4.

Every stage returns one of these frozen containers and never mutates its input.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "Cells",
    "Deposit",
    "GrainField",
    "Layer",
    "Progress",
    "Recorder",
    "Schedule",
    "ShapeKind",
]

#: Progress callback of the long stages: ``progress(stage, done, total)``.
Progress = Callable[[str, int, int], None]
#: Frame callback of the deposit models: ``record(x, y)`` with every grain's position at
#: one moment of the run (:mod:`sandpic.frames` turns them into pictures).
Recorder = Callable[[NDArray[np.float64], NDArray[np.float64]], None]


class Layer(IntEnum):
    """The paper's three layers (Sec. 8): where a grain ended up."""

    DYNAMIC = 0
    STATIC = 1
    FIXED = 2


class ShapeKind(IntEnum):
    """Geometry of a segmentation cell."""

    ELLIPSE = 0
    RECT = 1


@dataclass(frozen=True, eq=False)
class GrainField:
    """Grains of the initialization region, one per pixel.

    Attributes
    ----------
    x, y : ndarray of float64, shape (n,)
        Initial positions (pixel centres) in window pixels.
    cls : ndarray of uint8, shape (n,)
        Grain class 0..3 (S1..S4): fixes diameter and density.
    colour : ndarray of uint8, shape (n,)
        Colour index 0..3 (C1..C4).
    region : ndarray of int16, shape (n,)
        Index of the scene region the grain was initialised in.
    """

    x: NDArray[np.float64]
    y: NDArray[np.float64]
    cls: NDArray[np.uint8]
    colour: NDArray[np.uint8]
    region: NDArray[np.int16]

    def __len__(self) -> int:
        return int(self.x.shape[0])


@dataclass(frozen=True, eq=False)
class Cells:
    """Segmentation cells covering the initialization region.

    Cell ``k`` is an ellipse (semi-axes ``a`` along its own x axis, ``b`` across,
    rotated by ``angle`` radians, clockwise on screen since y points down) or an
    axis-aligned rectangle (half-width ``a``, half-height ``b``). Every grain
    belongs to exactly one cell: ``grain_cell[i]``. The outlet of cell ``k`` is the
    centre of its bottom line, ``(outlet_x[k], outlet_y[k])``, inside the window.

    Attributes
    ----------
    kind : ndarray of uint8, shape (m,)
        :class:`ShapeKind` per cell.
    cx, cy, a, b, angle : ndarray of float64, shape (m,)
        Geometry per cell.
    outlet_x, outlet_y : ndarray of float64, shape (m,)
        Centre of each cell's bottom line (Sec. 6, 7).
    grain_cell : ndarray of int32, shape (n,)
        Cell index of every grain.
    """

    kind: NDArray[np.uint8]
    cx: NDArray[np.float64]
    cy: NDArray[np.float64]
    a: NDArray[np.float64]
    b: NDArray[np.float64]
    angle: NDArray[np.float64]
    outlet_x: NDArray[np.float64]
    outlet_y: NDArray[np.float64]
    grain_cell: NDArray[np.int32]

    def __len__(self) -> int:
        return int(self.cx.shape[0])


@dataclass(frozen=True, eq=False)
class Schedule:
    """Falling order (Sec. 6).

    Attributes
    ----------
    cell_order : ndarray of int32, shape (m,)
        Cells in the order they open.
    grain_order : ndarray of int64, shape (n,)
        Grain indices in release order: all grains of ``cell_order[0]`` first,
        each cell's grains by distance to its outlet.
    """

    cell_order: NDArray[np.int32]
    grain_order: NDArray[np.int64]

    def release_index(self) -> NDArray[np.int64]:
        """Position of every grain in the release order (inverse permutation)."""
        index = np.empty_like(self.grain_order)
        index[self.grain_order] = np.arange(self.grain_order.shape[0])
        return index


@dataclass(frozen=True, eq=False)
class Deposit:
    """Where every grain came to rest: the output of every deposit model.

    Attributes
    ----------
    x, y : ndarray of float64, shape (n,)
        Final grain centres in window pixels (same grain indices as the
        :class:`GrainField`).
    layer : ndarray of uint8, shape (n,)
        :class:`Layer` of each grain at the end.
    release_index : ndarray of int64, shape (n,)
        Position of each grain in the release order.
    surface : ndarray of float64, shape (width,)
        Pile height per pixel column, in pixels above the floor.
    steps, body_steps : int
        Solver steps taken, and the sum over steps of bodies simulated.
    wall_time : float
        Seconds spent in the model.
    model : str
        Name of the deposit model that produced it.
    max_speed : float
        Fastest grain still simulated at the end, px per step (0 when none is).
    frames : ndarray of uint8, shape (frames, height, width, 3), or None
        The window during the run, when ``rendering.frame_cycles`` asks for frames
        (recorded by the pipeline, :mod:`sandpic.frames`); the last frame is the final
        state.
    """

    x: NDArray[np.float64]
    y: NDArray[np.float64]
    layer: NDArray[np.uint8]
    release_index: NDArray[np.int64]
    surface: NDArray[np.float64]
    steps: int
    body_steps: int
    wall_time: float
    model: str
    max_speed: float = 0.0
    frames: NDArray[np.uint8] | None = None

    def __len__(self) -> int:
        return int(self.x.shape[0])
