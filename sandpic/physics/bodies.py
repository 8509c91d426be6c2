"""The body models' shared loop: grains released into an engine, landed and settled.

``full``, ``bcre`` and ``three_layer`` release the grains in the schedule's order,
``physics.release_rate`` per base step, with the launch velocity of Eq. 2
(:mod:`sandpic.physics.release`), and let them pile in the engine that
``physics.engine`` names (:mod:`sandpic.physics.engines`). They differ in their
:class:`Rules`: whether flights are bodies, and what happens to the grains in the solver at
the end of each cycle of ``physics.cycle`` base steps (:mod:`~sandpic.physics.full`,
:mod:`~sandpic.physics.bcre`, :mod:`~sandpic.physics.three_layer`).

When the rules let grains fly (``three_layer``, and ``bcre`` unless
``physics.bodies_in_flight``), a grain in free flight is advanced in closed form
(:class:`~sandpic.physics.release.Flights`, the same update an engine applies to a lone
body) and handed to the solver a few pixels above the pile; flying grains do not collide
with each other. A run ends when every grain is released and landed and all but
``physics.rest_fraction`` of the grains (rounded down: none in a small scene) are slower
than the static threshold, or ``physics.settle_steps`` base steps after the last landing.
A base step is ``physics.substeps`` solver steps (:mod:`sandpic.physics.units`).

Frames (``rendering.frame_cycles``) are handed to ``record`` as every grain's position:
grains not yet released where they started, fixed ones where they stopped, the solver's
grains where it has them, flying grains where their flight has taken them.
"""

from __future__ import annotations

import math
import time
from typing import TypeAlias

import numba
import numpy as np
from numpy.typing import NDArray

from sandpic.grains import Cells, Deposit, GrainField, Layer, Progress, Recorder, Schedule
from sandpic.physics.engines import Engine, make_engine
from sandpic.physics.layers import raise_to
from sandpic.physics.neighbours import bin_on_grid, each_grain, jit, threads_for
from sandpic.physics.pile import Pile
from sandpic.physics.release import Flights, class_fall, launch_velocity
from sandpic.physics.units import stepping
from sandpic.scene import Scene

__all__ = [
    "ENTRY_OVERLAP",
    "LANDED",
    "LANDING_EVERY",
    "LANDING_MARGIN",
    "WALL_LEAN",
    "WALL_REACH",
    "Rules",
    "clear_of",
    "off_the_walls",
    "run",
]  # fmt: skip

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
#: A grain lifted as it enters the solver within this many of its diameters of a side wall
#: (from touching it) leans away from the wall (:func:`off_the_walls`) ...
WALL_REACH = 8.0
#: ... by this much of its lift: the tangent of 30 degrees from the vertical.
WALL_LEAN = math.tan(math.radians(30.0))

F8: TypeAlias = NDArray[np.float64]
I8: TypeAlias = NDArray[np.int64]


class Rules:
    """What a body model does beyond the shared loop: a subclass per model, made once a
    run as ``cls(scene, pile)``. ``flies``: flights are advanced in closed form and land
    (else every released grain is a body at once). :meth:`cycle` is called at the end of
    every cycle with the grains in the solver (none fixed, at least one), their ``x``,
    height above the floor and speed (px per step; infinite for a grain that must not
    count as at rest this cycle)."""

    flies = True

    def __init__(self, scene: Scene, pile: Pile) -> None:
        self.scene, self.pile = scene, pile

    def cycle(
        self,
        g: NDArray[np.int64],
        x: NDArray[np.float64],
        height: NDArray[np.float64],
        speed: NDArray[np.float64],
    ) -> None:
        """Nothing: every grain stays in the solver."""


