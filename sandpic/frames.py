"""Frames of a picture's formation (the paper's Fig. 14c-d and 18b-c): the window while
the grains fall, recorded every ``rendering.frame_cycles`` cycles of release.

A frame paints every grain's pixel with its colour over the background, later releases
on top: unreleased grains in their cells, falling grains in the air, the pile as it
grows. It draws nothing at random (the run's generator is not touched, so recording
frames leaves the picture as it was) and fills no holes: a snapshot, not the final
rendering. The deposit models hand every grain's position to a :class:`Film` (their
``record``), which paints the frames: the body models where the engine has the grains, the
``heightfield`` model, which has no time, by replaying the release order.

An animation of them (:func:`formation`, :func:`write_animation`) ends on the run's
picture itself, holes filled and mirroring applied, held for :data:`HOLD_MS`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from sandpic.files import write_atomic
from sandpic.grains import GrainField
from sandpic.render import background
from sandpic.scene import Scene

__all__ = [
    "HOLD_MS",
    "Film",
    "formation",
    "snapshot",
    "stack",
    "write_animation",
]

#: Milliseconds an animation shows the final picture before it starts again.
HOLD_MS = 2000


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


def formation(frames: NDArray[np.uint8], picture: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """The frames of an animation of the run: the recorded ``frames``, shape
    (n, height, width, 3), then the final ``picture``, shape (height, width, 3), unless
    the last frame already is that picture.

    The last recorded frame is a snapshot of the grains where they stopped; the picture
    also has the pile's holes filled and, with ``rendering.mirror``, the pile stacked
    under its mirror image, so it is added as a frame of its own.

    Examples
    --------
    >>> import numpy as np
    >>> frames = np.zeros((2, 1, 1, 3), np.uint8)
    >>> formation(frames, np.ones((1, 1, 3), np.uint8)).shape[0]
    3
    >>> formation(frames, frames[-1]).shape[0]
    2
    """
    if frames.ndim != 4 or frames.shape[1:] != picture.shape:
        raise ValueError(f"frames {frames.shape} do not match a picture {picture.shape}")
    if frames.shape[0] and np.array_equal(frames[-1], picture):
        return frames
    return np.concatenate([frames, picture[None]])


def write_animation(
    parts: Sequence[tuple[NDArray[np.uint8], NDArray[np.uint8]]], path: Path, *, frame_ms: int
) -> int:
    """Write the formations of ``parts`` in turn, each ``(frames, picture)`` as
    :func:`formation` has it (a run's, or each flip's of a run, ``frames`` possibly none),
    as a looping GIF (``.gif``: 256 colours, enough for the four sand colours and a plain
    background) or lossless WebP (any other suffix), atomically: ``frame_ms`` a frame,
    every picture held for :data:`HOLD_MS` (or ``frame_ms`` if longer). Returns the number
    of frames written."""
    from PIL import Image

    images: list[Image.Image] = []
    durations: list[int] = []
    for frames, picture in parts:
        shots = formation(frames, picture)
        images += [Image.fromarray(f) for f in shots]
        durations += [frame_ms] * (len(shots) - 1) + [max(frame_ms, HOLD_MS)]
    kind = "GIF" if path.suffix.lower() == ".gif" else "WEBP"
    write_atomic(
        path,
        lambda tmp: images[0].save(
            tmp,
            format=kind,
            save_all=True,
            append_images=images[1:],
            duration=durations,
            loop=0,
            lossless=True,  # WebP: every colour kept (GIF ignores it)
        ),
    )
    return len(images)
