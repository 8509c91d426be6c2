"""The contract the deposit models rely on from an engine
(:class:`~sandpic.physics.engines.Engine`), run for every engine of
:data:`~sandpic.physics.engines.ENGINES`: ``add``, ``remove``, ``place``, ``state``,
``step`` and ``set_floor``, velocities in px per step, window px with y down from the
window's top. The terminal hold applies before each step: contacts within a step may leave
a component above ``c`` (with restitution 0.9, about 2 ``c`` after a step), and the next
step's hold clips it.
"""

from __future__ import annotations

import numpy as np
import pytest

from sandpic import parse_scene
from sandpic.physics.engines import ENGINES, Engine, make_engine
from sandpic.physics.layers import Envelope
from sandpic.physics.stability import small_scene
from sandpic.physics.units import stepping
from sandpic.scene import Scene

#: The name of the engine under test (the ``make`` fixture).
Make = str


@pytest.fixture(params=sorted(ENGINES))
def make(request: pytest.FixtureRequest) -> Make:
    return str(request.param)


def scene_of(**physics: object) -> Scene:
    """The 60 x 70 px window of the hard cases (1 px and 0.5 px grains)."""
    return parse_scene(small_scene(model="full", **physics))


def engine(make: Make, scene: Scene, radius) -> Engine:
    radius = np.asarray(radius, float)
    return make_engine(scene, stepping(scene), radius, np.pi * radius**2, engine=make)


#: Rounding allowed on ``c``: an engine may keep velocities in other units (pymunk: px per
#: second, so px per step is read back as ``v / DT * DT``, one ulp off).
ULP = 1e-12

SIGNS = [(1, 1), (1, -1), (-1, 1), (-1, -1), (1, 0), (0, -1)]


@pytest.mark.parametrize(("sx", "sy"), SIGNS)
def test_the_terminal_hold_clips_each_component_of_a_lone_grain_to_c(
    make: Make, sx: int, sy: int
) -> None:
    """A lone grain given 1,000 px a step (each sign) moves at most ``c`` a step in each
    component, and is clipped there, not stopped: it moves ``c`` across, and vertically
    ``c - G`` down or ``c`` up (the hold leaves room for gravity's step, after which it falls
    at ``c``); its velocity after the step is within ``c`` in each component."""
    scene = scene_of()
    s = stepping(scene)
    c, g = s.terminal, s.gravity
    world = engine(make, scene, [0.5])
    x0, y0 = 30.0, 35.0
    vx0, vy0 = np.array([sx * 1e3]), np.array([sy * 1e3])
    world.add(np.array([0]), np.array([x0]), np.array([y0]), vx0, vy0)
    world.step()
    _, x, y, vx, vy = (float(a[0]) for a in world.state())
    assert abs(vx) <= c + ULP and abs(vy) <= c + ULP
    assert abs(x - x0) <= c + ULP and abs(y - y0) <= c + ULP
    held_vy = {1: c - g, -1: -c, 0: 0.0}[sy]
    assert x - x0 == pytest.approx(sx * c, abs=1e-9)
    assert y - y0 == pytest.approx(held_vy, abs=1e-9)
    assert (vx, vy) == (pytest.approx(sx * c, abs=ULP), pytest.approx(held_vy + g, abs=ULP))


def test_a_falling_grain_reaches_c_and_stays_there(make: Make) -> None:
    """Dropped from rest, a grain gains ``G`` a step and then falls at ``c``, never faster."""
    scene = scene_of()
    s = stepping(scene)
    world = engine(make, scene, [0.5])
    world.add(np.array([0]), np.array([30.0]), np.array([1.0]), np.zeros(1), np.zeros(1))
    speeds = []
    for _ in range(200):
        world.step()
        speeds.append(float(world.state()[4][0]))
    knee = int(s.terminal / s.gravity)  # 125 steps at the defaults
    assert speeds[:knee] == pytest.approx(s.gravity * np.arange(1, knee + 1), abs=ULP)
    assert max(speeds) <= s.terminal + ULP
    assert speeds[-1] == pytest.approx(s.terminal, abs=ULP)


