"""Frames of a picture's formation (the paper's Fig. 14c-d and 18b-c): the window while
the grains fall, recorded every ``rendering.frame_cycles`` cycles of release.

A frame paints every grain's pixel with its colour over the background, later releases
on top: unreleased grains in their cells, falling grains in the air, the pile as it
grows. It draws nothing at random (the run's generator is not touched, so recording
frames leaves the picture as it was) and fills no holes: a snapshot, not the final
rendering. The pymunk models snapshot the grains where the solver has them; the
``heightfield`` model, which has no time, replays the release order: each frame places
one more share of the grains, as many as the pymunk models release in that many cycles.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sandpic.grains import GrainField
from sandpic.render import background
from sandpic.scene import Scene

__all__ = ["replay", "snapshot", "stack"]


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


def replay(
    scene: Scene,
    grains: GrainField,
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    order: NDArray[np.int64],
) -> NDArray[np.uint8] | None:
    """Frames of a deposit without time: the grains released so far (the first of
    ``order``) at their final ``(x, y)``, the others where they started."""
    every = scene.rendering.frame_cycles
    if not every:
        return None
    share = every * scene.physics.cycle * scene.physics.release_rate
    n = len(grains)
    frames = []
    for released in [*range(0, n, share), n]:
        fx, fy = grains.x.copy(), grains.y.copy()
        down = order[:released]
        fx[down], fy[down] = x[down], y[down]
        frames.append(snapshot(scene, grains, fx, fy, order))
    return stack(frames)


def stack(frames: list[NDArray[np.uint8]]) -> NDArray[np.uint8] | None:
    """Frames as one ``(frame, y, x, rgb)`` array (None for none)."""
    return np.stack(frames) if frames else None
