"""The pymunk deposit models: ``full`` (reference), ``bcre`` (Sec. 8) and ``three_layer`` (8.1).

All three release the grains in the schedule's order, ``physics.release_rate`` per step,
with the launch velocity of Eq. 2 (:mod:`sandpic.physics.release`), and let them pile in
the same pymunk world (:mod:`sandpic.physics.world`). They differ in what stays in the
solver:

- ``full``: every released grain is a body until the end, its flight included.
- ``bcre``: the paper's two-layer baseline. Moving grains are bodies; grains slower than
  the static threshold at the end of two cycles in a row leave the solver and raise the
  settled pile, a height field the solver sees as a static polyline.
- ``three_layer``: Algorithm 2, once a cycle of ``physics.cycle`` steps. Landed grains are
  dynamic (``C_d``); slow ones on gentle slopes become static (``C_s``, still bodies) and
  raise ``H_s``; static grains more than ``static_thickness_mm`` under ``H_s`` where the
  static layer is that thick become fixed (``C_f``): they leave the solver for good and
  raise ``H_f``, whose top is the static polyline.

In ``bcre`` and ``three_layer`` a grain in free flight is advanced in closed form
(:class:`~sandpic.physics.release.Flights`, the same update pymunk would apply) and handed
to the solver a few pixels above the pile; flying grains do not collide with each other.
A run ends when every grain is released and landed and every body is slower than the
static threshold, or ``physics.settle_steps`` after the last landing.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from sandpic.grains import Cells, Deposit, GrainField, Layer, Schedule
from sandpic.physics.layers import column_of, cover, fixed_mask, raise_to, static_mask
from sandpic.physics.release import Flights, launch_velocity
from sandpic.physics.world import World, polyline_height, stepping
from sandpic.scene import Scene

__all__ = ["bcre", "full", "three_layer"]

Progress = Callable[[str, int, int], None]

#: Flying grains are handed to the solver this many px above the pile.
LANDING_MARGIN = 3.0
#: Landings are checked every this many steps (the margin covers the travel in between).
LANDING_EVERY = 4


def full(
    scene: Scene,
    grains: GrainField,
    cells: Cells,
    schedule: Schedule,
    *,
    rng: np.random.Generator,
    progress: Progress | None = None,
) -> Deposit:
    """Reference model: every released grain stays in pymunk."""
    return _run("full", scene, grains, cells, schedule, progress)


def bcre(
    scene: Scene,
    grains: GrainField,
    cells: Cells,
    schedule: Schedule,
    *,
    rng: np.random.Generator,
    progress: Progress | None = None,
) -> Deposit:
    """Two-layer baseline: moving grains in pymunk, the settled pile a height field."""
    return _run("bcre", scene, grains, cells, schedule, progress)


def three_layer(
    scene: Scene,
    grains: GrainField,
    cells: Cells,
    schedule: Schedule,
    *,
    rng: np.random.Generator,
    progress: Progress | None = None,
) -> Deposit:
    """The paper's model: dynamic, static and fixed layers (Algorithm 2)."""
    return _run("three_layer", scene, grains, cells, schedule, progress)


