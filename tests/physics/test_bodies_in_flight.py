"""``bcre`` with its grains bodies from their release (``physics.bodies_in_flight``): on the
study's pattern kind, where flights that pass through each other end the pattern some 4
degrees too steep (``benchmarks/bench_flights.py``), its slope comes down to ``full``'s;
only ``bcre`` takes the key."""

from __future__ import annotations

import pytest

from sandpic import parse_scene
from sandpic.metrics import slope_angle
from sandpic.physics.stability import small_scene
from sandpic.scene import SceneError
from tests.physics.test_towers import surface


def test_bodies_in_the_air_bring_the_patterns_slope_down() -> None:
    """Seed 1: 17.3 degrees with flights, 14.7 with bodies (``full``: 15.0)."""
    flights = slope_angle(surface("bcre", 1, "pattern"))
    bodies = slope_angle(surface("bcre", 1, "pattern", **{"physics.bodies_in_flight": "true"}))
    assert bodies < flights - 1.5, (flights, bodies)


def test_false_is_the_default_and_keeps_the_run_id() -> None:
    scene = parse_scene(small_scene(model="bcre", bodies_in_flight=False))
    assert scene.physics.bodies_in_flight is None
    assert scene == parse_scene(small_scene(model="bcre"))


@pytest.mark.parametrize(
    ("model", "problem"),
    [
        ("full", "full's grains are bodies from their release already"),
        ("three_layer", "three_layer's Algorithm 2 would classify the grains still falling"),
        ("heightfield", "heightfield has no solver"),
    ],
)
def test_only_bcre_takes_the_key(model: str, problem: str) -> None:
    with pytest.raises(SceneError, match=r"physics\.bodies_in_flight") as err:
        parse_scene(small_scene(model=model, bodies_in_flight=True))
    assert problem in str(err.value)
