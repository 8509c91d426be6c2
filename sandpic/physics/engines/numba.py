"""Our own engine: a disc solver compiled with numba, for grains on a height field.

:class:`NumbaEngine` provides :class:`~sandpic.physics.engines.Engine` with the contact law
of the pymunk engine, so that every scene key keeps its meaning:

- Grains are non-rotating discs (or, with ``physics.rolling_resistance``, discs that rotate,
  their rolling resisted: :func:`_solve_strip`); a contact has Coulomb friction
  ``physics.friction`` and restitution ``physics.restitution``; overlaps beyond a slop
  (``physics.slop``, 5 % of the smallest diameter) are pushed apart by
  ``physics.overlap_fix`` (0.3) of the overlap a step, through a separate bias velocity
  that moves grains but gives them no momentum (pymunk's scheme).
- A step, in px per step: hold each velocity component within the terminal speed, move
  every grain by its velocity and bias velocity, find the contacts, let gravity act, apply
  last step's impulses of the contacts that persist (warm starting), then
  ``physics.iterations`` rounds of sequential impulses over every contact.
- Broadphase (:mod:`~sandpic.physics.engines.numba_contacts`): a uniform grid of cells one
  large grain wide, rebuilt every step by a radix sort of the grains by cell (its cost
  grows with the grains, not the cells); its contacts found strip by strip, on several
  threads all strips at once (from ``PARALLEL`` contacts, the same bytes); the grains
  are renumbered in the grid's order every ``REORDER_EVERY`` steps, so that neighbours in
  space are neighbours in memory.
- Walls are the window's sides (planes); the settled pile is the polyline of
  :meth:`NumbaEngine.set_floor` with the pymunk engine's blocks under it (``PILE_SKIN``
  deep), tested under each grain that reaches them: no shapes.
- The state is arrays (structure of arrays), the kernels small ``@njit`` functions. The
  contacts are solved in ``STRIPS`` strips of the grid, every other strip at a time (two
  strips apart, no grain is in both): on several threads the strips of one parity run in
  parallel, on one thread (or with fewer than ``PARALLEL`` contacts) in the same order, so
  the same inputs give the same bytes whatever the number of threads
  (``NUMBA_NUM_THREADS``, or ``numba.set_num_threads``).

The kernels compile on first use and are cached on disk (``cache=True``), so only the first
run on a machine pays for the compilation.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from sandpic.physics.buffers import Buffers
from sandpic.physics.engines import Fall, State, contact_numerics
from sandpic.physics.engines.numba_contacts import (
    RADIX_BITS,
    cells_total,
    find_contacts,
    find_contacts_parallel,
    floor_lows,
    grid_sort,
    jit,
    strip_bounds,
)
from sandpic.physics.units import Stepping
from sandpic.scene import Scene

__all__ = ["REORDER_EVERY", "STRIPS", "NumbaEngine"]

#: The kernels whose loop runs over every thread (``prange``), from ``PARALLEL`` contacts:
#: each iteration writes only its own entries, so the bytes do not depend on the number of
#: threads.
each_thread = numba.njit(cache=True, nogil=True, parallel=True, error_model="numpy")
#: Strips of the grid whose contacts are solved in parallel, every other one at a time
#: (fixed, so that the result does not depend on the number of threads).
STRIPS = 32
#: Contacts from which the solver runs on several threads (fewer: one is faster).
PARALLEL = 20_000
#: Steps between renumberings of the grains in the grid's order.
REORDER_EVERY = 50
#: Depth of the settled pile's blocks under their lower knot, px (as the pymunk engine).
PILE_SKIN = 2.0
#: Contacts a grain owns at most, for the first allocation (grown when short).
_CONTACTS_PER_GRAIN = 8
#: Floor segments a pixel of the window's width may hold at most.
_SEGMENTS_PER_PX = 16
#: A disc's ``m r^2 / I``: its moment of inertia is ``m r^2 / 2``.
_SPIN = 2.0
#: Static partners: the four walls (left, right, ceiling, floor), then the floor's segments.
_SEGMENTS = 4


class NumbaEngine:
    """The grains in the solver as arrays stepped by numba kernels (module docstring)."""

    def __init__(
        self,
        scene: Scene,
        steps: Stepping,
        radius: NDArray[np.float64],
        mass: NDArray[np.float64],
        *,
        fall: Fall | None = None,
    ) -> None:
        p, w = scene.physics, scene.window
        self._radius, self._awake_inv_mass = radius, 1.0 / mass
        self._inv_mass = self._awake_inv_mass.copy()  # 0 for a sleeping grain (immovable)
        self._sleeping = 0  # grains asleep in the solver
        self._wake_speed = 0.0
        self._woken: list[NDArray[np.int64]] = []
        self._wake_out = np.empty(radius.shape[0], np.int64)  # each grain wakes once a step
        self._width, self._height = float(w.width), float(w.height)
        self._terminal, self._gravity = steps.terminal, steps.gravity
        self._fall = fall  # each grain's own (c, G), or None: the one for all
        self._iterations = p.iterations
        self._friction, self._restitution = p.friction, p.restitution
        # the rolling resistance of rotating grains; negative: the grains do not rotate
        self._rolling = -1.0 if p.rolling_resistance is None else p.rolling_resistance
        self._overlap_fix, self._slop = contact_numerics(scene)
        self._cell = float(2.0 * radius.max()) if radius.size else 1.0
        self._grid_w = math.ceil(self._width / self._cell) + 1
        self._grid_h = math.ceil(self._height / self._cell) + 1
        self._strip = max(2, math.ceil(self._grid_w / STRIPS))  # columns of a strip
        self._strip_start = np.zeros(math.ceil(self._grid_w / self._strip) + 1, np.int64)
        # the parallel broadphase's: each strip's first sorted slot, its scratch region,
        # the contacts it found, and the scratch contacts (find_contacts_parallel)
        self._bounds = np.zeros_like(self._strip_start)
        self._region = np.zeros_like(self._strip_start)
        self._used = np.zeros(self._strip_start.shape[0] - 1, np.int64)
        i8, f8 = np.int64, np.float64
        self._scratch = Buffers(0, owner=i8, other=i8, key=i8, nx=f8, ny=f8, dist=f8)
        cells = cells_total(self._grid_w, self._grid_h, self._strip)
        # the grid's runs: cell c's grains are sorted slots first_of[c] .. last_of[c]; the
        # cells holding grains are _filled[1 : 1 + _filled[0]] (cleared at the next sort)
        self._first_of = np.zeros(cells, np.int64)
        self._last_of = np.zeros(cells, np.int64)
        self._filled = np.zeros(1, np.int64)
        n = radius.shape[0]
        self._slot_of = np.full(n, -1, np.int64)
        # the grains in the solver, by slot: the first _n entries of _bodies (bx, by: the
        # bias velocity of the last solve), seen through the views _grain, _x, ... (_views);
        # _spare receives them renumbered; _work holds the grid sort's arrays
        self._n = 0
        self._bodies, self._spare = (Buffers(0, **_BODY) for _ in range(2))
        # and find_contacts' copies of the grains in the grid's order (qx, ...)
        work = ("cell", "order", "spare", "key", "spare_key", "qg")
        self._work = Buffers(
            0, **dict.fromkeys(work, np.int64), **dict.fromkeys(("qx", "qy", "qr", "qw"), f8)
        )
        self._ramp = np.arange(0)  # 0, 1, 2, ...: the slots
        self._digits = np.zeros(1 << RADIX_BITS, np.int64)
        self._views()
        self._floor_x0, self._floor_dx = 0.0, 1.0
        self._floor_y = np.full(2, self._height)
        self._floor_low = floor_lows(self._floor_y)
        self._max_segments = _SEGMENTS_PER_PX * (w.width + 1)
        # a contact's key: owner grain * partners + partner (a grain, a wall, a segment)
        self._partners = n + _SEGMENTS + self._max_segments
        self._old, self._new = _Contacts(n, 0), _Contacts(n, 0)
        self.steps = 0
        self.body_steps = 0

    def __len__(self) -> int:
        return self._n

    def _views(self) -> None:
        """Point ``_grain``, ``_x``, ... at the first ``_n`` slots of ``_bodies``."""
        n, b = self._n, self._bodies
        self._grain = b.grain[:n]
        self._x, self._y, self._vx, self._vy = b.x[:n], b.y[:n], b.vx[:n], b.vy[:n]
        self._bx, self._by, self._w = b.bx[:n], b.by[:n], b.w[:n]

    def add(
        self,
        grains: NDArray[np.int64],
        x: NDArray[np.float64],
        y: NDArray[np.float64],
        vx: NDArray[np.float64],
        vy: NDArray[np.float64],
    ) -> None:
        """Add grains at ``(x, y)`` with velocity ``(vx, vy)`` px per step."""
        if (self._slot_of[grains] >= 0).any():
            raise ValueError("a grain added to the numba engine is in it already")
        start, end = self._n, self._n + grains.shape[0]
        b = self._bodies.reserve(end)
        b.grain[start:end], b.x[start:end], b.y[start:end] = grains, x, y
        b.vx[start:end], b.vy[start:end] = vx, vy
        b.bx[start:end] = b.by[start:end] = b.w[start:end] = 0.0
        self._n = end
        self._views()
        self._slot_of[grains] = np.arange(start, end)

    def remove(self, grains: NDArray[np.int64]) -> None:
        """Take grains out for good; the others keep their state and their contacts'
        impulses."""
        if not grains.size:
            return
        keep = np.ones(self._grain.shape[0], dtype=bool)
        keep[self._slot_of[grains]] = False
        self._sleeping -= int(np.count_nonzero(self._inv_mass[grains] == 0.0))
        self._inv_mass[grains] = self._awake_inv_mass[grains]
        self._slot_of[grains] = -1
        self._renumber(np.flatnonzero(keep))

    def place(
        self, grains: NDArray[np.int64], x: NDArray[np.float64], y: NDArray[np.float64]
    ) -> None:
        """Move grains to ``(x, y)`` and stop them."""
        slots = self._slot_of[grains]
        self._x[slots], self._y[slots] = x, y
        self._vx[slots] = self._vy[slots] = self._w[slots] = 0.0

    def sleep(self, grains: NDArray[np.int64], *, wake_speed: float) -> None:
        """Put ``grains`` (in the solver) to sleep: they stop, and stay where they are,
        immovable, until a grain touching them moves at ``wake_speed`` px per step or
        faster (checked after every step's solve); meanwhile they have no contacts with
        each other, the walls or the settled pile, and the others meet them as a wall."""
        if not grains.size:
            return
        slots = self._slot_of[grains]
        self._vx[slots] = self._vy[slots] = self._w[slots] = 0.0
        self._bx[slots] = self._by[slots] = 0.0
        self._sleeping += int(np.count_nonzero(self._inv_mass[grains]))
        self._inv_mass[grains] = 0.0
        self._wake_speed = wake_speed

    def woken(self) -> NDArray[np.int64]:
        """The grains that woke since the last call (sorted), asleep no longer."""
        woken = np.unique(np.concatenate(self._woken)) if self._woken else np.zeros(0, np.int64)
        self._woken = []
        return woken

    def state(self, *, by_grain: bool = True) -> State:
        """``(grain, x, y, vx, vy)`` of every grain in the solver, sorted by grain; with
        ``by_grain=False`` in the engine's own order, as views of its arrays (valid until
        the next call that adds, removes or steps)."""
        if not by_grain:
            return self._grain, self._x, self._y, self._vx, self._vy
        order = np.argsort(self._grain, kind="stable")
        return (
            self._grain[order],
            self._x[order],
            self._y[order],
            self._vx[order],
            self._vy[order],
        )

    def set_floor(self, x: NDArray[np.float64], y: NDArray[np.float64]) -> None:
        """The settled pile: the polyline through ``(x[k], y[k])``, knots evenly spaced."""
        dx = np.diff(x)
        if x.shape[0] < 2 or not np.allclose(dx, dx[0]):
            raise ValueError("the numba engine's floor needs evenly spaced knots")
        if x.shape[0] - 1 > self._max_segments:
            most = self._max_segments
            raise ValueError(f"the numba engine's floor takes at most {most} segments")
        self._floor_x0, self._floor_dx = float(x[0]), float(dx[0])
        self._floor_y = np.minimum(np.asarray(y, np.float64), self._height)
        self._floor_low = floor_lows(self._floor_y)

    def step(self, n: int = 1) -> None:
        """Advance ``n`` steps (module docstring)."""
        for _ in range(n):
            if self.steps % REORDER_EVERY == 0 and self._grain.size:
                self._renumber(self._grid_order())
            self._step()
            self.steps += 1
            self.body_steps += self._grain.shape[0]

    def _step(self) -> None:
        if self._fall is None:
            c, g = self._terminal, self._gravity
            _hold_and_move(self._x, self._y, self._vx, self._vy, self._bx, self._by, c, g)
        else:
            c_of, g_of = self._fall
            _hold_and_move_each(
                self._x, self._y, self._vx, self._vy, self._bx, self._by, c_of, g_of, self._grain
            )
        if not self._grain.size:
            return
        sorted_slots = self._sorted()
        old, new = self._new, self._old  # last step's contacts, and this step's buffers
        new.reserve(_CONTACTS_PER_GRAIN * self._grain.shape[0])
        parallel = numba.get_num_threads() > 1 and old.size > PARALLEL
        while True:
            count = self._find_contacts(sorted_slots, new, parallel=parallel)
            if count <= new.capacity:
                break
            new.reserve(count)
        new.size = count
        m = slice(0, count)
        threads = numba.get_num_threads()
        if not parallel:  # a parallel region a step costs small steps more than it gains
            numba.set_num_threads(1)
        _prestep(
            new.owner[m], new.other[m], new.nx[m], new.ny[m], new.dist[m], self._vx, self._vy,
            self._inv_mass, self._grain, self._slop, self._overlap_fix, self._restitution,
            new.mass[m], new.bias[m], new.bounce[m], new.jn[m], new.jt[m], new.jb[m], new.jr[m],
        )  # fmt: skip
        if self._fall is None:
            self._vy += self._gravity
        else:
            _gravity_each(self._vy, self._fall[1], self._grain)
        if self._sleeping:
            _hold_sleepers(self._vy, self._inv_mass, self._grain)
        _carry_over(
            new.key[m], new.jn[m], new.jt[m], new.jr[m], new.owner[m], new.other[m],
            self._grain, self._partners, new.carried[m], old.key, old.jn, old.jt, old.jr,
            old.first, old.count, old.stamp, self.steps - 1,
        )  # fmt: skip
        numba.set_num_threads(threads)
        _warm_start(
            new.jn[m], new.jt[m], new.jr[m], new.owner[m], new.other[m], new.nx[m], new.ny[m],
            self._vx, self._vy, self._w, self._inv_mass, self._radius, self._grain,
            new.carried[m], self._rolling,
        )  # fmt: skip
        args = (
            new.owner[m], new.other[m], new.nx[m], new.ny[m], new.mass[m], new.bias[m],
            new.bounce[m], new.jn[m], new.jt[m], new.jb[m], new.jr[m], self._vx, self._vy,
            self._bx, self._by, self._w, self._inv_mass, self._radius, self._grain,
            self._friction, self._rolling, self._iterations, self._strip_start,
        )  # fmt: skip
        if numba.get_num_threads() > 1 and count > PARALLEL:
            chunk = numba.set_parallel_chunksize(1)  # strips one at a time
            _solve_parallel(*args)
            numba.set_parallel_chunksize(chunk)
        else:
            _solve_serial(*args)
        if self._sleeping:
            woke = _wake(
                new.owner[m], new.other[m], self._vx, self._vy, self._inv_mass,
                self._awake_inv_mass, self._grain, self._wake_speed**2, self._wake_out,
            )  # fmt: skip
            if woke:
                self._woken.append(self._wake_out[:woke].copy())
                self._sleeping -= woke
        self._old, self._new = old, new

    def _find_contacts(
        self, sorted_slots: NDArray[np.int64], new: _Contacts, *, parallel: bool
    ) -> int:
        """This step's contacts into ``new`` (:func:`find_contacts`); returns their count,
        more than ``new`` holds when it is short. ``parallel``: strip by strip on every
        thread (:func:`find_contacts_parallel`), each strip's scratch region sized from its
        contacts last step; a strip that outgrows its region sends the step to one thread."""
        n, w = self._n, self._work
        args = (
            self._x, self._y, self._radius, self._grain, self._first_of, self._last_of,
            sorted_slots, self._cell, self._grid_w, self._grid_h, self._strip, self._width,
            self._height, self._floor_x0, self._floor_dx, self._floor_y, PILE_SKIN,
            self._partners, new.owner, new.other, new.key, new.nx, new.ny, new.dist,
            new.first, new.count, new.stamp, self.steps, self._strip_start, self._inv_mass,
            self._floor_low, w.qx[:n], w.qy[:n], w.qr[:n], w.qg[:n], w.qw[:n],
        )  # fmt: skip
        bounds, region = self._bounds, self._region
        cells = w.cell[:n]  # each slot's grid cell, from _sorted
        strip_bounds(cells, sorted_slots, self._grid_h, self._strip, bounds)
        if parallel:
            last = np.diff(self._strip_start)  # each strip's contacts last step
            np.cumsum(last + last // 4 + 4 * np.diff(bounds) + 16, out=region[1:])
            s = self._scratch.reserve(int(region[-1]))
            chunk = numba.set_parallel_chunksize(1)  # strips one at a time
            count = find_contacts_parallel(
                *args, bounds, region, s.owner, s.other, s.key, s.nx, s.ny, s.dist, self._used
            )
            numba.set_parallel_chunksize(chunk)
            if count >= 0:
                return int(count)
        return int(find_contacts(*args, bounds))

    def _sorted(self) -> NDArray[np.int64]:
        """The slots in the grid's order, with the runs of each cell set (``_first_of``):
        an array of ``_work``'s, overwritten by the next call."""
        n = self._n
        if self._filled.shape[0] < n + 1:
            grown = np.zeros(2 * (n + 1), np.int64)
            grown[: self._filled.shape[0]] = self._filled
            self._filled = grown
        w = self._work.reserve(n)
        return grid_sort(
            self._x, self._y, self._cell, self._grid_w, self._grid_h, self._strip,
            self._first_of, self._last_of, self._filled,
            w.cell[:n], w.order[:n], w.spare[:n], w.key[:n], w.spare_key[:n], self._digits,
        )  # fmt: skip

    def _grid_order(self) -> NDArray[np.int64]:
        return self._sorted()

    def _renumber(self, slots: NDArray[np.int64]) -> None:
        """Keep the grains at ``slots``, in that order (contacts are keyed by grain, so
        their impulses carry over)."""
        n, kept = self._n, slots.shape[0]
        old, new = self._bodies, self._spare.reserve(self._bodies.capacity)
        for name in _BODY:  # mode="clip": unbuffered (the slots are in range)
            np.take(getattr(old, name)[:n], slots, out=getattr(new, name)[:kept], mode="clip")
        self._bodies, self._spare = new, old
        self._n = kept
        self._views()
        if self._ramp.shape[0] < kept:
            self._ramp = np.arange(max(kept, 2 * self._ramp.shape[0]))
        self._slot_of[self._grain] = self._ramp[:kept]