def _run(
    model: str,
    scene: Scene,
    grains: GrainField,
    cells: Cells,
    schedule: Schedule,
    progress: Progress | None,
) -> Deposit:
    start = time.perf_counter()
    p, W, H = scene.physics, scene.window.width, float(scene.window.height)
    steps = stepping(scene)
    radius = np.asarray(scene.diameter_px())[grains.cls] / 2.0
    mass = np.asarray(scene.grains.density)[grains.cls] * np.pi * radius**2
    world = World(scene, steps, radius, mass)
    vx = launch_velocity(scene, grains, cells, steps)
    n, order = len(grains), schedule.grain_order
    x_end, y_end = grains.x.copy(), grains.y.copy()
    layer = np.full(n, Layer.DYNAMIC, np.uint8)
    h_static, h_fixed = np.zeros(W), np.zeros(W)
    settled_top = np.zeros(W)  # top of the grains that left the solver, per column
    top = np.zeros(W)  # pile top seen by flying grains, refreshed once a cycle
    slow_before = np.zeros(n, dtype=bool)  # bcre: slow at the previous cycle's end
    flights = None if model == "full" else Flights(steps.gravity, steps.terminal)
    alpha = math.radians(p.static_angle_deg)
    thickness = p.static_thickness_mm / scene.window.mm_per_px
    quiet = steps.static_speed  # a grain the settled pile covers must be this slow
    released = t = last_landing = 0
    while True:
        if released < n:
            batch = order[released : released + p.release_rate]
            released += batch.shape[0]
            if flights is None:
                world.add(batch, grains.x[batch], grains.y[batch], vx[batch], np.zeros(batch.size))
            else:
                flights.launch(batch, grains.x[batch], grains.y[batch], vx[batch], t)
            last_landing = t
        if flights is not None and len(flights) and t % LANDING_EVERY == 0:
            if _land(world, flights, t, top, radius, W, H):
                last_landing = t
        world.step()
        t += 1
        if t % p.cycle:
            continue
        g, x, y, ux, uy = world.state()
        height, speed = H - y, np.hypot(ux, uy)
        _lift_out_of_hollows(world, g, x, height, speed, radius, settled_top)
        if model == "three_layer" and g.size:
            _three_layer(
                world,
                g,
                x,
                height,
                speed,
                layer,
                h_static,
                h_fixed,
                settled_top,
                x_end,
                y_end,
                radius,
                steps.static_speed,
                alpha,
                thickness,
                quiet,
            )
        elif model == "bcre" and g.size:
            # at rest: slow at this cycle's end and the last one's (not at a turning point)
            rest = (speed < steps.static_speed) & slow_before[g]
            slow_before[g] = speed < steps.static_speed
            if rest.any():
                left = _settle(
                    world, g, x, height, speed, rest, radius, settled_top, x_end, y_end, quiet
                )
                layer[g[left]] = Layer.FIXED
        inside = layer[g] != Layer.FIXED
        g, x, y, ux, uy = g[inside], x[inside], y[inside], ux[inside], uy[inside]
        top = np.maximum(settled_top, _column_max(x, H - y + radius[g], W))
        if progress is not None:
            fixed = int((layer == Layer.FIXED).sum())
            progress(f"simulate: {fixed:,} fixed, {len(world):,} in the solver", released, n)
        flying = len(flights) if flights is not None else 0
        at_rest = not g.size or float(np.hypot(ux, uy).max()) < steps.static_speed
        if released == n and not flying and (at_rest or t - last_landing > p.settle_steps):
            break
    g, x, y, ux, uy = world.state()
    x_end[g], y_end[g] = x, y
    speed = np.hypot(ux, uy)
    resting = g[speed < steps.static_speed]
    layer[resting[layer[resting] == Layer.DYNAMIC]] = Layer.STATIC
    surface = _column_max(x_end, H - y_end + radius, W)
    return Deposit(
        x=x_end,
        y=y_end,
        layer=layer,
        release_index=schedule.release_index(),
        surface=surface,
        steps=world.steps,
        body_steps=world.body_steps,
        wall_time=time.perf_counter() - start,
        model=model,
        max_speed=float(speed.max()) if speed.size else 0.0,
    )


def _land(
    world: World,
    flights: Flights,
    t: int,
    top: NDArray[np.float64],
    radius: NDArray[np.float64],
    W: int,
    H: float,
) -> bool:
    """Hand the flying grains that near the pile to the solver; ``top`` rises over them."""
    r = radius[flights.grain]
    fx, fy, fvy = flights.at(t)
    wall = (fx < r) | (fx > W - r)  # a grain thrown at a wall slides down it
    fx = np.clip(fx, r, W - r)
    j = column_of(fx, W)
    below = np.maximum(top[j], np.maximum(top[np.maximum(j - 1, 0)], top[np.minimum(j + 1, W - 1)]))
    near = H - fy - r <= below + LANDING_MARGIN
    if not near.any():
        return False
    vx = np.where(wall, 0.0, flights.vx)[near]
    landed = flights.land(near)
    world.add(landed, fx[near], fy[near], vx, fvy[near])
    raise_to(top, fx[near], H - fy[near] + r[near])  # later grains land on these
    return True


