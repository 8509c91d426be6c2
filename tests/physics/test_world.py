"""Every engine: removing grains leaves the others exactly as they were."""

from __future__ import annotations

import numpy as np
import pytest

from sandpic.physics.engines import ENGINES, Engine, make_engine
from sandpic.physics.units import stepping
from sandpic.scene import parse_scene


def settled_world(engine: str, n: int = 400) -> Engine:
    scene = parse_scene(
        {"window": {"width": 50, "height": 60, "init_height": 20}, "physics": {"engine": engine}}
    )
    radius = np.where(np.arange(n) % 3 == 0, 0.25, 0.5)
    world = make_engine(scene, stepping(scene), radius, 2.7 * np.pi * radius**2, engine=engine)
    g = np.arange(n)
    world.add(g, 0.6 + (g % 40) * 1.05, 59.4 - (g // 40) * 1.0, np.zeros(n), np.zeros(n))
    world.step(30)
    return world


@pytest.mark.parametrize("engine", sorted(ENGINES))
def test_removing_grains_keeps_the_others_in_place_and_in_motion(engine: str) -> None:
    world = settled_world(engine)
    before = world.state()
    gone = np.arange(0, 400, 7)
    world.remove(gone)
    after = world.state()
    kept = ~np.isin(before[0], gone)
    assert len(world) == 400 - gone.size
    for b, a in zip(before, after, strict=True):
        np.testing.assert_array_equal(b[kept], a)
    assert np.abs(after[4]).max() > 0  # the velocities came back too, not zeros


@pytest.mark.parametrize("engine", sorted(ENGINES))
def test_removed_grains_no_longer_support_the_pile(engine: str) -> None:
    world = settled_world(engine)
    bottom_row = np.arange(40)
    world.remove(bottom_row)
    world.step(400)
    g, _, y, _, _ = world.state()
    assert g.min() == 40
    assert y.max() > 59.0  # the second row fell to the floor
