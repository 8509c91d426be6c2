"""Release: grains leave their cells through the outlet (Sec. 7, Eq. 2, Fig. 10).

A released grain starts at rest vertically with the horizontal velocity that carries it
to the outlet as it falls ``D_y`` to the cell's bottom line: Eq. 2 solves ``D_x = v_x t``,
``D_y = g t**2 / 2``, giving ``v_x = D_x * sqrt(g / (2 D_y))``; we solve ``D_x = v_x t`` with
``t`` the time the fall takes under our stepping, which is Eq. 2 until the grain reaches the
terminal speed (see :mod:`sandpic.physics.units`) and longer after. Our reading: ``D_x`` is
measured to the nearest point of the outlet (15 mm = 75 px wide, centred on the bottom
line), so grains above the outlet fall straight and the others are thrown into it; with a
zero-width outlet this is Eq. 2 to the letter. ``D_y`` is at least half a pixel, and
``|v_x|`` is held to the terminal speed, so a grain far out near a flat cell's bottom line
lands short of the outlet.

:class:`Flights` advances grains in free flight in closed form, with exactly the discrete
update an engine applies to a lone body: it holds the velocity within the terminal speed
(``v = min(v, c - G)``), moves by it (``y += v``), then adds gravity (``v = min(v + G, c)``),
so a grain falls ``min(k G, c - G)`` in step ``k + 1``, and one handed to the solver at landing
is where the solver would have put it; Eq. 2's fall time (:func:`~sandpic.physics.units.fall_time`)
is this fall's. A flight that reaches a
side wall bounces off it with the scene's restitution, as a body does off the wall segment:
held at the wall, a stream thrown at it would fall in one line of grains inside each other.
The bounce brakes its fall as the wall's friction brakes a body's: the impact's normal
impulse is ``(1 + e) |v_x|`` a unit of mass, and Coulomb friction takes up to ``friction``
times that from the downward speed (no more than the grain has), after which it falls and
gathers speed again.
"""

from __future__ import annotations

from typing import TypeAlias

import numba
import numpy as np
from numpy.typing import NDArray

from sandpic.grains import Cells, GrainField
from sandpic.physics.buffers import Buffers
from sandpic.physics.settling import sinking
from sandpic.physics.units import Stepping, fall_time
from sandpic.scene import Scene

__all__ = ["Flights", "class_fall", "launch_velocity"]

F8: TypeAlias = NDArray[np.float64]
I8: TypeAlias = NDArray[np.int64]


def launch_velocity(
    scene: Scene, grains: GrainField, cells: Cells, steps: Stepping
) -> NDArray[np.float64]:
    """Horizontal launch velocity of every grain, px per step (Eq. 2).

    Examples
    --------
    >>> import numpy as np
    >>> from sandpic.grains import Cells, GrainField
    >>> from sandpic.physics.units import Stepping, fall_time
    >>> from sandpic.scene import Scene
    >>> g = GrainField(np.array([10.0, 100.0]), np.array([42.0, 42.0]), np.zeros(2, np.uint8),
    ...                np.zeros(2, np.uint8), np.zeros(2, np.int16))
    >>> one = np.ones(1)
    >>> c = Cells(np.zeros(1, np.uint8), one, one, one, one, one, 100 * one, 50 * one,
    ...           np.zeros(2, np.int32))
    >>> v = launch_velocity(Scene(), g, c, Stepping(1e-4, 1.0, 1.0, 0.0))
    >>> round(float(v[0]), 4), float(v[1])  # ~ (100 - 37.5 - 10) * sqrt(1e-4 / 16), Eq. 2
    (0.1311, 0.0)
    """
    half = scene.physics.outlet_width_mm / scene.window.mm_per_px / 2.0
    cell = cells.grain_cell
    ox, oy = cells.outlet_x[cell], cells.outlet_y[cell]
    dx = np.clip(grains.x, ox - half, ox + half) - grains.x  # towards the outlet
    dy = np.maximum(oy - grains.y, 0.5)
    c, g = class_fall(scene, steps, grains.cls)
    return np.clip(dx / fall_time(dy, gravity=g, terminal=c), -c, c)