class _Contacts(Buffers):
    """The contacts of one step, in the order they are solved: ``owner`` and ``other`` are
    slots (``other < 0``: a wall or a block of the settled pile), ``key`` is
    ``owner grain * partners + partner`` (a grain, or ``n + `` a wall or block), and the
    contacts a grain owns are ``first[g] .. first[g] + count[g]`` when ``stamp[g]`` is the
    step's number (the arrays by grain are never cleared). Grown, never shrunk
    (:class:`~sandpic.physics.buffers.Buffers`)."""

    _FLOATS = ("nx", "ny", "dist", "mass", "bias", "bounce", "jn", "jt", "jb", "jr")
    _INTS = ("owner", "other", "key", "carried")
    nx: NDArray[np.float64]
    ny: NDArray[np.float64]
    dist: NDArray[np.float64]
    mass: NDArray[np.float64]
    bias: NDArray[np.float64]
    bounce: NDArray[np.float64]
    jn: NDArray[np.float64]
    jt: NDArray[np.float64]
    jb: NDArray[np.float64]
    jr: NDArray[np.float64]
    owner: NDArray[np.int64]
    other: NDArray[np.int64]
    key: NDArray[np.int64]
    carried: NDArray[np.int64]

    def __init__(self, grains: int, capacity: int) -> None:
        dtypes = {**dict.fromkeys(self._FLOATS, np.float64), **dict.fromkeys(self._INTS, np.int64)}
        super().__init__(0, **dtypes)
        self.size = 0
        self.first = np.zeros(grains, np.int64)
        self.count = np.zeros(grains, np.int64)
        self.stamp = np.full(grains, -2, np.int64)
        self.reserve(capacity)


