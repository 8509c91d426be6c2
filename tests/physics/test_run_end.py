"""The end of a body model's run (:func:`sandpic.physics.bodies.run`): ``physics.settle_steps`` and
``physics.rest_fraction`` each end it, on scenes built to need each one.

A run is checked at cycle ends (every ``physics.cycle`` = 40 steps) and ends at the first
one where every grain is released and landed and either at most
``int(rest_fraction * n)`` grains move (speed at least the static threshold) or more than
``settle_steps`` steps have passed since the last landing. The scenes are 120 grains (a
30 px wide region 4 px deep) released all at once, falling about 50 px: in ``full`` the
last release, and so the last "landing", is step 0.
"""

from __future__ import annotations

import numpy as np
import pytest

from sandpic import parse_scene, pipeline
from sandpic.grains import Deposit, Layer
from sandpic.physics import MODELS, simulate
from sandpic.physics.stability import small_scene
from sandpic.physics.units import stepping
from sandpic.scene import Scene

#: The body models.
NAMES = [name for name, model in MODELS.items() if model.engine]

CYCLE = 40


def deposit(model: str, **physics: object) -> tuple[Scene, Deposit]:
    raw = small_scene(model=model, release_rate=1000, cycle=CYCLE, **physics)
    raw["window"] = {"width": 30, "height": 60, "init_height": 4}
    raw["grains"] = {"jitter": 0.0}  # grains on a lattice bounce on their own, for long
    scene = parse_scene(raw)
    p = pipeline.prepare(scene)
    return scene, simulate(scene, p.grains, p.cells, p.schedule, rng=p.rng)


def moving(scene: Scene, d: Deposit) -> bool:
    return d.max_speed >= stepping(scene).static_speed


@pytest.mark.parametrize("model", NAMES)
def test_settle_steps_end_a_run_before_its_grains_rest(model: str) -> None:
    """Grains with restitution 0.9 bounce for more than 1,000 steps (they rest after 1,360
    to 1,480 steps with no limit): ``settle_steps`` 200 ends the run before, at the first
    cycle end more than 200 steps after the last landing, and 600 (ten cycles more) ends the
    same run exactly 400 steps later, both with grains still moving; in ``full`` (last
    landing at step 0) at step 240 for 200."""
    scene, short = deposit(model, restitution=0.9, settle_steps=200)
    _, long = deposit(model, restitution=0.9, settle_steps=600)
    assert moving(scene, short) and moving(scene, long)
    assert long.steps - short.steps == 400
    assert short.steps % CYCLE == 0
    if model == "full":
        assert short.steps == 240


def test_settle_steps_count_from_the_last_landing_not_the_start() -> None:
    """In the flight models the clock starts at the last landing (about step 400 here, the
    fall of 50 px at 0.16 px a step): ``settle_steps`` 0 ends the run at the first cycle end
    once every grain has landed, still moving, not at step 40."""
    scene, d = deposit("bcre", restitution=0.9, settle_steps=0)
    assert moving(scene, d)
    assert 300 < d.steps < 600


@pytest.mark.parametrize("model", NAMES)
def test_rest_fraction_one_ends_the_run_once_every_grain_has_landed(model: str) -> None:
    """``rest_fraction`` 1: any number may still move, so the run ends at the first cycle
    end once all grains are released and landed (in ``full``, step 40, every grain still
    falling), earlier than the same scene run to rest, with grains still moving."""
    scene, early = deposit(model, rest_fraction=1.0)
    _, rested = deposit(model)
    assert moving(scene, early) and not moving(scene, rested)
    assert early.steps < rested.steps
    if model == "full":
        assert early.steps == CYCLE
        assert (early.layer == Layer.DYNAMIC).all()  # none at rest when it ended


@pytest.mark.parametrize(("model", "fraction"), [("full", 0.3), ("bcre", 0.1)])
def test_rest_fraction_ends_the_run_at_the_first_cycle_end_with_few_enough_moving(
    model: str, fraction: float
) -> None:
    """``rest_fraction`` lets ``int(fraction * 120)`` grains (36 in ``full``, 12 in ``bcre``)
    move at the end: the run ends with some grains moving but no more than that; the same
    run cut one cycle earlier (by ``settle_steps``) had more moving, so the run did not end
    later than it had to. In ``full`` and ``bcre`` a grain left ``DYNAMIC`` at the end is one
    still moving (the resting ones turn ``STATIC``). The scenes are built for the pymunk
    engine (on numba no ``bcre`` grain of this one still moves at the end)."""
    scene, d = deposit(model, rest_fraction=fraction, engine="pymunk")
    allowed = int(fraction * 120)
    still = int((d.layer == Layer.DYNAMIC).sum())
    assert 0 < still <= allowed and moving(scene, d)
    # the first cycle end after the last landing, from a run ended by settle_steps 0
    _, first = deposit(model, rest_fraction=fraction, settle_steps=0, engine="pymunk")
    assert d.steps > first.steps, "ended as soon as it could: the test needs a later end"
    cut = d.steps - CYCLE - first.steps
    _, before = deposit(model, rest_fraction=fraction, settle_steps=cut)
    assert before.steps == d.steps - CYCLE
    assert int((before.layer == Layer.DYNAMIC).sum()) > allowed


def test_rest_fraction_is_rounded_down() -> None:
    """``int(rest_fraction * n)``: just under one grain's share lets none move, so the run
    ends exactly where it ends with ``rest_fraction`` 0, at rest (in ``bcre`` one grain still
    moves at the cycle end before: one allowed would end the run there)."""
    scene, almost = deposit("bcre", rest_fraction=0.99 / 120)
    _, none = deposit("bcre", rest_fraction=0.0)
    assert almost.steps == none.steps and not moving(scene, almost)
    assert np.array_equal(almost.y, none.y)
