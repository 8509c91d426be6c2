"""Frames of a picture's formation (the paper's Fig. 14c-d and 18b-c): the window while
the grains fall, recorded every ``rendering.frame_cycles`` cycles of release.

A frame paints every grain's pixel with its colour over the background, later releases
on top: unreleased grains in their cells, falling grains in the air, the pile as it
grows. It draws nothing at random (the run's generator is not touched, so recording
frames leaves the picture as it was) and fills no holes: a snapshot, not the final
rendering. The deposit models hand every grain's position to a :class:`Film` (their
``record``), which paints the frames: the body models where the engine has the grains, the
``heightfield`` model, which has no time, by replaying the release order.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sandpic.grains import GrainField
from sandpic.render import background
from sandpic.scene import Scene

__all__ = ["Film", "snapshot", "stack"]


def snapshot(
    scene: Scene,
    grains: GrainField,
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    order: NDArray[np.int64],
) -> NDArray[np.uint8]:
    """The window with every grain at ``(x, y)``, painted in release ``order``
    (:attr:`~sandpic.grains.Schedule.grain_order`: later releases on top)."""
    w, h = scene.window.width, scene.window.height
    picture = background(scene)
    col = np.clip(np.floor(x[order]), 0, w - 1).astype(np.intp)
    row = np.clip(np.floor(y[order]), 0, h - 1).astype(np.intp)
    palette = np.asarray(scene.colours, dtype=np.uint8)
    picture[row, col] = palette[grains.colour[order]]
    return picture


class Film:
    """A recorder (:data:`~sandpic.grains.Recorder`): each call paints a frame of the
    window with every grain at ``(x, y)`` (:func:`snapshot`); :meth:`frames` stacks them."""

    def __init__(self, scene: Scene, grains: GrainField, order: NDArray[np.int64]) -> None:
        self.scene, self.grains, self.order = scene, grains, order
        self.shots: list[NDArray[np.uint8]] = []

    def __call__(self, x: NDArray[np.float64], y: NDArray[np.float64]) -> None:
        self.shots.append(snapshot(self.scene, self.grains, x, y, self.order))

    def frames(self) -> NDArray[np.uint8] | None:
        """The frames so far as one array (:func:`stack`)."""
        return stack(self.shots)


def stack(frames: list[NDArray[np.uint8]]) -> NDArray[np.uint8] | None:
    """Frames as one ``(frame, y, x, rgb)`` array (None for none)."""
    return np.stack(frames) if frames else None