#: The arrays of the grains in the solver, by slot (:class:`NumbaEngine`).
_BODY = {
    "grain": np.int64,
    **{k: np.float64 for k in ("x", "y", "vx", "vy", "bx", "by", "w")},
}


@jit
def _hold_and_move(x, y, vx, vy, bx, by, c, gravity):
    """Hold velocities within the terminal speed, then move by velocity and bias velocity."""
    top = c - gravity
    for i in range(x.shape[0]):
        vx[i] = min(max(vx[i], -c), c)
        vy[i] = min(max(vy[i], -c), top)
        x[i] += vx[i] + bx[i]
        y[i] += vy[i] + by[i]
        bx[i] = 0.0
        by[i] = 0.0


@jit
def _hold_and_move_each(x, y, vx, vy, bx, by, c_of, g_of, grain):
    """:func:`_hold_and_move` with each grain's own terminal speed and gravity."""
    for i in range(x.shape[0]):
        c = c_of[grain[i]]
        vx[i] = min(max(vx[i], -c), c)
        vy[i] = min(max(vy[i], -c), c - g_of[grain[i]])
        x[i] += vx[i] + bx[i]
        y[i] += vy[i] + by[i]
        bx[i] = 0.0
        by[i] = 0.0


@jit
def _gravity_each(vy, g_of, grain):
    """Each grain's own gravity, added to its vertical velocity."""
    for i in range(vy.shape[0]):
        vy[i] += g_of[grain[i]]


