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
update the solver applies to a lone body (``v = min(v + G, c); y += v`` per step), so a grain
handed to the solver at landing is where the solver would have put it. A flight that reaches a
side wall bounces off it with the scene's restitution, as a body does off the wall segment:
held at the wall, a stream thrown at it would fall in one line of grains inside each other.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sandpic.grains import Cells, GrainField
from sandpic.physics.settling import sinking
from sandpic.physics.units import Stepping
from sandpic.scene import Scene

__all__ = ["Flights", "fall_time", "launch_velocity"]


def launch_velocity(
    scene: Scene, grains: GrainField, cells: Cells, steps: Stepping
) -> NDArray[np.float64]:
    """Horizontal launch velocity of every grain, px per step (Eq. 2).

    Examples
    --------
    >>> import numpy as np
    >>> from sandpic.grains import Cells, GrainField
    >>> from sandpic.physics.units import Stepping
    >>> from sandpic.scene import Scene
    >>> g = GrainField(np.array([10.0, 100.0]), np.array([42.0, 42.0]), np.zeros(2, np.uint8),
    ...                np.zeros(2, np.uint8), np.zeros(2, np.int16))
    >>> one = np.ones(1)
    >>> c = Cells(np.zeros(1, np.uint8), one, one, one, one, one, 100 * one, 50 * one,
    ...           np.zeros(2, np.int32))
    >>> v = launch_velocity(Scene(), g, c, Stepping(1e-4, 1.0, 1.0, 0.0))
    >>> round(float(v[0]), 4), float(v[1])  # ~ (100 - 37.5 - 10) * sqrt(1e-4 / 16), Eq. 2
    (0.1314, 0.0)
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


def fall_time(
    depth: NDArray[np.float64],
    *,
    gravity: float | NDArray[np.float64],
    terminal: float | NDArray[np.float64],
) -> NDArray[np.float64]:
    """Steps a grain needs to fall ``depth`` px from rest, ``v_n = min(G n, c)`` (``G`` and
    ``c`` one for all, or one per grain).

    Examples
    --------
    >>> import numpy as np
    >>> fall_time(np.array([0.75, 5.5]), gravity=0.25, terminal=1.0)  # knee after 4 steps
    array([2., 7.])
    """
    knee = np.floor(np.divide(terminal, gravity))  # last step still accelerating
    knee_depth = gravity * knee * (knee + 1) / 2.0
    accelerating = (np.sqrt(1.0 + 8.0 * depth / gravity) - 1.0) / 2.0
    return np.where(depth <= knee_depth, accelerating, knee + (depth - knee_depth) / terminal)


class Flights:
    """Grains in free flight, advanced in closed form.

    After ``n`` steps a grain released at ``(x0, y0)`` with velocity ``(vx, 0)`` is at
    ``x0 + n vx``, ``y0 + sum(min(G k, c) for k in 1..n)`` with vertical velocity
    ``min(G n, c)`` (the solver's semi-implicit Euler under gravity and terminal speed;
    ``gravity`` and ``terminal`` one for all, or per grain, indexed by grain as ``radius``).
    Past a side wall (grain ``i`` touches them at ``radius[i]`` and ``width - radius[i]``;
    ``radius`` is indexed by grain, as ``grain`` is) the grain is reflected back by
    ``restitution`` of the distance and moves away at ``-restitution * vx``; a grain that
    would reach the other wall too stops at it.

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
    ) -> None:
        self.gravity, self.terminal = gravity, terminal
        self.width, self.restitution, self.grain_radius = float(width), restitution, radius
        self.grain = np.zeros(0, np.int64)
        self.x0 = np.zeros(0)
        self.y0 = np.zeros(0)
        self.vx = np.zeros(0)
        self.t0 = np.zeros(0, np.int64)

    def __len__(self) -> int:
        return int(self.grain.shape[0])

    def launch(
        self,
        grain: NDArray[np.int64],
        x0: NDArray[np.float64],
        y0: NDArray[np.float64],
        vx: NDArray[np.float64],
        step: int,
    ) -> None:
        """Start grains at ``step``."""
        self.grain = np.concatenate([self.grain, grain])
        self.x0 = np.concatenate([self.x0, x0])
        self.y0 = np.concatenate([self.y0, y0])
        self.vx = np.concatenate([self.vx, vx])
        self.t0 = np.concatenate([self.t0, np.full(grain.shape[0], step, np.int64)])

    def at(
        self, step: int
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Position and velocity ``(x, y, vy, vx)`` of every flying grain at ``step``."""
        n = (step - self.t0).astype(np.float64)
        g, c = self._own(self.gravity), self._own(self.terminal)
        knee = np.floor(np.divide(c, g))
        k = np.minimum(n, knee)
        fallen = g * k * (k + 1) / 2 + c * (n - k)
        r = self.grain_radius[self.grain]
        left, right = r, self.width - r
        free = self.x0 + n * self.vx
        past = np.where(free > right, free - right, np.where(free < left, free - left, 0.0))
        e = self.restitution
        x = np.clip(free - (1.0 + e) * past, left, right)
        vx = np.where(past != 0.0, -e * self.vx, self.vx)
        return x, self.y0 + fallen, np.minimum(g * n, c), vx

    def _own(self, value: float | NDArray[np.float64]) -> float | NDArray[np.float64]:
        """A per-grain ``value`` for the flying grains, or the one for all."""
        return value[self.grain] if isinstance(value, np.ndarray) else value

    def land(self, mask: NDArray[np.bool_]) -> NDArray[np.int64]:
        """Remove the grains selected by ``mask`` from flight; returns their indices."""
        landed = self.grain[mask]
        keep = ~mask
        self.grain, self.x0, self.y0 = self.grain[keep], self.x0[keep], self.y0[keep]
        self.vx, self.t0 = self.vx[keep], self.t0[keep]
        return landed