def run(
    rules: type[Rules],
    scene: Scene,
    grains: GrainField,
    cells: Cells,
    schedule: Schedule,
    *,
    rng: np.random.Generator,
    progress: Progress | None = None,
    record: Recorder | None = None,
) -> Deposit:
    """Let the grains fall and pile in the scene's engine under ``rules`` (module
    docstring). ``rng`` is unused: the release is deterministic and the engines draw
    nothing at random. ``record`` gets a frame's positions every
    ``rendering.frame_cycles`` cycles, the first and the last included."""
    start = time.perf_counter()
    p, W, H = scene.physics, scene.window.width, float(scene.window.height)
    steps = stepping(scene)
    radius = np.asarray(scene.diameter_px())[grains.cls] / 2.0
    mass = np.asarray(scene.grains.density)[grains.cls] * np.pi * radius**2
    terminal, gravity = class_fall(scene, steps, grains.cls)
    fall = None if isinstance(terminal, float) else (terminal, np.asarray(gravity))
    engine = make_engine(scene, steps, radius, mass, fall=fall)
    pile = Pile(engine, grains, radius, steps.static_speed, width=W, height=H)
    model = rules(scene, pile)
    vx = launch_velocity(scene, grains, cells, steps)
    n, order = len(grains), schedule.grain_order
    settled_top = np.zeros(W)  # column tops of the grains that left the solver
    flights = (
        Flights(gravity, terminal, W, p.restitution, radius, friction=p.friction)
        if model.flies and not p.bodies_in_flight
        else None
    )
    released = t = last_landing = 0
    still_moving = int(p.rest_fraction * n)  # grains that may still move at the end
    every = scene.rendering.frame_cycles if record is not None else 0
    if record is not None and every:
        record(grains.x, grains.y)
    while True:
        batch = order[released : steps.released_by(t, p.release_rate)]
        if batch.size:
            released += batch.shape[0]
            if flights is None:
                engine.add(batch, grains.x[batch], grains.y[batch], vx[batch], np.zeros(batch.size))
            else:
                flights.launch(batch, grains.x[batch], grains.y[batch], vx[batch], t)
            last_landing = t
        if flights is not None and len(flights) and t % LANDING_EVERY == 0:
            if _land(engine, flights, t, settled_top, radius, terminal, H):
                last_landing = t
        engine.step()
        t += 1
        if t % steps.cycle:
            continue
        g, x, y, ux, uy = engine.state()
        if record is not None and every and (t // steps.cycle) % every == 0:
            record(*_positions(pile, flights, t, g, x, y))
        height, speed = H - y, np.hypot(ux, uy)
        pile.lift_out_of_hollows(g, x, height, speed)
        if g.size:
            model.cycle(g, x, height, speed)
        inside = pile.layer[g] != Layer.FIXED
        g, x, y, ux, uy = g[inside], x[inside], y[inside], ux[inside], uy[inside]
        settled_top = pile.settled.column_tops()
        moving = np.hypot(ux, uy) >= pile.threshold
        flying = len(flights) if flights is not None else 0
        if progress is not None:  # done: released, landed and at rest (or fixed)
            fixed = int((pile.layer == Layer.FIXED).sum())
            counts = f"{released:,} released, {fixed:,} fixed, {len(engine):,} in the solver"
            progress(f"simulate: {counts}", released - flying - int(moving.sum()), n)
        at_rest = int(moving.sum()) <= still_moving  # a few grains jitter for ever
        if released == n and not flying and (at_rest or t - last_landing > steps.settle_steps):
            break
    if progress is not None:
        progress(
            f"simulate: {n:,} released, {int((pile.layer == Layer.FIXED).sum()):,} fixed", n, n
        )
    g, x, y, ux, uy = engine.state()
    pile.x[g], pile.y[g] = x, y
    speed = np.hypot(ux, uy)
    resting = g[speed < pile.threshold]
    pile.layer[resting[pile.layer[resting] == Layer.DYNAMIC]] = Layer.STATIC
    surface = np.zeros(W)
    raise_to(surface, pile.x, H - pile.y + radius)
    if record is not None and every:
        record(pile.x, pile.y)
    return Deposit(
        x=pile.x,
        y=pile.y,
        layer=pile.layer,
        release_index=schedule.release_index(),
        surface=surface,
        steps=engine.steps,
        body_steps=engine.body_steps,
        wall_time=time.perf_counter() - start,
        model=p.model,
        max_speed=float(speed.max()) if speed.size else 0.0,
    )


def _positions(
    pile: Pile,
    flights: Flights | None,
    t: int,
    g: NDArray[np.int64],
    x: NDArray[np.float64],
    y: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Every grain's position at step ``t``: grains not yet released where they started
    and fixed ones where they stopped (``pile``), the solver's grains ``g`` at ``(x, y)``,
    flying grains where their flight has taken them."""
    fx, fy = pile.x.copy(), pile.y.copy()
    fx[g], fy[g] = x, y
    if flights is not None and len(flights):
        ax, ay, _, _ = flights.at(t)
        fx[flights.grain], fy[flights.grain] = ax, ay
    return fx, fy


def _land(
    engine: Engine,
    flights: Flights,
    t: int,
    settled_top: NDArray[np.float64],
    radius: NDArray[np.float64],
    terminal: float | NDArray[np.float64],
    H: float,
) -> bool:
    """Hand the flying grains that near the pile to the solver, lifted clear of the grains
    there and of each other (:func:`clear_of`): the part of a stream that overlapped in
    flight enters stacked, and queues in the solver; near a side wall the stack leans away
    from it (:func:`off_the_walls`). A flight that hit a side wall enters with the velocity
    it bounced off with (:class:`~sandpic.physics.release.Flights`).

    The pile is the settled grains (``settled_top``, per column) and the solver's grains
    that have been slowed (falling slower than ``LANDED`` of the terminal speed). Grains
    still falling at the terminal speed do not count: a flight cannot catch up with them,
    and counting them let the hand-over climb a falling stream, a margin above each grain
    handed over, so that a cell's whole stream entered the solver in mid-air (Fig. 17:
    29,000 bodies falling at the terminal speed 200 steps after the first landing)."""
    g, x, y, _, vy = engine.state(by_grain=False)
    per_grain = isinstance(terminal, np.ndarray)
    top = settled_top.copy()
    _raise_by_slowed(top, g, x, y, vy, radius, np.atleast_1d(terminal), per_grain, H)
    fx, fy, fvy, fvx = flights.at(t)
    near = np.empty(fx.shape[0], np.bool_)
    if not _near_pile(fx, fy, flights.grain, radius, top, H, near):
        return False
    r = radius[flights.grain[near]]
    ex, ey = fx[near], fy[near]
    lifted = clear_of(ex, ey, r, x, y, radius[g])
    leaned = off_the_walls(ex, ey, lifted, r, top.shape[0])
    if leaned is not None:
        ex = leaned
        lifted = clear_of(ex, ey, r, x, y, radius[g])
    landed = flights.land(near)
    engine.add(landed, ex, lifted, fvx[near], fvy[near])
    return True


def off_the_walls(
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    lifted: NDArray[np.float64],
    r: NDArray[np.float64],
    width: int,
) -> NDArray[np.float64] | None:
    """Where the grains entering the solver at ``(x, y)`` and lifted to ``lifted`` by
    :func:`clear_of` enter instead near a side wall: each one lifted within ``WALL_REACH``
    diameters of a wall (from touching it) moves away from the wall by ``WALL_LEAN`` of its
    lift, staying inside the window ``width`` px wide; ``None`` when no grain is lifted there.
    The caller lifts them clear again from their flights' heights.

    Flights pass through each other: of fig14's flights at 400 px, 78 % overlap another in
    the air. A flight handed over inside a stack that the lift built, still falling, is lifted
    onto its top, and the stream keeps arriving at the stack's foot: a queue one grain wide
    grows, up to 150 px high (fig14 at 400 px, seed 3: grains handed over 230 px above the
    floor entered at 380 px). Near a wall the queue drifts onto it, and there discs that do
    not rotate wedge between the wall and the grain below: a column stood up to 51 px above
    its neighbour column (docs/physics.md, "The wall columns"). Leaned, a queue enters as a
    slope away from the wall and falls apart on the pile, as in the open.

    Examples
    --------
    >>> import numpy as np
    >>> x, r = np.array([0.5, 0.5, 50.0]), np.full(3, 0.5)
    >>> y, lifted = np.full(3, 90.0), np.array([90.0, 89.0, 89.0])
    >>> [round(float(v), 3) for v in off_the_walls(x, y, lifted, r, 100)]
    [0.5, 1.077, 50.0]
    """
    lift = y - lifted
    to_left, to_right = x - r, width - r - x
    reach = WALL_REACH * 2.0 * r
    lean = (lift > 0.0) & ((to_left < reach) | (to_right < reach))
    if not lean.any():
        return None
    away = np.where(to_left <= to_right, 1.0, -1.0)
    return np.where(lean, np.clip(x + away * lift * WALL_LEAN, r, width - r), x)


@numba.njit(cache=True, nogil=True)
def _raise_by_slowed(
    top: F8, g: I8, x: F8, y: F8, vy: F8, radius: F8, c_of: F8, per_grain: bool, H: float
) -> None:  # pragma: no cover - compiled
    """:func:`_land`'s pile: ``top`` (per column) raised to the top of every solver grain
    falling slower than ``LANDED`` of its terminal speed (``c_of``, per grain or one)."""
    W = top.shape[0]
    for i in range(g.shape[0]):
        if vy[i] < LANDED * (c_of[g[i]] if per_grain else c_of[0]):
            j = min(max(math.floor(x[i]), 0), W - 1)
            top[j] = max(top[j], H - y[i] + radius[g[i]])


@numba.njit(cache=True, nogil=True)
def _near_pile(
    fx: F8, fy: F8, grain: I8, radius: F8, top: F8, H: float, near: NDArray[np.bool_]
) -> bool:  # pragma: no cover - compiled
    """:func:`_land`'s test: ``near[i]`` when flight ``i`` at ``(fx, fy)`` is within
    ``LANDING_MARGIN`` of ``top`` in its column or one beside; returns whether any is."""
    W = top.shape[0]
    anywhere = False
    for i in range(fx.shape[0]):
        j = min(max(math.floor(fx[i]), 0), W - 1)
        below = max(top[j], max(top[max(j - 1, 0)], top[min(j + 1, W - 1)]))
        near[i] = H - fy[i] - radius[grain[i]] <= below + LANDING_MARGIN
        anywhere |= near[i]
    return anywhere


def clear_of(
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
    were left in the hard cases).

    A round runs grain by grain (:func:`_lift_rounds`), on every thread when its tests (the
    entering grains and the solver's grains beside them) reach ``neighbours.PARALLEL_IN_LOOP``
    (:func:`~sandpic.physics.neighbours.threads_for`: up to ``LIFT_ROUNDS`` parallel regions
    a landing)."""
    reach = 2.0 * max(float(r.max()), float(sr.max()) if sr.size else 0.0)
    x, y, r, sx, sy, sr = (np.ascontiguousarray(a, np.float64) for a in (x, y, r, sx, sy, sr))
    grid, column, column_start, by_column = _lift_setup(x, y, sx, sy, reach)
    with threads_for(x.shape[0] + grid[-1].shape[0], in_loop=True):
        lifted = _lift_rounds(
            x, y, r, sx, sy, sr, reach, 1.0 - ENTRY_OVERLAP, LIFT_ROUNDS, *grid, column,
            column_start, by_column,
        )  # fmt: skip
    return np.maximum(lifted, r)  # never above the window


@jit
def _lift_setup(
    x: F8, y: F8, sx: F8, sy: F8, reach: float
) -> tuple[tuple[float, float, int, int, I8, I8], I8, I8, I8]:  # pragma: no cover - compiled
    """What :func:`_lift_rounds` searches: the solver's grains that an entering grain can
    reach on a grid of cells ``reach`` wide (:func:`~sandpic.physics.neighbours.bin_on_grid`:
    ``(x0, y0, cols, rows, start, order)``, ``order`` numbering the solver's grains), and the
    entering grains by column ``reach`` wide (``column[i]``, grain ``i``'s; the grains of
    column ``c`` are ``by_column[column_start[c] : column_start[c + 1]]``, each column in
    order of ``y``, :func:`_by_height`).

    Only the solver's grains in the columns of cells beside an entering grain, and not
    farther below it than ``reach``, are binned: entering grains only rise, so no grain lower
    down can overlap one."""
    n = x.shape[0]
    x0 = min(x.min(), sx.min()) if sx.shape[0] else x.min()
    width = math.floor(((max(x.max(), sx.max()) if sx.shape[0] else x.max()) - x0) / reach) + 1
    lowest = np.full(width + 2, -np.inf)  # columns c - 1 .. c + 1 of each, shifted by 1
    column = np.empty(n, np.int64)
    for i in range(n):
        c = math.floor((x[i] - x0) / reach)
        column[i] = c
        for b in range(c, c + 3):
            lowest[b] = max(lowest[b], y[i])
    beside = np.empty(sx.shape[0], np.int64)
    m = 0
    for k in range(sx.shape[0]):
        if sy[k] < lowest[math.floor((sx[k] - x0) / reach) + 1] + reach:
            beside[m] = k
            m += 1
    beside = beside[:m]
    bx, by = sx[beside], sy[beside]
    gx0, gy0 = (bx.min(), by.min()) if m else (0.0, 0.0)
    cols = math.floor((bx.max() - gx0) / reach) + 1 if m else 0
    rows = math.floor((by.max() - gy0) / reach) + 1 if m else 0
    start, order = bin_on_grid(bx, by, gx0, gy0, reach, cols, rows)
    order = beside[order]
    column_start, by_column = bin_on_grid(x, np.zeros(n), x0, 0.0, reach, width, 1)
    _by_height(y, column_start, by_column)
    return (gx0, gy0, cols, rows, start, order), column, column_start, by_column


@jit
def _by_height(y: F8, column_start: I8, by_column: I8) -> None:  # pragma: no cover - compiled
    """Each column's grains (:func:`_lift_setup`) put in order of ``y``, in place: an
    insertion sort, whose work is the grains and the places they move (few, a round
    after another, as the lift moves grains little past each other)."""
    for c in range(column_start.shape[0] - 1):
        for k in range(column_start[c] + 1, column_start[c + 1]):
            i = by_column[k]
            q = k
            while q > column_start[c] and y[by_column[q - 1]] > y[i]:
                by_column[q] = by_column[q - 1]
                q -= 1
            by_column[q] = i


@jit
def _closer(dx: float, dy: float, limit: float) -> bool:  # pragma: no cover - compiled
    """``math.hypot(dx, dy) < limit``, with ``hypot`` (slow, exact to an ulp) only where
    the square of the distance is not clearly beyond the square of ``limit``: the same
    answer, as the two squares' rounding is some 1e-16 of them and the margin 1e-9."""
    if dx * dx + dy * dy > limit * limit * (1.0 + 1e-9):
        return False
    return math.hypot(dx, dy) < limit


@each_grain
def _lift_rounds(
    x: F8, y: F8, r: F8, sx: F8, sy: F8, sr: F8, reach: float, clear: float, rounds: int,
    x0: float, y0: float, cols: int, rows: int, start: I8, order: I8, column: I8,
    column_start: I8, by_column: I8,
) -> F8:  # fmt: skip  # pragma: no cover - compiled
    """:func:`clear_of`'s rounds on :func:`_lift_setup`'s grid and columns. A pair overlaps
    when its centres are closer than ``clear`` of the touching distance; in a round each
    grain, over ``numba.prange``, finds its overlapping pairs (:func:`_lowest`) and takes the
    lowest height (window y: the highest place) they lift it to, read from the heights of
    the round before: the outcome does not depend on the order of pairs or on the number of
    threads. After the first round only the pairs with a grain lifted in the round before
    are tested: an overlap always lifts a grain, so a pair of grains that did not move has
    none (the same heights as testing every pair, with less work)."""
    n = x.shape[0]
    y = y.copy()
    by_column = by_column.copy()
    low = np.empty(n)
    overlapping = np.empty(n, np.bool_)
    moved = np.ones(n, np.bool_)  # lifted in the round before (every grain: the first)
    column_moved = np.ones(column_start.shape[0] - 1, np.bool_)  # holding a grain that moved
    for _ in range(rounds):
        for i in numba.prange(n):
            low[i], overlapping[i] = _lowest(
                i, x, y, r, sx, sy, sr, reach, clear, moved, x0, y0, cols, rows, start, order,
                column, column_start, by_column, column_moved,
            )  # fmt: skip
        if not overlapping.any():
            break
        column_moved[:] = False
        for i in range(n):
            moved[i] = low[i] != y[i]
            y[i] = low[i]
            column_moved[column[i]] |= moved[i]
        _by_height(y, column_start, by_column)
    return y


@jit
def _lowest(
    grain: int, x: F8, y: F8, r: F8, sx: F8, sy: F8, sr: F8, reach: float, clear: float,
    moved: NDArray[np.bool_], x0: float, y0: float, cols: int, rows: int, start: I8,
    order: I8, column: I8, column_start: I8, by_column: I8, column_moved: NDArray[np.bool_],
) -> tuple[float, bool]:  # fmt: skip  # pragma: no cover - compiled
    """Entering grain ``grain``'s height after a round of :func:`_lift_rounds` (window y), and
    whether it is in an overlapping pair: lifted onto every solver grain it overlaps (in the
    3 x 3 cells of the grid around its own) and onto every entering grain it overlaps from
    above (of two at one height, the later one is the upper), those searched in its column
    and the two beside, within ``reach`` of its height (a pair that overlaps is closer than
    ``reach`` both across and up)."""
    i = np.int64(grain)  # signed, as ``other`` is (a prange index may be unsigned)
    low, overlaps = y[i], False
    if moved[i] and cols:
        ci, ri = math.floor((x[i] - x0) / reach), math.floor((y[i] - y0) / reach)
        for row in range(max(ri - 1, 0), min(ri + 2, rows)):
            for col in range(max(ci - 1, 0), min(ci + 2, cols)):
                cell = row * cols + col
                for k in range(start[cell], start[cell + 1]):
                    j = order[k]
                    touching = r[i] + sr[j]
                    dx = abs(x[i] - sx[j])
                    if _closer(dx, y[i] - sy[j], touching * clear):
                        overlaps = True
                        low = min(low, sy[j] - math.sqrt(touching**2 - dx**2))
    c = column[i]
    for near in range(max(c - 1, 0), min(c + 2, column_start.shape[0] - 1)):
        if not (moved[i] or column_moved[near]):
            continue  # no pair here with a grain that moved
        lo, hi = column_start[near], column_start[near + 1]
        while lo < hi:  # the first grain of the column no farther above than reach
            mid = (lo + hi) // 2
            if y[by_column[mid]] < y[i] - reach:
                lo = mid + 1
            else:
                hi = mid
        for q in range(lo, column_start[near + 1]):
            other = by_column[q]
            if y[other] > y[i] + reach:
                break
            if other == i or not (moved[i] or moved[other]):
                continue
            a, b = min(i, other), max(i, other)
            dx = abs(x[a] - x[b])
            touching = r[a] + r[b]
            if _closer(dx, y[a] - y[b], touching * clear):
                overlaps = True
                if (b if y[b] <= y[a] else a) == i:  # i is the upper grain
                    low = min(low, y[other] - math.sqrt(touching**2 - dx**2))
    return low, overlaps