@jit
def _hold_sleepers(vy, inv_mass, grain):
    """Gravity taken back from the sleeping grains (inverse mass 0)."""
    for i in range(vy.shape[0]):
        if inv_mass[grain[i]] == 0.0:
            vy[i] = 0.0


@jit
def _wake(owner, other, vx, vy, inv_mass, awake_inv_mass, grain, wake2, woken):
    """Wake every sleeping grain in contact with an awake one that moves at ``sqrt(wake2)``
    or faster (after the solve): its inverse mass back, at rest. The grains woken, each
    once, are ``woken[:n]``; returns ``n``."""
    n = 0
    for m in range(owner.shape[0]):
        i, j = owner[m], other[m]
        if j < 0:
            continue
        gi, gj = grain[i], grain[j]
        if (inv_mass[gi] == 0.0) == (inv_mass[gj] == 0.0):
            continue
        sleeper, mover = (gi, j) if inv_mass[gi] == 0.0 else (gj, i)
        if vx[mover] * vx[mover] + vy[mover] * vy[mover] >= wake2:
            inv_mass[sleeper] = awake_inv_mass[sleeper]
            woken[n] = sleeper
            n += 1
    return n


@each_thread
def _prestep(
    owner, other, nx, ny, dist, vx, vy, inv_mass, grain, slop, fix, restitution,
    mass, bias, bounce, jn, jt, jb, jr,
):  # fmt: skip
    """Each contact's effective mass, target bias velocity and bounce (before gravity);
    its impulses start at zero. Contact by contact, on the threads numba is given."""
    for m in numba.prange(owner.shape[0]):
        i, j = owner[m], other[m]
        wi = inv_mass[grain[i]]
        if j >= 0:
            wj = inv_mass[grain[j]]
            rvx, rvy = vx[j] - vx[i], vy[j] - vy[i]
        else:
            wj = 0.0
            rvx, rvy = -vx[i], -vy[i]
        mass[m] = 1.0 / (wi + wj)
        bias[m] = -fix * min(0.0, dist[m] + slop)
        bounce[m] = (rvx * nx[m] + rvy * ny[m]) * restitution
        jn[m] = jt[m] = jb[m] = jr[m] = 0.0