def _three_layer(
    world: World,
    g: NDArray[np.int64],
    x: NDArray[np.float64],
    height: NDArray[np.float64],
    speed: NDArray[np.float64],
    layer: NDArray[np.uint8],
    h_static: NDArray[np.float64],
    h_fixed: NDArray[np.float64],
    settled_top: NDArray[np.float64],
    x_end: NDArray[np.float64],
    y_end: NDArray[np.float64],
    radius: NDArray[np.float64],
    threshold: float,
    alpha: float,
    thickness: float,
    quiet: float,
) -> None:
    """One classification pass of Algorithm 2 over the grains in the solver."""
    dynamic = layer[g] == Layer.DYNAMIC
    joins = dynamic & static_mask(x, height, speed, h_static, threshold=threshold, alpha=alpha)
    layer[g[joins]] = Layer.STATIC
    raise_to(h_static, x[joins], height[joins])
    static = layer[g] == Layer.STATIC
    fix = static & fixed_mask(x, height, h_static, h_fixed, thickness=thickness)
    if fix.any():
        left = _settle(world, g, x, height, speed, fix, radius, settled_top, x_end, y_end, quiet)
        raise_to(h_fixed, x[left], height[left])
        layer[g[left]] = Layer.FIXED


def _lift_out_of_hollows(
    world: World,
    g: NDArray[np.int64],
    x: NDArray[np.float64],
    height: NDArray[np.float64],
    speed: NDArray[np.float64],
    radius: NDArray[np.float64],
    settled_top: NDArray[np.float64],
) -> None:
    """Put any grain whose centre lies under the static polyline back on top of it, at
    rest. Such a grain sits in a hollow of the settled pile, where the solver cannot see
    the grains that left; it is rare (a grain slipping between a settling column and its
    neighbour) and it is not classified this cycle (its ``speed`` becomes infinite)."""
    floor = polyline_height(settled_top, x)
    hollow = height < floor
    if hollow.any():
        height[hollow] = floor[hollow] + radius[g[hollow]]
        speed[hollow] = np.inf
        world.place(g[hollow], x[hollow], world.height - height[hollow])


def _settle(
    world: World,
    g: NDArray[np.int64],
    x: NDArray[np.float64],
    height: NDArray[np.float64],
    speed: NDArray[np.float64],
    chosen: NDArray[np.bool_],
    radius: NDArray[np.float64],
    settled_top: NDArray[np.float64],
    x_end: NDArray[np.float64],
    y_end: NDArray[np.float64],
    quiet: float,
) -> NDArray[np.bool_]:
    """The ``chosen`` grains leave the solver for good, and with them every grain whose
    centre the static polyline would rise above: such a grain would be left in a hollow
    under it or pushed down into the pile. A grain so covered must be slower than
    ``quiet``; where one is not (or may not leave yet), its column and two on each side (a
    grain raises the polyline that far: :func:`~sandpic.physics.layers.cover` reaches the
    next column, a segment rests on its neighbours) wait for a later cycle, so no grain is
    frozen in mid-collision or buried alive. Returns the mask of grains that left."""
    width = settled_top.shape[0]
    col = column_of(x, width)
    waiting = np.zeros(width + 4, dtype=bool)  # padded: column j is waiting[j + 2]
    slow = speed < quiet
    chosen = chosen.copy()
    while True:
        chosen &= ~waiting[col + 2]
        top = settled_top.copy()
        cover(top, x[chosen], height[chosen], radius[g[chosen]])
        covered = ~chosen & (height < polyline_height(top, x))
        stuck = covered & (~slow | waiting[col + 2])
        if stuck.any():
            for shift in range(5):
                waiting[col[stuck] + shift] = True
            continue
        joining = covered & ~waiting[col + 2]
        if not joining.any():
            break
        chosen |= joining
    world.remove(g[chosen])
    x_end[g[chosen]], y_end[g[chosen]] = x[chosen], world.height - height[chosen]
    settled_top[:] = top
    world.set_floor(settled_top)
    return chosen


def _column_max(
    x: NDArray[np.float64], value: NDArray[np.float64], width: int
) -> NDArray[np.float64]:
    """Per-column maximum of ``value`` (0 where a column has no grain)."""
    out = np.zeros(width)
    if x.size:
        np.maximum.at(out, column_of(x, width), value)
    return out
