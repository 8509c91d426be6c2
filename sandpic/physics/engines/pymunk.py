"""The pymunk engine: the grains in the solver as pymunk bodies.

:class:`PymunkEngine` provides :class:`~sandpic.physics.engines.Engine`.

- Time: pymunk advances ``DT = 1/60`` per step (its solver constants are tuned for
  that); velocities are scaled by ``DT`` on the way in and out, so the engine's interface
  is in px per step (:mod:`sandpic.physics.units`).
- Contact: pymunk has one Coulomb friction coefficient per shape, combined as the product
  of the two shapes' coefficients. The paper sets static = dynamic = 0.4, so the one
  coefficient is that value; each shape gets ``sqrt(friction)`` so that a grain-grain
  contact has exactly ``friction`` (grain-wall contacts too: walls get ``sqrt`` as well).
  Restitution is ``elasticity``, combined the same way.
- Rolling: grains do not rotate (infinite moment of inertia). Real sand grains are angular
  and do not roll like ideal discs; without this a 2D disc pile stays near 10 degrees
  whatever the friction, and the pile shape could not follow friction (Fig. 9).
- Overlap: the solver pushes overlapping shapes apart by ``physics.overlap_fix`` of the
  overlap per step, with a slop of ``physics.slop`` of the smallest diameter
  (:func:`~sandpic.physics.engines.contact_numerics`: 0.3 and 5 % by default).
- Walls: floor, side walls and a ceiling are segments ``WALL`` px thick, far thicker
  than any step, so nothing tunnels out of the window.
- The solver is single-threaded: pymunk's threaded solver is not deterministic.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk
import pymunk.batch
from numpy.typing import NDArray

from sandpic.physics.engines import Fall, State, contact_numerics
from sandpic.physics.units import Stepping
from sandpic.scene import Scene

__all__ = ["DT", "HASH_CELLS", "PILE_SKIN", "WALL", "PymunkEngine"]

#: pymunk time per step.
DT = 1.0 / 60.0
#: Thickness (radius) of floor, walls and ceiling, px.
WALL = 20.0
#: Cells of the solver's spatial hash (pymunk suggests about ten times the shapes).
HASH_CELLS = 200_000
#: Depth of the settled pile's blocks under their lower knot, px (two large grains).
PILE_SKIN = 2.0


class PymunkEngine:
    """A pymunk space holding the window's walls, the settled pile and the grains in the
    solver.

    Grains are identified by their index in the :class:`~sandpic.grains.GrainField`;
    :meth:`state` reads every simulated grain in one batch call.
    """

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
        self._width, self._height = float(w.width), float(w.height)
        self._terminal, self._gravity = steps.terminal, steps.gravity
        self._fall = fall  # each grain's own (c, G), or None: the one for all
        self.radius, self.mass = radius, mass
        self.space = pymunk.Space(threaded=False)
        self.space.iterations = p.iterations
        self.space.gravity = (0.0, steps.gravity / DT**2)
        fix, self.space.collision_slop = contact_numerics(scene)
        self.space.collision_bias = (1.0 - fix) ** (1.0 / DT)
        # Grains are all about one size: a spatial hash with cells of two large grains beats
        # pymunk's default bounding-box tree (measured: 23 s against 30 s, 12,500 grains).
        self.space.use_spatial_hash(2.0 * max(scene.diameter_px()), HASH_CELLS)
        self.friction = math.sqrt(p.friction)
        self.elasticity = math.sqrt(p.restitution)
        self._walls()
        self._bodies: dict[int, tuple[pymunk.Body, pymunk.Circle]] = {}
        self._ids = np.zeros(0, dtype=np.uintp)  # sorted pymunk body ids
        self._grain_of_id = np.zeros(0, dtype=np.int64)
        self._buffer = pymunk.batch.Buffer()
        self._clipped = pymunk.batch.Buffer()
        self._floor: dict[int, pymunk.Poly] = {}
        self._knots = np.zeros(0)
        self.steps = 0
        self.body_steps = 0

    def _walls(self) -> None:
        W, H, T = self._width, self._height, WALL
        for a, b in (
            ((-T, H + T), (W + T, H + T)),  # floor: top surface at y = H
            ((-T, -T), (-T, H + T)),  # left wall: inner face at x = 0
            ((W + T, -T), (W + T, H + T)),  # right wall: inner face at x = W
            ((-T, -T), (W + T, -T)),  # ceiling: lower face at y = 0
        ):
            self._static(a, b, T)

    def _static(self, a: tuple[float, float], b: tuple[float, float], r: float) -> pymunk.Segment:
        seg = pymunk.Segment(self.space.static_body, a, b, r)
        seg.friction, seg.elasticity = self.friction, self.elasticity
        self.space.add(seg)
        return seg

    def __len__(self) -> int:
        return len(self._bodies)

    def add(
        self,
        grains: NDArray[np.int64],
        x: NDArray[np.float64],
        y: NDArray[np.float64],
        vx: NDArray[np.float64],
        vy: NDArray[np.float64],
    ) -> None:
        """Add grains at ``(x, y)`` with velocity ``(vx, vy)`` px per step."""
        ids = np.empty(grains.shape[0], dtype=np.uintp)
        for k, (i, px, py, ux, uy) in enumerate(
            zip(grains.tolist(), x.tolist(), y.tolist(), vx.tolist(), vy.tolist(), strict=True)
        ):
            body = pymunk.Body(float(self.mass[i]), math.inf)
            body.position = (px, py)
            body.velocity = (ux / DT, uy / DT)
            shape = pymunk.Circle(body, float(self.radius[i]))
            shape.friction, shape.elasticity = self.friction, self.elasticity
            self.space.add(body, shape)
            self._bodies[i] = (body, shape)
            ids[k] = body.id
        self._index(np.concatenate([self._ids, ids]), np.concatenate([self._grain_of_id, grains]))

    def remove(self, grains: NDArray[np.int64]) -> None:
        """Take grains out of the simulation for good.

        pymunk removes a shape by a pass over every contact cached in the space
        (cpSpaceFilterArbiters): 15 ms a grain with 57,000 grains in a pile, measured,
        so fixing a cycle's grains one by one cost more than stepping. The cache is
        emptied first (:meth:`_forget_contacts`), which makes each removal a pass over
        an empty table (0.02 ms a grain at 50,000; 0.1 s for the emptying)."""
        if not grains.size:
            return
        saved = self._forget_contacts()
        for i in grains.tolist():
            body, shape = self._bodies.pop(i)
            self.space.remove(body, shape)
        keep = ~np.isin(self._grain_of_id, grains)
        self._index(self._ids[keep], self._grain_of_id[keep])
        self._restore(saved)

    def _forget_contacts(self) -> tuple[NDArray[np.uintp], NDArray[np.float64]]:
        """Empty pymunk's contact cache: move every grain far apart above the window
        and take one step without gravity in which no contact persists; returns every
        body's id, position and velocity from before, for :meth:`_restore`. The contacts
        are found again on the next step, without their warm-started impulses."""
        fields = pymunk.batch.BodyFields.POSITION | pymunk.batch.BodyFields.VELOCITY
        self._buffer.clear()
        pymunk.batch.get_space_bodies(
            self.space, fields | pymunk.batch.BodyFields.BODY_ID, self._buffer
        )
        ids = np.frombuffer(self._buffer.int_buf(), dtype=np.uintp).copy()
        saved = np.frombuffer(self._buffer.float_buf(), dtype=np.float64).reshape(-1, 4).copy()
        apart = saved.copy()
        ours = np.isin(ids, self._ids)  # the static body stays where it is
        k = np.arange(ids.shape[0])
        span = math.ceil(math.sqrt(ids.shape[0]))
        step = 4.0 * float(self.radius.max()) + 1.0
        apart[ours, 0] = step * (k[ours] % span)
        apart[ours, 1] = -self._height - WALL - step * (1 + k[ours] // span)
        apart[ours, 2:] = 0.0
        self._clipped.set_float_buf(apart.ravel())
        pymunk.batch.set_space_bodies(self.space, fields, self._clipped)
        persistence, gravity = self.space.collision_persistence, self.space.gravity
        self.space.collision_persistence, self.space.gravity = 1, (0.0, 0.0)
        self.space.step(DT)
        self.space.collision_persistence, self.space.gravity = persistence, gravity
        return ids, saved

    def _restore(self, saved: tuple[NDArray[np.uintp], NDArray[np.float64]]) -> None:
        """Put the bodies still in the space back where :meth:`_forget_contacts` found them."""
        ids, values = saved
        order = np.argsort(ids)
        self._buffer.clear()
        pymunk.batch.get_space_bodies(self.space, pymunk.batch.BodyFields.BODY_ID, self._buffer)
        now = np.frombuffer(self._buffer.int_buf(), dtype=np.uintp)
        back = values[order[np.searchsorted(ids, now, sorter=order)]]
        fields = pymunk.batch.BodyFields.POSITION | pymunk.batch.BodyFields.VELOCITY
        self._clipped.set_float_buf(back.ravel())
        pymunk.batch.set_space_bodies(self.space, fields, self._clipped)

    def place(
        self, grains: NDArray[np.int64], x: NDArray[np.float64], y: NDArray[np.float64]
    ) -> None:
        """Move grains to ``(x, y)`` and stop them (rare: a loop over the grains given)."""
        for i, px, py in zip(grains.tolist(), x.tolist(), y.tolist(), strict=True):
            body = self._bodies[i][0]
            body.position, body.velocity = (px, py), (0.0, 0.0)

    def _index(self, ids: NDArray[np.uintp], grain: NDArray[np.int64]) -> None:
        order = np.argsort(ids, kind="stable")
        self._ids, self._grain_of_id = ids[order], grain[order]

    def sleep(self, grains: NDArray[np.int64], *, wake_speed: float) -> None:
        """Not here: the scene's checks refuse ``physics.sleep`` on this engine."""
        raise ValueError("the pymunk engine does not put grains to sleep")

    def woken(self) -> NDArray[np.int64]:
        """None: no grain sleeps here."""
        return np.zeros(0, np.int64)

    def state(self, *, by_grain: bool = True) -> State:
        """``(grain, x, y, vx, vy)`` of every simulated grain, velocities in px per step,
        sorted by grain index (whatever ``by_grain`` says). One batch read, no Python loop
        over bodies."""
        if not self._bodies:
            empty = np.zeros(0)
            return np.zeros(0, np.int64), empty, empty, empty, empty
        self._buffer.clear()
        fields = (
            pymunk.batch.BodyFields.BODY_ID
            | pymunk.batch.BodyFields.POSITION
            | pymunk.batch.BodyFields.VELOCITY
        )
        pymunk.batch.get_space_bodies(self.space, fields, self._buffer)
        ids = np.frombuffer(self._buffer.int_buf(), dtype=np.uintp)
        values = np.frombuffer(self._buffer.float_buf(), dtype=np.float64).reshape(-1, 4)
        at = np.minimum(np.searchsorted(self._ids, ids), self._ids.shape[0] - 1)
        ours = self._ids[at] == ids  # the static body (walls, pile polyline) is listed too
        grain = self._grain_of_id[at[ours]]
        order = np.argsort(grain)
        v = values[ours][order]
        return grain[order], v[:, 0], v[:, 1], v[:, 2] * DT, v[:, 3] * DT

    def step(self, n: int = 1) -> None:
        """Advance ``n`` steps, holding velocities at the terminal speed (module docstring)."""
        bodies = len(self._bodies)
        for _ in range(n):
            self._hold_terminal()
            self.space.step(DT)
        self.steps += n
        self.body_steps += n * bodies

    def _hold_terminal(self) -> None:
        """Clip every body's velocity components in one batch read and write."""
        if not self._bodies:
            return
        if self._fall is not None:
            self._hold_each()
            return
        self._buffer.clear()
        pymunk.batch.get_space_bodies(self.space, pymunk.batch.BodyFields.VELOCITY, self._buffer)
        v = np.frombuffer(self._buffer.float_buf(), dtype=np.float64).reshape(-1, 2) * DT
        c, top = self._terminal, self._terminal - self._gravity
        if np.abs(v[:, 0]).max() <= c and v[:, 1].min() >= -c and v[:, 1].max() <= top:
            return
        held = np.empty_like(v)
        held[:, 0] = np.clip(v[:, 0], -c, c)
        held[:, 1] = np.clip(v[:, 1], -c, top)
        self._clipped.set_float_buf((held / DT).ravel())
        pymunk.batch.set_space_bodies(self.space, pymunk.batch.BodyFields.VELOCITY, self._clipped)

    def _hold_each(self) -> None:
        """With a ``fall``: the space pulls every body with the largest gravity ``G``, so
        each body's vertical velocity is first lowered by ``G - G_k`` (its own ``G_k``
        acts over the step), then held within its own ``c_k`` (vertically ``c_k - G``,
        which the space's gravity tops up to ``c_k``)."""
        self._buffer.clear()
        fields = pymunk.batch.BodyFields.BODY_ID | pymunk.batch.BodyFields.VELOCITY
        pymunk.batch.get_space_bodies(self.space, fields, self._buffer)
        ids = np.frombuffer(self._buffer.int_buf(), dtype=np.uintp)
        v = np.frombuffer(self._buffer.float_buf(), dtype=np.float64).reshape(-1, 2) * DT
        at = np.minimum(np.searchsorted(self._ids, ids), self._ids.shape[0] - 1)
        ours = self._ids[at] == ids  # the static body (walls, pile polyline) is listed too
        grain = self._grain_of_id[at]
        c_of, g_of = self._fall  # type: ignore[misc]
        c = np.where(ours, c_of[grain], np.inf)
        lower = np.where(ours, self._gravity - g_of[grain], 0.0)
        held = np.empty_like(v)
        held[:, 0] = np.clip(v[:, 0], -c, c)
        held[:, 1] = np.clip(v[:, 1] - lower, -c, c - self._gravity)
        self._clipped.set_float_buf((held / DT).ravel())
        pymunk.batch.set_space_bodies(self.space, pymunk.batch.BodyFields.VELOCITY, self._clipped)

    def set_floor(self, x: NDArray[np.float64], y: NDArray[np.float64]) -> None:
        """Make the settled pile a static polyline through the knots ``(x[k], y[k])``
        (window y; the knots' ``x`` stay the same from call to call).

        One convex block joins each pair of neighbouring knots: a few thousand static
        shapes, never one per grain (pymunk issue #168). Its top runs exactly along the
        polyline and it reaches ``PILE_SKIN`` px below its lower knot, so nothing sinks into
        the pile or is pushed through its top, however steep. The blocks that moved are
        reshaped in place and reindexed: removing a shape costs a pass over every cached
        contact in the space (cpSpaceRemoveShape: 0.36 ms each at 12,500 grains)."""
        if self._knots.shape != y.shape:
            self._knots = np.full_like(y, self._height)  # the bare floor
        old = self._knots
        moved = np.flatnonzero((y[:-1] != old[:-1]) | (y[1:] != old[1:]))
        for k in moved.tolist():
            x0, x1 = float(x[k]), float(x[k + 1])
            y0, y1 = float(y[k]), float(y[k + 1])
            bottom = max(y0, y1) + PILE_SKIN
            corners = [(x0, y0), (x1, y1), (x1, bottom), (x0, bottom)]
            block = self._floor.get(k)
            if block is None:
                block = pymunk.Poly(self.space.static_body, corners)
                block.friction, block.elasticity = self.friction, self.elasticity
                self.space.add(block)
                self._floor[k] = block
            else:
                block.unsafe_set_vertices(corners)
                self.space.reindex_shape(block)
        self._knots = y.copy()