@jit
def _find_old(key, owner, old_key, old_first, old_count, old_stamp, old_step):
    """Where contact ``key`` of grain ``owner`` was last step, or -1."""
    if old_stamp[owner] != old_step:
        return -1
    for e in range(old_first[owner], old_first[owner] + old_count[owner]):
        if old_key[e] == key:
            return e
    return -1


@each_thread
def _carry_over(
    key, jn, jt, jr, owner, other, grain, partners, carried,
    old_key, old_jn, old_jt, old_jr, old_first, old_count, old_stamp, old_step,
):  # fmt: skip
    """Last step's impulses of the contacts that persist (the same pair, owned by either
    grain last step, matched by key) into ``jn``, ``jt`` and ``jr``, and where each was last step
    into ``carried`` (-1: a new contact). Contact by contact, on the threads numba is
    given."""
    for m in numba.prange(key.shape[0]):
        gi = grain[owner[m]]
        e = _find_old(key[m], gi, old_key, old_first, old_count, old_stamp, old_step)
        if e < 0 and other[m] >= 0:
            gj = grain[other[m]]
            back = gj * partners + gi
            e = _find_old(back, gj, old_key, old_first, old_count, old_stamp, old_step)
        carried[m] = e
        if e >= 0:
            jn[m], jt[m], jr[m] = old_jn[e], old_jt[e], old_jr[e]


