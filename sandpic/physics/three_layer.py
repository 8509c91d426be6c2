"""The three-layer model (Sec. 8.1, Algorithm 2): grains leave the solver for good once
they are buried under a static skin.

Once a cycle of ``physics.cycle`` steps, landed grains are dynamic (``C_d``); slow ones on
gentle slopes become static (``C_s``, still bodies) and raise ``H_s``; static grains more
than ``static_thickness_mm`` under ``H_s`` where the static layer is that thick become fixed
(``C_f``): they leave the solver for good and raise ``H_f``, whose top is the settled
polyline (:mod:`sandpic.physics.layers`). A grain squeezed into another by more than
``SQUEEZED`` of a diameter (the weight of a deep heap in the solver presses it) is not at
rest: it is not made static, nor covered by grains leaving the solver, until the solver has
pushed it out (fixed, it would keep the overlap for good), for at most ``SQUEEZED_CYCLES``
cycles in a row: a squeeze that lasts is the steady weight of a deep heap, and holding it
back kept the heap in the solver and deepened it. A static grain squeezed later may still be
fixed: holding those back too cost far more than it mended (``benchmarks/physics-notes.md``,
"Squeezed grains").

With ``physics.sleep``, a grain made static sleeps in the solver (the engine's
``sleep``): it is no longer stepped, and wakes when a grain touching it moves at the static
speed or faster, dynamic again from the next cycle; static grains, asleep or not, are fixed
by the same rule.
"""

from __future__ import annotations

import math
from functools import partial

import numba
import numpy as np
from numpy.typing import NDArray

from sandpic.grains import Layer
from sandpic.physics import bodies
from sandpic.physics.layers import fixed_mask, raise_to, static_mask
from sandpic.physics.neighbours import bin_on_grid, each_grain, jit, threads_for
from sandpic.physics.pile import Pile
from sandpic.scene import Scene

__all__ = ["SQUEEZED", "SQUEEZED_CYCLES", "ThreeLayer", "simulate"]

#: Overlap, as a fraction of the smaller diameter, beyond which a grain is squeezed.
SQUEEZED = 0.2
#: Cycles in a row a grain may be held back as squeezed; after that the solver is not
#: pushing it out (the steady weight of a deep heap), and holding it only deepens the heap.
SQUEEZED_CYCLES = 5


class ThreeLayer(bodies.Rules):
    """Algorithm 2 once a cycle, with the height fields ``H_s`` (``h_static``) and ``H_f``
    (``h_fixed``) per pixel column and the squeeze rule (module docstring)."""

    def __init__(self, scene: Scene, pile: Pile) -> None:
        super().__init__(scene, pile)
        p, width = scene.physics, scene.window.width
        self.alpha = math.radians(p.static_angle_deg)
        self.thickness = p.static_thickness_mm / scene.window.mm_per_px
        self.h_static, self.h_fixed = np.zeros(width), np.zeros(width)
        self.squeezed_for = np.zeros(pile.layer.shape[0], np.int32)  # cycles in a row
        # Fixed grains near the settled polyline's top (it only rises: once under, for good)
        self.surface = np.zeros(0, np.int64)
        self.sleeps = bool(p.sleep)

    def cycle(
        self,
        g: NDArray[np.int64],
        x: NDArray[np.float64],
        height: NDArray[np.float64],
        speed: NDArray[np.float64],
    ) -> None:
        """One pass of Algorithm 2 over the grains in the solver."""
        pile = self.pile
        layer = pile.layer
        if self.sleeps:
            woken = pile.engine.woken()
            layer[woken[layer[woken] == Layer.STATIC]] = Layer.DYNAMIC
        squeezed = self.squeezed(g, x, height)  # not at rest: not made static, not covered
        self.squeezed_for[g] = np.where(squeezed, self.squeezed_for[g] + 1, 0)
        squeezed &= self.squeezed_for[g] <= SQUEEZED_CYCLES
        speed = np.where(squeezed, np.inf, speed)
        dynamic = layer[g] == Layer.DYNAMIC
        joins = dynamic & static_mask(
            x, height, speed, self.h_static, threshold=pile.threshold, alpha=self.alpha
        )
        layer[g[joins]] = Layer.STATIC
        raise_to(self.h_static, x[joins], height[joins])
        if self.sleeps:
            pile.engine.sleep(g[joins], wake_speed=pile.threshold)
        static = layer[g] == Layer.STATIC
        fix = static & fixed_mask(x, height, self.h_static, self.h_fixed, thickness=self.thickness)
        if fix.any():
            left = pile.settle(g, x, height, speed, fix)
            raise_to(self.h_fixed, x[left], height[left])
            self.surface = np.union1d(self.surface, g[left])

    def squeezed(
        self, g: NDArray[np.int64], x: NDArray[np.float64], height: NDArray[np.float64]
    ) -> NDArray[np.bool_]:
        """Which solver grains overlap another grain (in the solver, or fixed at the top of
        the settled pile) or the floor by more than ``SQUEEZED`` of the smaller diameter:
        still pressed by the grains above, not yet at rest (fixed, they would keep the
        overlap for good). Grain by grain on a grid (:func:`_squeezed`)."""
        pile = self.pile
        reach = 2.0 * float(pile.radius.max())
        fixed = self.surface
        fx, fh = pile.x[fixed], pile.height - pile.y[fixed]
        top = fh + pile.radius[fixed] > pile.settled.at(fx) - reach
        fixed, fx, fh = fixed[top], fx[top], fh[top]
        self.surface = fixed
        ax, ah = np.concatenate([x, fx]), np.concatenate([height, fh])
        ar = np.concatenate([pile.radius[g], pile.radius[fixed]])
        with threads_for(g.shape[0]):
            return _squeezed(ax, ah, ar, g.shape[0], reach)


