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
  raise ``H_f``, whose top is the static polyline. A grain squeezed into another by more
  than ``SQUEEZED`` of a diameter (the weight of a deep heap in the solver presses it) is
  not at rest: it is not made static, nor covered by grains leaving the solver, until the
  solver has pushed it out (fixed, it would keep the overlap for good), for at most
  ``SQUEEZED_CYCLES`` cycles in a row: a squeeze that lasts is the steady weight of a deep
  heap, and holding it back kept the heap in the solver and deepened it (Fig. 17 did not
  finish). A static grain squeezed later may still be fixed: holding those back too cost
  far more than it mended (``benchmarks/physics-notes.md``, "Squeezed grains").

In ``bcre`` and ``three_layer`` a grain in free flight is advanced in closed form
(:class:`~sandpic.physics.release.Flights`, the same update pymunk would apply) and handed
to the solver a few pixels above the pile; flying grains do not collide with each other.
A run ends when every grain is released and landed and all but ``physics.rest_fraction``
of the grains (rounded down: none in a small scene) are slower than the static
threshold, or ``physics.settle_steps`` after the last landing.

:func:`run` runs the model named; :data:`sandpic.physics.MODELS` registers it under
each name of :data:`NAMES`.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from sandpic import frames
from sandpic.grains import Cells, Deposit, GrainField, Layer, Progress, Schedule
from sandpic.physics.layers import Envelope, column_of, fixed_mask, raise_to, static_mask
from sandpic.physics.release import Flights, launch_velocity
from sandpic.physics.world import World, stepping
from sandpic.scene import Scene

__all__ = ["NAMES", "run"]

#: The pymunk deposit models.
NAMES = ("full", "bcre", "three_layer")
#: Flying grains are handed to the solver this many px above the pile.
LANDING_MARGIN = 3.0
#: Landings are checked every this many steps (the margin covers the travel in between).
LANDING_EVERY = 4
#: A solver grain falling slower than this fraction of the terminal speed has landed.
LANDED = 0.3
#: Largest overlap, as a fraction of the touching distance, of a grain entering the solver.
ENTRY_OVERLAP = 0.05
#: Most rounds of lifting grains entering the solver clear of each other.
LIFT_ROUNDS = 100
#: Overlap, as a fraction of the smaller diameter, beyond which a grain is squeezed.
SQUEEZED = 0.2
#: Cycles in a row a grain may be held back as squeezed; after that the solver is not
#: pushing it out (the steady weight of a deep heap), and holding it only deepens the heap.
SQUEEZED_CYCLES = 5
#: Lift, px, after which the grains near a lifted grain are looked up again.
LIFT_SLACK = 2.0