def class_fall(
    scene: Scene, steps: Stepping, cls: NDArray[np.uint8]
) -> tuple[float | NDArray[np.float64], float | NDArray[np.float64]]:
    """Terminal speed and gravity a step of grains of classes ``cls``: the scene's own
    under ``physics.settling = "uniform"``, each class's under ``"water"``
    (:mod:`sandpic.physics.settling`)."""
    sink = sinking(scene, steps)
    if sink is None:
        return steps.terminal, steps.gravity
    return sink.terminal[cls], sink.gravity[cls]


class Flights:
    """Grains in free flight, advanced in closed form.

    After ``n`` steps a grain released at ``(x0, y0)`` with velocity ``(vx, 0)`` is at
    ``x0 + n vx``, ``y0 + sum(min(G k, c - G) for k in 0..n-1)`` with vertical velocity
    ``min(G n, c)`` (the engines' step under gravity and terminal speed, module docstring;
    ``gravity`` and ``terminal`` one for all, or per grain, indexed by grain as ``radius``).
    Past a side wall (grain ``i`` touches them at ``radius[i]`` and ``width - radius[i]``;
    ``radius`` is indexed by grain, as ``grain`` is) the grain is reflected back by
    ``restitution`` of the distance and moves away at ``-restitution * vx``, its downward
    speed cut by ``friction * (1 + restitution) * |vx|`` (to 0 at least) at the step it
    reached the wall; a grain that would reach the other wall too stops at it.

    Examples
    --------
    >>> import numpy as np
    >>> f = Flights(gravity=0.5, terminal=1.0, width=10, restitution=0.5, radius=np.ones(1))
    >>> f.launch(np.array([0]), np.array([5.0]), np.zeros(1), np.array([1.0]), 0)
    >>> x, _, _, vx = f.at(8)  # 4 px past x = 9, then back by half of that
    >>> float(x[0]), float(vx[0])
    (7.0, -0.5)
    """

    def __init__(
        self,
        gravity: float | NDArray[np.float64],
        terminal: float | NDArray[np.float64],
        width: int,
        restitution: float,
        radius: NDArray[np.float64],
        *,
        friction: float = 0.0,
    ) -> None:
        self.gravity, self.terminal = gravity, terminal
        self.width, self.restitution, self.grain_radius = float(width), restitution, radius
        self.friction = friction
        self._per_grain = isinstance(gravity, np.ndarray)
        self._g = np.atleast_1d(np.asarray(gravity, np.float64))
        self._c = np.atleast_1d(np.asarray(terminal, np.float64))
        self._n = 0
        f8 = np.float64
        self._start = Buffers(0, grain=np.int64, x0=f8, y0=f8, vx=f8, t0=np.int64)
        self._now = Buffers(0, x=f8, y=f8, vy=f8, vx=f8)

    def __len__(self) -> int:
        return self._n

    @property
    def grain(self) -> NDArray[np.int64]:
        """The flying grains, in the order of :meth:`at`'s arrays."""
        return self._start.grain[: self._n]

    def launch(
        self,
        grain: NDArray[np.int64],
        x0: NDArray[np.float64],
        y0: NDArray[np.float64],
        vx: NDArray[np.float64],
        step: int,
    ) -> None:
        """Start grains at ``step``."""
        n, k = self._n, grain.shape[0]
        start = self._start.reserve(n + k)
        start.grain[n : n + k], start.x0[n : n + k], start.y0[n : n + k] = grain, x0, y0
        start.vx[n : n + k], start.t0[n : n + k] = vx, step
        self._n = n + k

    def at(
        self, step: int
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Position and velocity ``(x, y, vy, vx)`` of every flying grain at ``step``: arrays
        of this object's, overwritten by the next call."""
        n, start, now = self._n, self._start, self._now.reserve(self._n)
        x, y, vy, vx = now.x[:n], now.y[:n], now.vy[:n], now.vx[:n]
        _fly(
            start.grain[:n], start.x0[:n], start.y0[:n], start.vx[:n], start.t0[:n], step,
            self._g, self._c, self._per_grain, self.grain_radius, self.width,
            self.restitution, self.friction, x, y, vy, vx,
        )  # fmt: skip
        return x, y, vy, vx

    def land(self, mask: NDArray[np.bool_]) -> NDArray[np.int64]:
        """Remove the grains selected by ``mask`` from flight; returns their indices."""
        n, start = self._n, self._start
        landed = start.grain[:n][mask]
        self._n = _keep(mask, start.grain, start.x0, start.y0, start.vx, start.t0)
        return landed


@numba.njit(cache=True, nogil=True, parallel=True)
def _fly(
    grain: I8, x0: F8, y0: F8, vx0: F8, t0: I8, step: int, g_of: F8, c_of: F8,
    per_grain: bool, radius: F8, width: float, e: float, mu: float, x: F8, y: F8, vy: F8,
    vx: F8,
) -> None:  # pragma: no cover - compiled  # fmt: skip
    """:meth:`Flights.at` into ``x, y, vy, vx``, each flight on its own (on every thread:
    the same bytes on any number)."""
    for i in numba.prange(grain.shape[0]):
        g = g_of[grain[i]] if per_grain else g_of[0]
        c = c_of[grain[i]] if per_grain else c_of[0]
        n = float(step - t0[i])
        r = radius[grain[i]]
        left, right = r, width - r
        free = x0[i] + n * vx0[i]
        past = free - right if free > right else (free - left if free < left else 0.0)
        x[i] = min(max(free - (1.0 + e) * past, left), right)
        vx[i] = -e * vx0[i] if past != 0.0 else vx0[i]
        if past == 0.0 or mu == 0.0 or vx0[i] == 0.0:  # no bounce, or none that brakes
            y[i] = y0[i] + _fallen(n, 0.0, g, c)
            vy[i] = min(g * n, c)
            continue
        wall = right if vx0[i] > 0.0 else left  # the step it passed the wall: the bounce
        hit = min(max(np.floor((wall - x0[i]) / vx0[i]) + 1.0, 1.0), n)  # 1: started past it
        v = max(min(g * hit, c) - mu * (1.0 + e) * abs(vx0[i]), 0.0)
        y[i] = y0[i] + _fallen(hit, 0.0, g, c) + _fallen(n - hit, v, g, c)
        vy[i] = min(v + g * (n - hit), c)


@numba.njit(cache=True, nogil=True)
def _fallen(n: float, v: float, g: float, c: float) -> float:  # pragma: no cover - compiled
    """How far a grain at downward speed ``v`` falls in ``n`` steps of the engines' update:
    each moves it by its speed held within ``c - g``, then adds ``g`` (held to ``c``)."""
    k = min(n, max(np.floor((c - g - v) / g) + 1.0, 0.0))  # moves v, v + g, .. under c - g
    return v * k + g * k * (k - 1) / 2 + (c - g) * (n - k)


@numba.njit(cache=True, nogil=True)
def _keep(
    drop: NDArray[np.bool_], grain: I8, x0: F8, y0: F8, vx: F8, t0: I8
) -> int:  # pragma: no cover - compiled
    """Keep, in order and in place, the first ``drop.shape[0]`` flights but those where
    ``drop`` is set; returns how many are kept."""
    kept = 0
    for i in range(drop.shape[0]):
        if not drop[i]:
            grain[kept], x0[kept], y0[kept] = grain[i], x0[i], y0[i]
            vx[kept], t0[kept] = vx[i], t0[i]
            kept += 1
    return kept