@jit
def _warm_start(
    jn, jt, jr, owner, other, nx, ny, vx, vy, w, inv_mass, radius, grain, carried, rolling,
):  # fmt: skip
    """Apply the impulses carried over (:func:`_carry_over`) to the grains, contact by
    contact in order, on one thread (the sums' order fixes their bytes); with ``rolling``
    at 0 or more, their angular impulses too (:func:`_solve_strip`)."""
    for m in range(jn.shape[0]):
        if carried[m] < 0:
            continue
        gi = grain[owner[m]]
        px = nx[m] * jn[m] - ny[m] * jt[m]
        py = ny[m] * jn[m] + nx[m] * jt[m]
        i, j = owner[m], other[m]
        wi = inv_mass[gi]
        vx[i] -= px * wi
        vy[i] -= py * wi
        if rolling >= 0.0:
            ri = radius[gi]
            w[i] -= (jt[m] * ri + jr[m]) * _SPIN * wi / (ri * ri)
        if j >= 0:
            gj = grain[j]
            wj = inv_mass[gj]
            vx[j] += px * wj
            vy[j] += py * wj
            if rolling >= 0.0:
                rj = radius[gj]
                w[j] -= (jt[m] * rj - jr[m]) * _SPIN * wj / (rj * rj)


@jit
def _solve_strip(
    start, end, owner, other, nx, ny, mass, bias, bounce, jn_acc, jt_acc, jb_acc, jr_acc,
    vx, vy, bx, by, w, inv_mass, radius, grain, friction, rolling,
):  # fmt: skip
    """One round of sequential impulses over contacts ``start .. end`` (one strip's), in
    order. Each contact: the bias impulse that separates an overlap, the normal impulse
    with restitution, Coulomb friction.

    With ``rolling`` at 0 or more the grains rotate (discs, moment of inertia m r^2 / 2):
    friction acts at the contact point, so it also spins both grains, and a rolling
    resistance holds their relative spin with an angular impulse of at most ``rolling``
    times the effective radius (r_i r_j / (r_i + r_j); a wall's: r_i) times the normal
    impulse. Negative: the grains do not rotate, and ``w`` is not touched."""
    rotate = rolling >= 0.0
    for m in range(start, end):
        i, j = owner[m], other[m]
        n_x, n_y = nx[m], ny[m]
        gi = grain[i]
        wi = inv_mass[gi]
        if j >= 0:
            gj = grain[j]
            wj = inv_mass[gj]
            rvx, rvy = vx[j] - vx[i], vy[j] - vy[i]
            rbx, rby = bx[j] - bx[i], by[j] - by[i]
        else:
            gj = gi
            wj = 0.0
            rvx, rvy = -vx[i], -vy[i]
            rbx, rby = -bx[i], -by[i]
        k = mass[m]
        vbn = rbx * n_x + rby * n_y
        vrn = rvx * n_x + rvy * n_y
        vrt = -rvx * n_y + rvy * n_x
        kt = k
        if rotate:
            ri = radius[gi]
            rj = radius[gj] if j >= 0 else 0.0
            spin_i = _SPIN * wi / (ri * ri)  # inverse moments of inertia
            spin_j = _SPIN * wj / (rj * rj) if j >= 0 else 0.0
            wrj = w[j] * rj if j >= 0 else 0.0
            vrt -= w[i] * ri + wrj
            kt = k / (1.0 + _SPIN)  # r^2 / I = SPIN / m for a disc
        jb_old = jb_acc[m]
        jb_acc[m] = max(jb_old + (bias[m] - vbn) * k, 0.0)
        jn_old = jn_acc[m]
        jn_acc[m] = max(jn_old - (bounce[m] + vrn) * k, 0.0)
        jt_max = friction * jn_acc[m]
        jt_old = jt_acc[m]
        jt_acc[m] = min(max(jt_old - vrt * kt, -jt_max), jt_max)
        db = jb_acc[m] - jb_old
        dn, dt = jn_acc[m] - jn_old, jt_acc[m] - jt_old
        px = n_x * dn - n_y * dt
        py = n_y * dn + n_x * dt
        bx[i] -= n_x * db * wi
        by[i] -= n_y * db * wi
        vx[i] -= px * wi
        vy[i] -= py * wi
        if j >= 0:
            bx[j] += n_x * db * wj
            by[j] += n_y * db * wj
            vx[j] += px * wj
            vy[j] += py * wj
        if rotate:
            w[i] -= dt * ri * spin_i
            if j >= 0:
                w[j] -= dt * rj * spin_j
            # rolling resistance: the relative spin held, within its limit
            wr = (w[j] if j >= 0 else 0.0) - w[i]
            reach = ri * rj / (ri + rj) if j >= 0 else ri
            jr_max = rolling * reach * jn_acc[m]
            jr_old = jr_acc[m]
            jr_acc[m] = min(max(jr_old - wr / (spin_i + spin_j), -jr_max), jr_max)
            dr = jr_acc[m] - jr_old
            w[i] -= dr * spin_i
            if j >= 0:
                w[j] += dr * spin_j


