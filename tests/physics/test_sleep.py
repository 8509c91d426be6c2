"""Sleeping grains (``physics.sleep``, :meth:`NumbaEngine.sleep
<sandpic.physics.engines.numba.NumbaEngine.sleep>`): a sleeping grain stays where it slept,
immovable, meets the others as a wall does, and wakes when a grain touching it moves at the
wake speed or faster; three_layer puts its static grains to sleep, and only it, on numba."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from sandpic import parse_scene
from sandpic.physics.engines.numba import NumbaEngine
from sandpic.physics.stability import small_scene
from sandpic.physics.units import stepping
from sandpic.scene import SceneError


def pair(y_top: float, vy_top: float) -> tuple[NumbaEngine, float]:
    """Grain 0 asleep mid-air at (30, 40), grain 1 above it at ``y_top`` falling at
    ``vy_top``; the wake speed is the scene's static speed."""
    scene = parse_scene(small_scene(model="three_layer"))
    s = stepping(scene)
    r = np.array([0.5, 0.5])
    e = NumbaEngine(scene, s, r, np.pi * r**2)
    e.add(
        np.arange(2),
        np.array([30.0, 30.0]),
        np.array([40.0, y_top]),
        np.zeros(2),
        np.array([0.0, vy_top]),
    )
    e.sleep(np.array([0]), wake_speed=s.static_speed)
    return e, s.static_speed


def test_a_sleeping_grain_hangs_where_it_slept_and_holds_a_grain_at_rest_on_it() -> None:
    """Asleep in mid-air, it does not fall; a grain set on top of it at rest comes to rest
    there (it moves less than the wake speed), and the sleeper does not wake."""
    e, _ = pair(39.0, 0.0)
    e.step(400)
    _, x, y, vx, vy = e.state()
    assert (x[0], y[0]) == (30.0, 40.0) and vx[0] == vy[0] == 0.0
    assert y[1] == pytest.approx(39.0, abs=0.06)  # on top (the slop left alone)
    assert e.woken().size == 0


def test_a_falling_grain_wakes_the_sleeper_it_hits_and_both_fall() -> None:
    e, _ = pair(30.0, 0.5)
    for _ in range(200):
        e.step()
        if e.woken().size:
            break
    else:
        pytest.fail("the sleeper never woke")
    e.step(200)
    _, _, y, _, _ = e.state()
    assert y[0] > 41.0  # awake, it falls


def test_sleepers_touch_neither_each_other_nor_the_walls() -> None:
    """Two sleepers overlapping each other and a wall stay put: no contact pushes them
    apart (one that did would move them by its bias)."""
    scene = parse_scene(small_scene(model="three_layer"))
    s = stepping(scene)
    r = np.array([0.5, 0.5])
    e = NumbaEngine(scene, s, r, np.pi * r**2)
    x, y = np.array([0.3, 0.9]), np.array([40.0, 40.0])
    e.add(np.arange(2), x, y, np.zeros(2), np.zeros(2))
    e.sleep(np.arange(2), wake_speed=s.static_speed)
    e.step(50)
    _, ex, ey, _, _ = e.state()
    assert np.array_equal(ex, x) and np.array_equal(ey, y)


RUN = """
import hashlib, numba
from sandpic import parse_scene
from sandpic.pipeline import run_scene
import sandpic.physics.engines.numba as engine
from sandpic.physics.stability import small_scene
engine.PARALLEL = 0
numba.set_num_threads({threads})
d = run_scene(parse_scene(small_scene(model="three_layer", sleep=True))).flips[-1].deposit
print(hashlib.sha256(d.x.tobytes() + d.y.tobytes() + d.layer.tobytes()).hexdigest())
"""


def test_three_layer_with_sleep_gives_the_same_bytes_on_one_and_two_threads() -> None:
    out = [
        subprocess.run(
            [sys.executable, "-c", RUN.format(threads=t)],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        for t in (1, 2)
    ]
    assert out[0] == out[1] and len(out[0].strip()) == 64


def test_three_layer_with_sleep_sleeps_and_wakes_grains() -> None:
    """On the small scene its static grains sleep, some wake, and the pile ends at rest."""
    import sandpic.physics.engines.numba as engine

    slept, woke = [], []
    sleep, woken = engine.NumbaEngine.sleep, engine.NumbaEngine.woken

    def counting_sleep(self, grains, *, wake_speed):  # type: ignore[no-untyped-def]
        slept.append(grains.size)
        sleep(self, grains, wake_speed=wake_speed)

    def counting_woken(self):  # type: ignore[no-untyped-def]
        w = woken(self)
        woke.append(w.size)
        return w

    from sandpic.pipeline import run_scene

    mp = pytest.MonkeyPatch()
    mp.setattr(engine.NumbaEngine, "sleep", counting_sleep)
    mp.setattr(engine.NumbaEngine, "woken", counting_woken)
    try:
        d = run_scene(parse_scene(small_scene(model="three_layer", sleep=True))).flips[-1].deposit
    finally:
        mp.undo()
    assert sum(slept) > 500 and sum(woke) > 0
    assert d.max_speed < stepping(parse_scene(small_scene(model="three_layer"))).static_speed * 10


@pytest.mark.parametrize(
    ("physics", "problem"),
    [
        ({"model": "full", "sleep": True}, "only three_layer puts grains to sleep, not full"),
        ({"model": "bcre", "sleep": True}, "only three_layer puts grains to sleep, not bcre"),
        (
            {"model": "three_layer", "engine": "pymunk", "sleep": True},
            "the pymunk engine does not put grains to sleep: use numba",
        ),
    ],
)
def test_a_model_or_engine_that_cannot_sleep_refuses_the_key(
    physics: dict[str, object], problem: str
) -> None:
    with pytest.raises(SceneError, match=r"physics\.sleep") as err:
        parse_scene(small_scene(**physics))
    assert problem in str(err.value)
