"""bcre's rest rule: a grain leaves the solver only when it is slower than the static
threshold at the ends of two cycles in a row, not at a turning point.

Tested through a real ``bcre`` run (the rule is :meth:`sandpic.physics.bcre.Bcre.cycle`): twelve
1 px grains fall straight down (their outlet spans the window, so no throw), 3 px apart,
from heights 1.1 px apart, onto the floor of a 40 x 60 window, and bounce with restitution
0.9: each bounce's top is a turning point, slower than the threshold for about 4 steps, and
with twelve grains landing at different steps some tops fall on a cycle end. Slow at that
one cycle end only, a grain must bounce on and come to rest on the floor. With the rule
read at one cycle end (``rest = slow``), 7 of the 12 were fixed in mid-air, 2 to 8 px up
(measured).
"""

from __future__ import annotations

import numpy as np

from sandpic import parse_scene
from sandpic.grains import Cells, GrainField, Layer, Schedule, ShapeKind
from sandpic.physics import simulate
from sandpic.physics.stability import small_scene

N = 12


def bouncing_deposit():
    raw = small_scene(model="bcre", restitution=0.9)
    raw["window"] = {"width": 40, "height": 60, "init_height": 16}
    scene = parse_scene(raw)
    x = 2.5 + 3.0 * np.arange(N)
    y = 30.0 - 1.1 * np.arange(N)  # different heights: different phases at cycle ends
    zero = np.zeros(N, np.uint8)  # class S1 (1 px), colour C1
    grains = GrainField(x, y, zero, zero, np.zeros(N, np.int16))
    one = np.ones(1)
    cells = Cells(
        np.array([ShapeKind.ELLIPSE], np.uint8),
        20 * one,  # centre
        20 * one,
        30 * one,  # semi-axes
        10 * one,
        0 * one,
        20 * one,  # outlet at x = 20, 75 px wide: every grain is over it
        40 * one,
        np.zeros(N, np.int32),
    )
    order = Schedule(np.zeros(1, np.int32), np.arange(N, dtype=np.int64))
    d = simulate(scene, grains, cells, order, rng=np.random.default_rng(0))
    return scene, grains, d


def test_a_grain_slow_at_the_top_of_a_bounce_is_not_settled_there() -> None:
    """Every grain ends on the floor (its centre within 0.5 px of a radius above it), none
    fixed in mid-air at the top of a bounce; most were settled (``FIXED``) once at rest on
    the floor, so the rule does settle grains at rest."""
    scene, grains, d = bouncing_deposit()
    radius = np.asarray(scene.diameter_px())[grains.cls] / 2.0
    above_floor = scene.window.height - d.y - radius
    assert above_floor.max() < 0.5, above_floor.round(2).tolist()
    assert np.allclose(d.x, grains.x)  # fell straight: nothing else moved them
    assert (d.layer == Layer.FIXED).sum() >= N // 2