@each_grain
def _squeezed(
    x: NDArray[np.float64], h: NDArray[np.float64], r: NDArray[np.float64], n: int, reach: float
) -> NDArray[np.bool_]:  # pragma: no cover - compiled
    """:meth:`ThreeLayer.squeezed` for the first ``n`` of the grains ``(x, h, r)`` (height
    ``h`` above the floor; the rest are fixed grains at the pile's top, which count only as
    partners), grain by grain over ``numba.prange``: each looks for a partner overlapping it
    too deep in the 3 x 3 cells of a grid ``reach`` wide around its own (every partner it can
    overlap is within ``reach``)."""
    x0, y0 = x.min(), h.min()
    cols = math.floor((x.max() - x0) / reach) + 1
    rows = math.floor((h.max() - y0) / reach) + 1
    start, order = bin_on_grid(x, h, x0, y0, reach, cols, rows)
    squeezed = np.empty(n, np.bool_)
    for i in numba.prange(n):
        squeezed[i] = h[i] < (1.0 - 2.0 * SQUEEZED) * r[i] or _pressed(
            i, x, h, r, start, order, x0, y0, reach, cols, rows
        )
    return squeezed


@jit
def _pressed(
    i: int,
    x: NDArray[np.float64],
    h: NDArray[np.float64],
    r: NDArray[np.float64],
    start: NDArray[np.int64],
    order: NDArray[np.int64],
    x0: float,
    y0: float,
    reach: float,
    cols: int,
    rows: int,
) -> bool:  # pragma: no cover - compiled
    """Whether another grain of the grid (:func:`bin_on_grid`) overlaps grain ``i`` by more
    than ``SQUEEZED`` of the smaller diameter."""
    col = math.floor((x[i] - x0) / reach)
    row = math.floor((h[i] - y0) / reach)
    for cell_row in range(max(row - 1, 0), min(row + 2, rows)):
        for cell_col in range(max(col - 1, 0), min(col + 2, cols)):
            cell = cell_row * cols + cell_col
            for a in range(start[cell], start[cell + 1]):
                j = order[a]
                if j == i:
                    continue
                over = r[i] + r[j] - math.hypot(x[i] - x[j], h[i] - h[j])
                if over > SQUEEZED * 2.0 * min(r[i], r[j]):
                    return True
    return False


#: The ``three_layer`` deposit model (:func:`sandpic.physics.bodies.run` with these rules).
simulate = partial(bodies.run, ThreeLayer)
