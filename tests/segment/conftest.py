"""Hand-built grains for the segmentation tests: one grain per pixel of each rectangle."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from sandpic.grains import GrainField

GridField = Callable[..., GrainField]


def _grid_field(*rects: tuple[int, int, int, int]) -> GrainField:
    """Grains at the pixel centres of each ``(x0, x1, y0, y1)``; region ``k`` for ``rects[k]``."""
    xs, ys, regions = [], [], []
    for k, (x0, x1, y0, y1) in enumerate(rects):
        j, i = np.mgrid[y0:y1, x0:x1]
        xs.append(i.ravel() + 0.5)
        ys.append(j.ravel() + 0.5)
        regions.append(np.full(i.size, k, np.int16))
    x = np.concatenate(xs).astype(np.float64)
    n = x.size
    zeros = np.zeros(n, np.uint8)
    return GrainField(
        x, np.concatenate(ys).astype(np.float64), zeros, zeros, np.concatenate(regions)
    )


@pytest.fixture
def grid_field() -> GridField:
    return _grid_field