@jit
def _solve_serial(
    owner, other, nx, ny, mass, bias, bounce, jn_acc, jt_acc, jb_acc, jr_acc, vx, vy, bx, by,
    w, inv_mass, radius, grain, friction, rolling, iterations, strip_start,
):  # fmt: skip
    """Sequential impulses over the contacts, ``iterations`` rounds, on one thread: in a
    round the even strips, then the odd ones (:func:`_solve_strip`), in the order that
    :func:`_solve_parallel` gives the same bytes in."""
    strips = strip_start.shape[0] - 1
    for _ in range(iterations):
        for parity in range(2):
            for s in range(parity, strips, 2):
                _solve_strip(
                    strip_start[s], strip_start[s + 1], owner, other, nx, ny, mass, bias,
                    bounce, jn_acc, jt_acc, jb_acc, jr_acc, vx, vy, bx, by, w, inv_mass,
                    radius, grain, friction, rolling,
                )  # fmt: skip


@numba.njit(cache=True, nogil=True, parallel=True, error_model="numpy")
def _solve_parallel(
    owner, other, nx, ny, mass, bias, bounce, jn_acc, jt_acc, jb_acc, jr_acc, vx, vy, bx, by,
    w, inv_mass, radius, grain, friction, rolling, iterations, strip_start,
):  # fmt: skip
    """:func:`_solve_serial` on every thread: the strips of one parity are two strips
    apart, so no grain is in two of them and they run at once, each in its own order; the
    result does not depend on the number of threads, nor on which thread takes a strip.
    Called with a chunk size of 1, strips are handed out one at a time (the contacts crowd
    where the pile stands, so halves of the window would leave a thread idle). A function
    of its own, not :func:`_solve_serial` compiled twice: numba's disk cache names a
    compilation by the function's name, so the two would share one entry, and whichever
    compiled first would run for both."""
    strips = strip_start.shape[0] - 1
    for _ in range(iterations):
        for parity in range(2):
            for t in numba.prange((strips - parity + 1) // 2):
                s = 2 * t + parity
                _solve_strip(
                    strip_start[s], strip_start[s + 1], owner, other, nx, ny, mass,
                    bias, bounce, jn_acc, jt_acc, jb_acc, jr_acc, vx, vy, bx, by, w,
                    inv_mass, radius, grain, friction, rolling,
                )  # fmt: skip
