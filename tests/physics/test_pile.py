"""The settled pile of the bcre and three_layer models (:class:`~sandpic.physics.pile.Pile`)
on a real engine: which grains leave the solver (``settle`` and its covering rule), the grains
lifted out of hollows of the settled pile, and one pass of Algorithm 2 (``ThreeLayer.cycle``).

Grains are placed by hand: ``x`` and ``height`` (px above the floor) as the model reads
them at a cycle's end; all are 1 px wide (radius 0.5).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from sandpic import parse_scene
from sandpic.grains import GrainField, Layer
from sandpic.physics.engines import Engine, make_engine
from sandpic.physics.pile import Pile
from sandpic.physics.stability import small_scene
from sandpic.physics.three_layer import ThreeLayer
from sandpic.physics.units import stepping
from sandpic.scene import Scene

R = 0.5
FAST = 0.05  # px per step: moving (the static speed is 0.0024)


#: The scene of these tests: its window is 70 px high.
SCENE = parse_scene(small_scene(model="bcre"))
H = float(SCENE.window.height)


def pile_of(x, height, vx=None, scene: Scene = SCENE) -> tuple[Engine, Pile, np.ndarray]:
    """An engine holding grains ``0..n-1`` at ``x`` and ``height`` (at rest unless ``vx`` is
    given), the pile over it, and the grains' indices."""
    steps = stepping(scene)
    x, height = np.asarray(x, float), np.asarray(height, float)
    n = x.shape[0]
    radius = np.full(n, R)
    world = make_engine(scene, steps, radius, np.pi * radius**2)
    zero = np.zeros(n, np.uint8)
    grains = GrainField(x.copy(), H - height, zero, zero, np.zeros(n, np.int16))
    width = scene.window.width
    pile = bounded(Pile(world, grains, radius, steps.static_speed, width=width, height=H))
    g = np.arange(n)
    world.add(g, x, H - height, np.zeros(n) if vx is None else vx, np.zeros(n))
    return world, pile, g


def three_layer(pile: Pile, thickness_mm: float) -> ThreeLayer:
    """Algorithm 2's rules over ``pile``, slope limit 30 degrees, the static layer
    ``thickness_mm`` thick."""
    physics = replace(SCENE.physics, static_angle_deg=30.0, static_thickness_mm=thickness_mm)
    return ThreeLayer(replace(SCENE, physics=physics), pile)


def in_solver(world: Engine) -> list[int]:
    return world.state()[0].tolist()


def bounded(pile: Pile, rounds: int = 100) -> Pile:
    """``pile``, its ``settle`` failing after ``rounds`` rounds of protecting grains instead of
    looping for ever (a broken covering rule can cycle: protect a grain, hold back the grain
    over it, take that one along again). The real ``_over`` does the work; this only counts."""
    over, calls = pile._over, [0]

    def counted(*args, **kwargs):
        calls[0] += 1
        assert calls[0] <= rounds, f"settle protected grains {rounds} times: a cycle"
        return over(*args, **kwargs)

    pile._over = counted  # type: ignore[method-assign]
    return pile


def test_a_grain_at_rest_under_a_leaving_grain_leaves_with_it() -> None:
    """Grain 0 is chosen; grain 1 under it is at rest: the raised envelope would bury it,
    so it leaves too. Grain 2 beside them (2 px off) is not covered and stays. The world's
    floor then follows the envelope: a grain dropped on the pair rests on top of it."""
    world, pile, g = pile_of([10.0, 10.0, 12.0], [1.5, 0.5, 0.5])
    x, height = np.array([10.0, 10.0, 12.0]), np.array([1.5, 0.5, 0.5])
    left = pile.settle(g, x, height, np.zeros(3), np.array([True, False, False]))
    assert left.tolist() == [True, True, False]
    assert pile.layer.tolist() == [Layer.FIXED, Layer.FIXED, Layer.DYNAMIC]
    assert in_solver(world) == [2]
    assert pile.y[:2].tolist() == [H - 1.5, H - 0.5]
    assert pile.settled.at(np.array([10.0]))[0] == 2.0  # the top of grain 0
    # the static polyline is where the envelope is: a grain dropped on it rests on it
    world.remove(np.array([2]))
    drop, zero = np.array([2]), np.zeros(1)
    world.add(drop, np.array([10.0]), np.array([H - 4.0]), zero, zero)
    world.step(600)
    _, _, y, _, vy = world.state()
    assert abs(H - y[0] - 2.5) < 0.05  # the slop: 5 % of the smallest diameter
    assert abs(vy[0]) < 1e-3


