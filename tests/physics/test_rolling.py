"""Rotating grains (``physics.rolling_resistance``, numba): a disc set on another a little off
its top rolls off it, where a disc that cannot rotate is held there by friction; the rolling
resistance holds it while the offset is small enough; the models and engines without a
rotating solver refuse the key."""

from __future__ import annotations

import numpy as np
import pytest

from sandpic.physics.engines.numba import NumbaEngine
from sandpic.physics.stability import small_scene
from sandpic.physics.units import stepping
from sandpic.scene import SceneError, parse_scene


def drop_on_top(offset: float, rolling: float | None, *, steps: int = 2000) -> tuple[float, float]:
    """Two 1 px grains on the floor of a 40 x 40 window, the second set on the first,
    ``offset`` px to the right of its top, and stepped: how far right of the first, and how
    high above the floor (px, centre), the second ends."""
    raw = small_scene(model="full", engine="numba")
    raw["window"] = {"width": 40, "height": 40, "init_height": 8}
    if rolling is not None:
        raw["physics"]["rolling_resistance"] = rolling
    scene = parse_scene(raw)
    r = np.array([0.5, 0.5])
    e = NumbaEngine(scene, stepping(scene), r, np.pi * r**2)
    x, y = np.array([20.0, 20.0 + offset]), np.array([39.5, 38.5])
    e.add(np.arange(2), x, y, np.zeros(2), np.zeros(2))
    e.step(steps)
    _, x, y, _, _ = e.state()
    return float(x[1] - x[0]), float(40.0 - y[1])


@pytest.mark.parametrize("offset", [0.1, 0.3])
def test_a_disc_that_cannot_rotate_stays_on_another_within_the_friction_cone(
    offset: float,
) -> None:
    """Friction 0.4 holds a contact leaning up to atan(0.4) from the vertical: 0.37 px."""
    dx, height = drop_on_top(offset, None)
    assert height > 1.4 and abs(dx - offset) < 0.05


@pytest.mark.parametrize("offset", [0.1, 0.3])
def test_a_rotating_disc_rolls_off_another(offset: float) -> None:
    dx, height = drop_on_top(offset, 0.1)
    assert height < 0.6 and dx > 0.9


def test_rolling_resistance_holds_a_disc_a_little_off_the_top() -> None:
    """At 0.5 a disc 0.1 px off the top stays (its contact leans 6 degrees); at 0.3 px
    (17 degrees) it rolls off."""
    dx, height = drop_on_top(0.1, 0.5)
    assert height > 1.4 and abs(dx - 0.1) < 0.05
    assert drop_on_top(0.3, 0.5)[1] < 0.6


@pytest.mark.parametrize(
    ("physics", "problem"),
    [
        (
            {"model": "three_layer", "engine": "pymunk", "rolling_resistance": 0.1},
            "the pymunk engine's grains do not rotate: use numba",
        ),
        (
            {"model": "heightfield", "rolling_resistance": 0.1},
            "only for the body models (full, bcre, three_layer): heightfield has no solver",
        ),
    ],
)
def test_an_engine_or_model_that_cannot_rotate_refuses_the_key(
    physics: dict[str, object], problem: str
) -> None:
    with pytest.raises(SceneError, match=r"physics\.rolling_resistance") as err:
        parse_scene(small_scene(**physics))
    assert problem in str(err.value)
