"""The checks of the hard cases find what is wrong with a deposit."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from sandpic import parse_scene
from sandpic.initialize import initialize
from sandpic.physics import simulate
from sandpic.physics.stability import CASES, failures, small_scene
from sandpic.physics.units import stepping
from sandpic.pipeline import prepare


@pytest.fixture(scope="module")
def sound():
    scene = parse_scene(small_scene(model="bcre"))
    p = prepare(scene)
    return scene, p.grains, simulate(scene, p.grains, p.cells, p.schedule, rng=p.rng)


def test_a_sound_deposit_has_no_failures(sound) -> None:
    assert failures(*sound) == []


def test_each_fault_is_named(sound) -> None:
    scene, grains, deposit = sound
    x, y = deposit.x.copy(), deposit.y.copy()
    x[1], y[1] = x[0], y[0]  # two grains in one place
    x[2] = -5.0  # one outside the window
    found = failures(scene, grains, replace(deposit, x=x, y=y, max_speed=1.0))
    threshold = stepping(scene).static_speed
    assert found == [
        "1 grains outside the window",
        "overlap 1.00 diameter",
        f"not at rest ({1.0 / threshold:.1f} x the static speed)",
    ]
    y[3] = np.nan
    assert failures(scene, grains, replace(deposit, y=y)) == ["NaN positions"]
    keep = slice(1, None)
    lost = replace(deposit, x=x[keep], y=y[keep], release_index=deposit.release_index[keep])
    assert failures(scene, grains, lost) == ["1 grains lost"]


def test_the_cases_are_valid_scenes() -> None:
    for raw in CASES.values():
        assert len(initialize(parse_scene(raw), rng=np.random.default_rng(0))) > 0