def run(
    model: str,
    scene: Scene,
    grains: GrainField,
    cells: Cells,
    schedule: Schedule,
    *,
    rng: np.random.Generator,
    progress: Progress | None = None,
) -> Deposit:
    """Let the grains fall and pile with the pymunk model ``model`` (one of :data:`NAMES`).
    ``rng`` is unused: the release is deterministic and pymunk draws nothing at random."""
    start = time.perf_counter()
    p, W, H = scene.physics, scene.window.width, float(scene.window.height)
    steps = stepping(scene)
    radius = np.asarray(scene.diameter_px())[grains.cls] / 2.0
    mass = np.asarray(scene.grains.density)[grains.cls] * np.pi * radius**2
    world = World(scene, steps, radius, mass)
    pile = _Pile(world, grains, radius, steps.static_speed)
    vx = launch_velocity(scene, grains, cells, steps)
    n, order = len(grains), schedule.grain_order
    settled_top = np.zeros(W)  # column tops of the grains that left the solver
    slow_before = np.zeros(n, dtype=bool)  # bcre: slow at the previous cycle's end
    flights = (
        None
        if model == "full"
        else Flights(steps.gravity, steps.terminal, W, p.restitution, radius)
    )
    alpha = math.radians(p.static_angle_deg)
    thickness = p.static_thickness_mm / scene.window.mm_per_px
    released = t = last_landing = 0
    still_moving = int(p.rest_fraction * n)  # grains that may still move at the end
    every = scene.rendering.frame_cycles
    shots = [frames.snapshot(scene, grains, grains.x, grains.y, order)] if every else []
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
            if _land(world, flights, t, settled_top, radius, W, H):
                last_landing = t
        world.step()
        t += 1
        if t % p.cycle:
            continue
        g, x, y, ux, uy = world.state()
        if every and (t // p.cycle) % every == 0:
            shots.append(_snapshot(scene, grains, pile, flights, t, g, x, y, order))
        height, speed = H - y, np.hypot(ux, uy)
        pile.lift_out_of_hollows(g, x, height, speed)
        if model == "three_layer" and g.size:
            pile.classify(g, x, height, speed, alpha=alpha, thickness=thickness)
        elif model == "bcre" and g.size:
            # at rest: slow at this cycle's end and the last one's (not at a turning point)
            slow = speed < pile.threshold
            rest = slow & slow_before[g]
            slow_before[g] = slow
            if rest.any():
                pile.settle(g, x, height, speed, rest)
        inside = pile.layer[g] != Layer.FIXED
        g, x, y, ux, uy = g[inside], x[inside], y[inside], ux[inside], uy[inside]
        settled_top = pile.settled.column_tops()
        moving = np.hypot(ux, uy) >= pile.threshold
        flying = len(flights) if flights is not None else 0
        if progress is not None:  # done: released, landed and at rest (or fixed)
            fixed = int((pile.layer == Layer.FIXED).sum())
            counts = f"{released:,} released, {fixed:,} fixed, {len(world):,} in the solver"
            progress(f"simulate: {counts}", released - flying - int(moving.sum()), n)
        at_rest = int(moving.sum()) <= still_moving  # a few grains jitter for ever
        if released == n and not flying and (at_rest or t - last_landing > p.settle_steps):
            break
    if progress is not None:
        progress(
            f"simulate: {n:,} released, {int((pile.layer == Layer.FIXED).sum()):,} fixed", n, n
        )
    g, x, y, ux, uy = world.state()
    pile.x[g], pile.y[g] = x, y
    speed = np.hypot(ux, uy)
    resting = g[speed < pile.threshold]
    pile.layer[resting[pile.layer[resting] == Layer.DYNAMIC]] = Layer.STATIC
    surface = np.zeros(W)
    raise_to(surface, pile.x, H - pile.y + radius)
    if every:
        shots.append(frames.snapshot(scene, grains, pile.x, pile.y, order))
    return Deposit(
        x=pile.x,
        y=pile.y,
        layer=pile.layer,
        release_index=schedule.release_index(),
        surface=surface,
        steps=world.steps,
        body_steps=world.body_steps,
        wall_time=time.perf_counter() - start,
        model=model,
        max_speed=float(speed.max()) if speed.size else 0.0,
        frames=frames.stack(shots),
    )


def _snapshot(
    scene: Scene,
    grains: GrainField,
    pile: _Pile,
    flights: Flights | None,
    t: int,
    g: NDArray[np.int64],
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    order: NDArray[np.int64],
) -> NDArray[np.uint8]:
    """A frame of the window at step ``t``: grains not yet released where they started
    and fixed ones where they stopped (``pile``), the solver's grains ``g`` at ``(x, y)``,
    flying grains where their flight has taken them."""
    fx, fy = pile.x.copy(), pile.y.copy()
    fx[g], fy[g] = x, y
    if flights is not None and len(flights):
        ax, ay, _, _ = flights.at(t)
        fx[flights.grain], fy[flights.grain] = ax, ay
    return frames.snapshot(scene, grains, fx, fy, order)


def _land(
    world: World,
    flights: Flights,
    t: int,
    settled_top: NDArray[np.float64],
    radius: NDArray[np.float64],
    W: int,
    H: float,
) -> bool:
    """Hand the flying grains that near the pile to the solver, lifted clear of the grains
    there and of each other (:func:`_clear_of`): the part of a stream that overlapped in
    flight enters stacked, and queues in the solver. A flight that hit a side wall enters
    with the velocity it bounced off with (:class:`~sandpic.physics.release.Flights`).

    The pile is the settled grains (``settled_top``, per column) and the solver's grains
    that have been slowed (falling slower than ``LANDED`` of the terminal speed). Grains
    still falling at the terminal speed do not count: a flight cannot catch up with them,
    and counting them let the hand-over climb a falling stream, a margin above each grain
    handed over, so that a cell's whole stream entered the solver in mid-air (Fig. 17:
    29,000 bodies falling at the terminal speed 200 steps after the first landing)."""
    g, x, y, _, vy = world.state()
    slowed = vy < LANDED * world.terminal
    top = settled_top.copy()
    raise_to(top, x[slowed], H - y[slowed] + radius[g[slowed]])
    r = radius[flights.grain]
    fx, fy, fvy, fvx = flights.at(t)
    j = column_of(fx, W)
    below = np.maximum(top[j], np.maximum(top[np.maximum(j - 1, 0)], top[np.minimum(j + 1, W - 1)]))
    near = H - fy - r <= below + LANDING_MARGIN
    if not near.any():
        return False
    lifted = _clear_of(fx[near], fy[near], r[near], x, y, radius[g])
    landed = flights.land(near)
    world.add(landed, fx[near], lifted, fvx[near], fvy[near])
    return True


def _clear_of(
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    r: NDArray[np.float64],
    sx: NDArray[np.float64],
    sy: NDArray[np.float64],
    sr: NDArray[np.float64],
) -> NDArray[np.float64]:
    """The heights (window y) at which grains ``(x, y, r)`` entering the solver overlap
    neither the grains there ``(sx, sy, sr)`` nor each other by more than ``ENTRY_OVERLAP``
    of a diameter: in rounds, of every overlapping pair the grain entering higher up is
    lifted straight up onto the other (a grain already in the solver stays put), until none
    overlap or ``LIFT_ROUNDS`` rounds have passed (the solver then pushes the rest apart).

    Flights pass through each other (Eq. 2 aims a cell's grains at one outlet), so grains
    handed over together may lie inside one another; a few pixels above the pile the solver
    has no time to push them apart before they are buried (overlaps of 0.3-0.5 diameter
    were left in the hard cases)."""
    y, n = y.copy(), y.shape[0]
    reach = 2.0 * max(float(r.max()), float(sr.max()) if sr.size else 0.0)
    ax, ar = np.concatenate([x, sx]), np.concatenate([r, sr])
    solver = cKDTree(np.column_stack([sx, sy])) if sx.size else None
    pairs_at = np.full(n, np.inf)  # heights the candidate pairs were found at
    for _ in range(LIFT_ROUNDS):
        if (pairs_at - y).max() > LIFT_SLACK:  # lifted past the candidates found: find again
            i, j = _near_pairs(x, y, solver, reach + LIFT_SLACK)
            pairs_at = y.copy()
        ay = np.concatenate([y, sy])
        touching = ar[i] + ar[j]
        dx = np.abs(ax[i] - ax[j])
        over = np.hypot(dx, ay[i] - ay[j]) < touching * (1.0 - ENTRY_OVERLAP)
        if not over.any():
            break
        oi, oj, touching, dx = i[over], j[over], touching[over], dx[over]
        # i is new; lift it onto j, or j onto it if j is new and higher (ties: the later)
        swap = (oj < n) & ((ay[oj] < ay[oi]) | ((ay[oj] == ay[oi]) & (oj > oi)))
        upper, lower = np.where(swap, oj, oi), np.where(swap, oi, oj)
        np.minimum.at(y, upper, ay[lower] - np.sqrt(touching**2 - dx**2))
    return np.maximum(y, r)  # never above the window


def _near_pairs(
    x: NDArray[np.float64], y: NDArray[np.float64], solver: cKDTree | None, reach: float
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Pairs ``(i, j)`` within ``reach`` of each other, ``i`` one of the ``n`` grains at
    ``(x, y)`` and ``j`` another of them (``j > i``) or ``n`` + a grain of ``solver``."""
    n = x.shape[0]
    tree = cKDTree(np.column_stack([x, y]))
    i, j = tree.query_pairs(reach, output_type="ndarray").T
    if solver is None:
        return i, j
    near = tree.sparse_distance_matrix(solver, reach, output_type="ndarray")
    return np.concatenate([i, near["i"]]), np.concatenate([j, near["j"] + n])


class _Pile:
    """Every grain's layer and last known position, the per-column height fields ``H_s``
    and ``H_f``, and the envelope of the grains that left the solver, which the world's
    static polyline follows. Speeds under ``threshold`` (px per step) are at rest."""

    world: World
    layer: NDArray[np.uint8]
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    radius: NDArray[np.float64]
    threshold: float
    h_static: NDArray[np.float64]
    h_fixed: NDArray[np.float64]
    settled: Envelope
    squeezed_for: NDArray[np.int32]

    def __init__(
        self, world: World, grains: GrainField, radius: NDArray[np.float64], threshold: float
    ) -> None:
        width = int(world.width)
        self.world, self.radius, self.threshold = world, radius, threshold
        self.layer = np.full(len(grains), Layer.DYNAMIC, np.uint8)
        self.x, self.y = grains.x.copy(), grains.y.copy()
        self.h_static, self.h_fixed = np.zeros(width), np.zeros(width)
        self.settled = Envelope(width)
        self.squeezed_for = np.zeros(len(grains), np.int32)  # cycles in a row squeezed

    def classify(
        self,
        g: NDArray[np.int64],
        x: NDArray[np.float64],
        height: NDArray[np.float64],
        speed: NDArray[np.float64],
        *,
        alpha: float,
        thickness: float,
    ) -> None:
        """One pass of Algorithm 2 over the grains in the solver."""
        layer = self.layer
        squeezed = self._squeezed(g, x, height)  # not at rest: not made static, not covered
        self.squeezed_for[g] = np.where(squeezed, self.squeezed_for[g] + 1, 0)
        squeezed &= self.squeezed_for[g] <= SQUEEZED_CYCLES
        speed = np.where(squeezed, np.inf, speed)
        dynamic = layer[g] == Layer.DYNAMIC
        joins = dynamic & static_mask(
            x, height, speed, self.h_static, threshold=self.threshold, alpha=alpha
        )
        layer[g[joins]] = Layer.STATIC
        raise_to(self.h_static, x[joins], height[joins])
        static = layer[g] == Layer.STATIC
        fix = static & fixed_mask(x, height, self.h_static, self.h_fixed, thickness=thickness)
        if fix.any():
            left = self.settle(g, x, height, speed, fix)
            raise_to(self.h_fixed, x[left], height[left])

    def _squeezed(
        self, g: NDArray[np.int64], x: NDArray[np.float64], height: NDArray[np.float64]
    ) -> NDArray[np.bool_]:
        """Which solver grains overlap another grain (in the solver, or fixed at the top of
        the settled pile) or the floor by more than ``SQUEEZED`` of the smaller diameter:
        still pressed by the grains above, not yet at rest (fixed, they would keep the
        overlap for good)."""
        r = self.radius[g]
        reach = 2.0 * float(self.radius.max())
        fixed = np.flatnonzero(self.layer == Layer.FIXED)
        fx, fh = self.x[fixed], self.world.height - self.y[fixed]
        top = fh + self.radius[fixed] > self.settled.at(fx) - reach
        fixed, fx, fh = fixed[top], fx[top], fh[top]
        surface = cKDTree(np.column_stack([fx, fh])) if fixed.size else None
        i, j = _near_pairs(x, height, surface, reach)  # j >= len(g): a fixed grain
        ax, ah = np.concatenate([x, fx]), np.concatenate([height, fh])
        ar = np.concatenate([r, self.radius[fixed]])
        over = ar[i] + ar[j] - np.hypot(ax[i] - ax[j], ah[i] - ah[j])
        hard = over > SQUEEZED * 2.0 * np.minimum(ar[i], ar[j])
        squeezed = np.zeros(ax.shape[0], dtype=bool)
        squeezed[i[hard]] = squeezed[j[hard]] = True
        return squeezed[: g.shape[0]] | (height < (1.0 - 2.0 * SQUEEZED) * r)

    def lift_out_of_hollows(
        self,
        g: NDArray[np.int64],
        x: NDArray[np.float64],
        height: NDArray[np.float64],
        speed: NDArray[np.float64],
    ) -> None:
        """Put any grain whose centre lies under the static polyline back on top of it, at
        rest. Such a grain sits in a hollow of the settled pile, where the solver cannot
        see the grains that left (rare: the solver pushed it through a segment); it is not
        classified this cycle (its ``speed`` becomes infinite)."""
        floor = self.settled.at(x)
        hollow = height < floor
        if hollow.any():
            height[hollow] = floor[hollow] + self.radius[g[hollow]]
            speed[hollow] = np.inf
            self.world.place(g[hollow], x[hollow], self.world.height - height[hollow])

    def settle(
        self,
        g: NDArray[np.int64],
        x: NDArray[np.float64],
        height: NDArray[np.float64],
        speed: NDArray[np.float64],
        chosen: NDArray[np.bool_],
    ) -> NDArray[np.bool_]:
        """The ``chosen`` grains leave the solver for good (layer ``FIXED``), and with them
        every grain at rest that the raised envelope would rise above at its centre or
        half a radius to either side (a grain under a leaving one, or under its overhang),
        which would otherwise be buried. A covered grain that is not at rest is protected:
        the leaving grains over it stay for a later cycle, and are protected in turn.
        Returns the mask of grains that left."""
        radius = self.radius[g]
        tops = height + radius

        def beneath(envelope: Envelope) -> NDArray[np.bool_]:
            sides = np.maximum(envelope.at(x - radius / 2), envelope.at(x + radius / 2))
            return height < np.maximum(sides, envelope.at(x))

        slow = speed < self.threshold
        ignored = beneath(self.settled)  # already under the polyline: the solver's business
        kept = np.zeros_like(chosen)  # may not leave this cycle
        chosen = chosen.copy()
        while True:
            envelope = self.settled.copy()
            envelope.raise_over(x[chosen], height[chosen], radius[chosen])
            covered = ~chosen & ~ignored & beneath(envelope)
            protected = covered & (~slow | kept)
            if protected.any():
                stay = chosen & self._over(x, radius, tops, protected, height)
                if not stay.any():  # covered where the old polyline runs high: leave be
                    ignored |= protected
                chosen &= ~stay
                kept |= stay
                continue
            if not covered.any():
                break
            chosen |= covered
        left = g[chosen]
        self.world.remove(left)
        self.x[left], self.y[left] = x[chosen], self.world.height - height[chosen]
        self.layer[left] = Layer.FIXED
        self.settled = envelope
        self.world.set_floor(envelope.x, envelope.heights)
        return chosen

    def _over(
        self,
        x: NDArray[np.float64],
        radius: NDArray[np.float64],
        tops: NDArray[np.float64],
        protected: NDArray[np.bool_],
        height: NDArray[np.float64],
    ) -> NDArray[np.bool_]:
        """Grains whose disc reaches a knot next to a protected grain and rises above
        that grain's centre: the grains that would cover it."""
        guard = np.full(self.settled.x.shape[0], np.inf)  # lowest protected centre per knot
        for knot, reach in self.settled.knots_of(x[protected], radius[protected]):
            for side in (-1, 0, 1):
                near = np.clip(knot[reach] + side, 0, guard.shape[0] - 1)
                np.minimum.at(guard, near, height[protected][reach])
        over = np.zeros(x.shape[0], dtype=bool)
        for knot, reach in self.settled.knots_of(x, radius):
            over |= reach & (tops > guard[knot])
        return over
