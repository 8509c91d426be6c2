"""``physics.substeps``: a finer solver step at the same physics (sandpic.physics.units)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from sandpic.physics.engines.numba import NumbaEngine
from sandpic.physics.stability import small_scene
from sandpic.physics.units import stepping
from sandpic.pipeline import run_scene
from sandpic.scene import SceneError, parse_scene, scene_tree
from sandpic.sweep.plan import run_id


def _deposit(**physics: Any) -> Any:
    return run_scene(parse_scene(small_scene(**physics))).deposit


def _same(a: Any, b: Any) -> bool:
    return all(np.array_equal(getattr(a, name), getattr(b, name)) for name in ("x", "y", "layer"))


@pytest.mark.parametrize("model", ["full", "three_layer"])
def test_two_substeps_are_the_half_step_spelled_out(model: str) -> None:
    """``substeps = 2`` is, bit for bit, the half step at the same physics written out in
    today's keys (the recipe of the convergence study): half the fall speed a step and the
    real time a step, half the grains a step, twice the steps a cycle and of settling."""
    spelled = _deposit(
        model=model,
        step_fraction=0.225,
        step_seconds=0.008,
        release_rate=32,
        cycle=80,
        settle_steps=8000,
    )
    halved = _deposit(model=model, substeps=2)
    assert _same(halved, spelled)
    assert halved.steps == spelled.steps
    assert not _same(halved, _deposit(model=model))  # and it is another deposit


def test_one_substep_is_the_scene_without_the_key() -> None:
    plain = parse_scene(small_scene(model="full"))
    one = parse_scene(small_scene(model="full", substeps=1))
    assert scene_tree(one) == scene_tree(plain) and run_id(one) == run_id(plain)
    assert "substeps" not in scene_tree(plain)["physics"]
    two = parse_scene(small_scene(model="full", substeps=2))
    assert run_id(two) != run_id(plain)


def test_a_lone_grain_falls_as_far_in_a_second_at_any_substeps() -> None:
    """A grain dropped from rest in the numba engine for 4 s of real time (250 base steps)
    falls the same depth within 1 %, converging at first order (the semi-implicit Euler
    step): each halving of the step halves the change."""
    fallen = []
    for n in (1, 2, 4, 8):
        scene = parse_scene(small_scene(model="full", substeps=n))
        steps = stepping(scene)
        engine = NumbaEngine(scene, steps, np.array([0.5]), np.array([1.0]))
        engine.add(np.array([0]), np.array([30.0]), np.array([1.0]), np.zeros(1), np.zeros(1))
        engine.step(250 * n)
        fallen.append(float(engine.state()[2][0]) - 1.0)
    assert fallen[0] > 25.0  # it fell well past its terminal-speed knee (2 mm = 10 px)
    assert np.allclose(fallen, fallen[-1], rtol=1e-2)
    change = np.diff(fallen)
    assert np.allclose(change[:-1] / change[1:], 2.0, rtol=0.1)


@pytest.mark.parametrize("model", ["heightfield", "surface_flow"])
def test_substeps_are_refused_where_there_is_no_solver_step(model: str) -> None:
    with pytest.raises(SceneError, match=r"physics\.substeps: only for the body models"):
        parse_scene(small_scene(model=model, substeps=2))


@pytest.mark.parametrize("bad", [0, 65, 1.5])
def test_bad_substeps_are_refused_in_one_line(bad: Any) -> None:
    with pytest.raises(SceneError, match=r"physics\.substeps") as err:
        parse_scene(small_scene(model="full", substeps=bad))
    assert "\n" not in str(err.value)
