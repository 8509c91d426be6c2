"""Turning the frame over: the next picture starts from the last one's pile.

A moving sand picture is flipped again and again, and every flip draws a new picture from
the last. With ``flips = N`` (a scene key, default 1) the pipeline pours N times: flip 1
from the initialization region as the paper does; flip k+1 from flip k's deposit turned
over by :func:`turn_over`. The frame is turned in its own plane, as one turns a standing
frame upside down to watch it again: a grain at ``(x, y)`` goes to ``(W - x, H - y)``, so the
pile, its uneven surface now its underside, hangs from what was the floor, and the viewer
sees it from the same side, upside down. Every grain keeps its class, colour and region.
The turned pile is segmented by :func:`sandpic.segment.segment_pile` and ordered and
released as a fresh region is (:mod:`sandpic.order`), every random choice from the run's one
generator, flip after flip.
"""

from __future__ import annotations

from pathlib import Path

from sandpic.grains import Deposit, GrainField
from sandpic.scene import Scene

__all__ = ["flip_path", "turn_over"]


def turn_over(scene: Scene, grains: GrainField, deposit: Deposit) -> GrainField:
    """The grains of ``deposit`` (a pour of ``grains``) with the frame turned over: the
    next flip's initialization region (module docstring).

    Examples
    --------
    >>> import numpy as np
    >>> from sandpic.scene import Window
    >>> grains = GrainField(np.array([1.5]), np.array([0.5]), np.array([2], np.uint8),
    ...                     np.array([3], np.uint8), np.zeros(1, np.int16))
    >>> pile = Deposit(np.array([1.5]), np.array([9.5]), np.zeros(1, np.uint8),
    ...                np.zeros(1, np.int64), np.zeros(4), 0, 0, 0.0, "heightfield")
    >>> turned = turn_over(Scene(window=Window(4, 10, 2)), grains, pile)
    >>> float(turned.x[0]), float(turned.y[0]), int(turned.cls[0]), int(turned.colour[0])
    (2.5, 0.5, 2, 3)
    """
    width, height = scene.window.width, scene.window.height
    return GrainField(
        x=width - deposit.x,
        y=height - deposit.y,
        cls=grains.cls,
        colour=grains.colour,
        region=grains.region,
    )


def flip_path(output: Path, flip: int) -> Path:
    """Where a command writes flip ``flip``'s picture (from 1) beside ``output``, the last
    flip's: ``out.png`` -> ``out-2.png``."""
    return output.with_name(f"{output.stem}-{flip}{output.suffix}")
