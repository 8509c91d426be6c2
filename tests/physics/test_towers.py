"""No towers at the walls and no chains in the pile: the study's halftoned kind (small grains,
0.5 px), where every body model stood grains one on another while they started on one
vertical line per pixel column (``grains.jitter`` 0): wall columns 5.5 to 10.9 px above
their neighbour, and 11 or 12 columns inside standing more than 2 px above both neighbours.
"""

from __future__ import annotations

import numpy as np
import pytest

from sandpic.pipeline import run_scene
from sandpic.scene_file import load_scene

#: Most a column may stand above its neighbour(s), px: two large grains.
MOST = 2.0


#: The study's kinds of scene (``sweeps/speed-vs-error-converged.toml``).
KINDS = {
    "halftone": {"initialization.method": '"halftone"', "segmentation.method": '"ellipses"'},
    "mountains": {
        "initialization.method": '"tessellation"',
        "initialization.tessellation": '"rows"',
        "segmentation.method": '"ellipses"',
    },
    "pattern": {
        "initialization.method": '"tessellation"',
        "initialization.tessellation": '"strips"',
        "segmentation.method": '"pattern"',
    },
}


def surface(model: str, seed: int, kind: str = "halftone", **more: str) -> np.ndarray:
    sets = {
        "window.width": "250",
        "physics.engine": '"numba"',
        "physics.model": f'"{model}"',
        "seed": str(seed),
        "initialization.image": '"assets/fig16-desert.png"',
        **KINDS[kind],
        **more,
    }
    scene = load_scene("sweeps/scenes/study.toml", [f"{k}={v}" for k, v in sets.items()])
    return run_scene(scene).flips[-1].deposit.surface


@pytest.mark.parametrize(("model", "seed"), [("three_layer", 1), ("bcre", 3), ("full", 1)])
def test_no_wall_column_or_inner_column_stands_two_grains_above_its_neighbours(
    model: str, seed: int
) -> None:
    """The seeds whose wall towers were highest (three_layer 10.9 px at the left wall,
    bcre 5.5 px at the right, full 6.2 and 8.0 px)."""
    h = surface(model, seed)
    assert h[0] - h[1] <= MOST and h[-1] - h[-2] <= MOST
    spikes = h[1:-1] - np.maximum(h[:-2], h[2:])
    assert spikes.max() <= MOST


@pytest.mark.parametrize(
    ("model", "kind", "seed"), [("three_layer", "mountains", 3), ("bcre", "pattern", 5)]
)
def test_rotating_grains_stand_no_wall_column(model: str, kind: str, seed: int) -> None:
    """The study's highest wall columns of grains that do not rotate (three_layer 4.6 px at
    the left wall of the mountains kind, bcre 6.5 px at the pattern's): a disc that lands a
    little off the top of a stack pressed against the wall rolls off it when it can rotate
    (``physics.rolling_resistance``, here 0.5; docs/physics.md)."""
    h = surface(model, seed, kind, **{"physics.rolling_resistance": "0.5"})
    assert h[0] - h[1] <= MOST and h[-1] - h[-2] <= MOST


@pytest.mark.parametrize("seed", [1, pytest.param(2, marks=pytest.mark.slow)])
def test_fig14_stands_no_wall_column(seed: int) -> None:
    """Fig. 14 at 200 px under ``three_layer``, where a queue of grains stacked in the landing
    drifted onto the right wall: columns 27.7 px (seed 1) and 51.0 px (seed 2) above their
    neighbours before such stacks leaned away from the walls
    (:func:`sandpic.physics.bodies.off_the_walls`). Seed 2 runs twice as long as seed 1, the
    suite's longest test: with ``-m slow`` only."""
    sets = ["window.width=200", 'physics.model="three_layer"', 'physics.engine="numba"']
    scene = load_scene("sweeps/scenes/fig14-mountains.toml", [*sets, f"seed={seed}"])
    h = run_scene(scene).flips[-1].deposit.surface
    assert h[0] - h[1] <= MOST and h[-1] - h[-2] <= MOST