def pile(make: Make, scene: Scene, n: int = 400) -> Engine:
    """``n`` grains (a third 0.5 px, the rest 1 px) in rows 1.1 px apart, dropped from rest."""
    radius = np.where(np.arange(n) % 3 == 0, 0.25, 0.5)
    world = engine(make, scene, radius)
    g = np.arange(n)
    world.add(g, 0.6 + (g % 40) * 1.05, 40.4 - (g // 40) * 1.1, np.zeros(n), np.zeros(n))
    return world


def fastest_component(world: Engine, steps: int) -> float:
    top = 0.0
    for _ in range(steps):
        world.step()
        _, _, _, vx, vy = world.state()
        top = max(top, float(np.abs(vx).max()), float(np.abs(vy).max()))
    return top


def test_no_component_exceeds_c_while_a_pile_forms(make: Make) -> None:
    """400 grains falling onto each other at the defaults: after every step, every velocity
    component is within ``c``."""
    scene = scene_of()
    world = pile(make, scene)
    assert fastest_component(world, 700) <= stepping(scene).terminal + ULP


def floor(scene: Scene, height) -> tuple[np.ndarray, np.ndarray]:
    """The knots the models use (``Envelope``) at ``height(x)`` px above the floor, as
    ``set_floor`` takes them (window y)."""
    x = Envelope(scene.window.width).x
    return x, float(scene.window.height) - np.asarray(height(x), float)


def rest(world: Engine, steps: int = 900) -> tuple[np.ndarray, ...]:
    world.step(steps)
    return world.state()


@pytest.mark.parametrize("level", [0.0, 5.0, 12.25])
def test_a_grain_dropped_on_the_floor_polyline_rests_on_it(make: Make, level: float) -> None:
    """``set_floor`` at ``level`` px: a grain dropped from 10 px above it comes to rest
    with its centre at window y ``height - level - radius``, within the solver's slop (5 %
    of the smallest diameter: 0.025 px). Landing on the polyline's blocks nudges a grain
    sideways a little (up to 0.14 px measured, a grain over a knot; none on the bare floor):
    it must stay within a quarter pixel."""
    scene = scene_of()
    world = engine(make, scene, [0.5, 0.25])
    world.set_floor(*floor(scene, lambda x: np.full(x.shape, level)))
    h = float(scene.window.height)
    x0 = np.array([20.0, 40.0])
    world.add(np.array([0, 1]), x0, np.full(2, h - level - 10.0), *np.zeros((2, 2)))
    _, x, y, _, vy = rest(world)
    assert y == pytest.approx(h - level - np.array([0.5, 0.25]), abs=0.025)
    assert np.abs(x - x0).max() < 0.25
    assert np.abs(vy).max() < 1e-6


def test_set_floor_again_moves_the_polyline(make: Make) -> None:
    """The floor raised a second time (to 8 px over x < 30) and lowered (to 2 px beyond):
    grains dropped afterwards rest on the new heights, not the old 5 px."""
    scene = scene_of()
    world = engine(make, scene, [0.5, 0.5])
    world.set_floor(*floor(scene, lambda x: np.full(x.shape, 5.0)))
    world.set_floor(*floor(scene, lambda x: np.where(x < 30.0, 8.0, 2.0)))
    h = float(scene.window.height)
    world.add(np.array([0, 1]), np.array([15.0, 45.0]), np.full(2, h - 20.0), *np.zeros((2, 2)))
    _, _, y, _, _ = rest(world)
    assert y == pytest.approx([h - 8.5, h - 2.5], abs=0.025)


def test_a_grain_on_a_sloped_polyline_rests_where_its_disc_touches_it(make: Make) -> None:
    """On a 15-degree polyline (gentler than the friction angle, 21.8 degrees: it stays) a
    disc rests with its centre ``radius / cos(15)`` above the line under it."""
    scene = scene_of()
    slope = np.tan(np.radians(15.0))
    world = engine(make, scene, [0.5])
    world.set_floor(*floor(scene, lambda x: 2.0 + slope * x))
    h = float(scene.window.height)
    world.add(np.array([0]), np.array([30.0]), np.array([h - 20.0]), np.zeros(1), np.zeros(1))
    _, x, y, _, _ = rest(world)
    under = 2.0 + slope * float(x[0])
    assert h - float(y[0]) == pytest.approx(under + 0.5 / np.cos(np.radians(15.0)), abs=0.025)


def test_place_puts_grains_exactly_where_it_says_and_stops_them(make: Make) -> None:
    """``place`` moves grains to the given centres with zero velocity, bit for bit, and
    leaves the other grains as they were."""
    scene = scene_of()
    world = engine(make, scene, [0.5, 0.5, 0.25])
    g = np.arange(3)
    world.add(g, np.array([10.0, 20.0, 30.0]), np.full(3, 20.0), np.full(3, 0.1), np.full(3, 0.05))
    world.step(10)
    before = world.state()
    world.place(np.array([0, 2]), np.array([11.125, 33.3]), np.array([40.5, 12.0]))
    grain, x, y, vx, vy = world.state()
    assert grain.tolist() == [0, 1, 2]
    assert (x[[0, 2]].tolist(), y[[0, 2]].tolist()) == ([11.125, 33.3], [40.5, 12.0])
    assert vx[[0, 2]].tolist() == [0.0, 0.0] and vy[[0, 2]].tolist() == [0.0, 0.0]
    assert [float(a[1]) for a in (x, y, vx, vy)] == [float(a[1]) for a in before[1:]]


def test_add_state_and_remove_keep_grains_by_index(make: Make) -> None:
    """``state`` lists the grains added, sorted by grain index whatever order they came in,
    at the positions and velocities (px a step) given; ``remove`` takes exactly the given
    ones out."""
    scene = scene_of()
    world = engine(make, scene, np.full(6, 0.5))
    world.add(
        np.array([4, 1, 5]),
        np.array([40.0, 10.0, 50.0]),
        np.full(3, 9.0),
        np.array([0.04, 0.01, 0.05]),
        np.zeros(3),
    )
    world.add(
        np.array([0, 3]), np.array([5.0, 30.0]), np.full(2, 9.0), np.zeros(2), np.array([0.1, 0.03])
    )
    grain, x, y, vx, vy = world.state()
    assert grain.tolist() == [0, 1, 3, 4, 5] and len(world) == 5
    assert x.tolist() == [5.0, 10.0, 30.0, 40.0, 50.0] and (y == 9.0).all()
    assert vx == pytest.approx([0.0, 0.01, 0.0, 0.04, 0.05], abs=1e-15)
    assert vy == pytest.approx([0.1, 0.0, 0.03, 0.0, 0.0], abs=1e-15)
    world.remove(np.array([3, 0]))
    assert world.state()[0].tolist() == [1, 4, 5] and len(world) == 3
