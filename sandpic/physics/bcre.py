"""The two-layer baseline (Sec. 8): grains at rest leave the solver and raise the settled
pile.

Moving grains are bodies; a grain slower than the static threshold at the end of two cycles
in a row (not only at a turning point of its motion) leaves the solver, with every resting
grain it would cover (:meth:`sandpic.physics.pile.Pile.settle`), and raises the settled
pile, a height field the engine sees as its floor. With ``physics.bodies_in_flight`` its
grains are bodies from their release, as ``full``'s are, instead of flights
(:mod:`sandpic.physics.bodies`).
"""

from __future__ import annotations

from functools import partial

import numpy as np
from numpy.typing import NDArray

from sandpic.physics import bodies
from sandpic.physics.pile import Pile
from sandpic.scene import Scene

__all__ = ["Bcre", "simulate"]


class Bcre(bodies.Rules):
    """Settles the grains slow at this cycle's end and the last one's."""

    def __init__(self, scene: Scene, pile: Pile) -> None:
        super().__init__(scene, pile)
        self.slow_before = np.zeros(pile.layer.shape[0], dtype=bool)  # slow at the last end

    def cycle(
        self,
        g: NDArray[np.int64],
        x: NDArray[np.float64],
        height: NDArray[np.float64],
        speed: NDArray[np.float64],
    ) -> None:
        slow = speed < self.pile.threshold
        rest = slow & self.slow_before[g]
        self.slow_before[g] = slow
        if rest.any():
            self.pile.settle(g, x, height, speed, rest)


#: The ``bcre`` deposit model (:func:`sandpic.physics.bodies.run` with these rules).
simulate = partial(bodies.run, Bcre)