def test_a_moving_grain_under_a_chosen_one_keeps_it_in_the_solver() -> None:
    """Grain 1 under the chosen grain 0 is moving: it may not be buried, so grain 0 stays
    in the solver this cycle (and so does grain 1). Grain 2, chosen far away, leaves: the
    protection holds back only the grains over the moving one."""
    world, pile, g = pile_of([10.0, 10.0, 40.0], [1.5, 0.5, 0.5])
    x, height = np.array([10.0, 10.0, 40.0]), np.array([1.5, 0.5, 0.5])
    speed = np.array([0.0, FAST, 0.0])
    left = pile.settle(g, x, height, speed, np.array([True, False, True]))
    assert left.tolist() == [False, False, True]
    assert pile.layer.tolist() == [Layer.DYNAMIC, Layer.DYNAMIC, Layer.FIXED]
    assert in_solver(world) == [0, 1]
    assert pile.settled.at(np.array([10.0]))[0] == 0.0  # nothing settled over the pair


def test_a_grain_kept_back_protects_the_grains_over_it_in_turn() -> None:
    """A staircase: grain 2 moves; grain 1, chosen, leans over it and stays; grain 0,
    chosen, reaches over grain 1 but not over grain 2. Grain 1 is at rest, but held back it
    is protected like a moving grain, so grain 0 stays too (it would otherwise be fixed
    over grain 1 and bury a grain still in the solver)."""
    x, height = np.array([11.8, 10.9, 10.0]), np.array([3.0, 1.5, 0.5])
    world, pile, g = pile_of(x, height)
    speed = np.array([0.0, 0.0, FAST])
    left = pile.settle(g, x, height, speed, np.array([True, True, False]))
    assert left.tolist() == [False, False, False]
    assert in_solver(world) == [0, 1, 2]
    # grain 2 alone at rest: the staircase leaves whole
    left = pile.settle(g, x, height, np.zeros(3), np.array([True, True, False]))
    assert left.tolist() == [True, True, True]


def test_a_grain_already_under_the_polyline_neither_leaves_nor_holds_back() -> None:
    """A grain whose centre the old polyline already runs over is the solver's business:
    moving, it does not keep the grain chosen over it in the solver; at rest, it is not
    taken along."""
    for speed in (0.0, FAST):
        world, pile, g = pile_of([20.0, 20.0], [2.5, 0.5])
        knots = np.abs(pile.settled.x - 20.0) <= 1.0
        pile.settled.heights[knots] = 1.0  # the polyline 1 px up over grain 1's centre
        x, height = np.array([20.0, 20.0]), np.array([2.5, 0.5])
        left = pile.settle(g, x, height, np.array([0.0, speed]), np.array([True, False]))
        assert left.tolist() == [True, False], speed
        assert in_solver(world) == [1]


def test_a_grain_in_a_hollow_of_the_settled_pile_is_put_back_on_top_at_rest() -> None:
    """Grain 0's centre lies under the static polyline (at 4 px over x = 30): it is moved
    onto it (height 4 + its radius), stopped in the world, and its speed made infinite so
    this cycle's Algorithm 2 leaves it dynamic. Grain 1, above the polyline, is untouched
    and, slow on flat ground, joins the static layer."""
    world, pile, g = pile_of([30.0, 10.0], [2.0, 6.0], vx=np.array([0.05, 0.03]))
    pile.settled.heights[:] = 4.0
    x, height, speed = np.array([30.0, 10.0]), np.array([2.0, 6.0]), np.array([0.05, 0.0])
    before = world.state()
    pile.lift_out_of_hollows(g, x, height, speed)
    assert height.tolist() == [4.5, 6.0]
    assert speed.tolist() == [np.inf, 0.0]
    _, wx, wy, wvx, wvy = world.state()
    assert (wx[0], wy[0], wvx[0], wvy[0]) == (30.0, H - 4.5, 0.0, 0.0)
    assert (wx[1], wy[1], wvx[1], wvy[1]) == tuple(v[1] for v in before[1:])
    three_layer(pile, 2.0).cycle(g, x, height, speed)  # 2 mm: 10 px
    assert pile.layer.tolist() == [Layer.DYNAMIC, Layer.STATIC]


def test_classify_makes_a_slow_column_static_and_fixes_its_deep_grains() -> None:
    """Five slow grains stacked on flat ground: all join the static layer and ``H_s`` rises
    to the top centre (4.5); with a 2 px thick layer the two lower than 4.5 - 2 are fixed:
    they leave the solver and ``H_f`` rises to the higher of them (1.5)."""
    x, height = np.full(5, 10.5), np.array([0.5, 1.5, 2.5, 3.5, 4.5])
    world, pile, g = pile_of(x, height)
    rules = three_layer(pile, 0.4)  # 0.4 mm: 2 px
    rules.cycle(g, x, height, np.zeros(5))
    f, s = Layer.FIXED, Layer.STATIC
    assert pile.layer.tolist() == [f, f, s, s, s]
    assert rules.h_static[10] == 4.5 and rules.h_fixed[10] == 1.5
    assert np.count_nonzero(rules.h_static) == 1 and np.count_nonzero(rules.h_fixed) == 1
    assert in_solver(world) == [2, 3, 4]
