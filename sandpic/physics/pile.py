"""What the body models know of the grains that left the solver: every grain's layer and
last known place, and the envelope of the settled pile that the engine's floor follows.

:class:`Pile` lets grains leave the solver for good (:meth:`Pile.settle`, with the rule
that no moving grain is buried) and puts a grain that slipped under the settled pile back
on top (:meth:`Pile.lift_out_of_hollows`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sandpic.grains import GrainField, Layer
from sandpic.physics.engines import Engine
from sandpic.physics.layers import Envelope

__all__ = ["Pile"]


class Pile:
    """Every grain's layer and last known position, and the envelope of the grains that
    left the solver, which the engine's floor follows. Speeds under ``threshold`` (px per
    step) are at rest. Heights are px above the window's floor (``height`` px below its
    top); ``x`` and ``y`` are window px."""

    engine: Engine
    layer: NDArray[np.uint8]
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    radius: NDArray[np.float64]
    threshold: float
    height: float
    settled: Envelope

    def __init__(
        self,
        engine: Engine,
        grains: GrainField,
        radius: NDArray[np.float64],
        threshold: float,
        *,
        width: int,
        height: float,
    ) -> None:
        self.engine, self.radius, self.threshold = engine, radius, threshold
        self.height = height
        self.layer = np.full(len(grains), Layer.DYNAMIC, np.uint8)
        self.x, self.y = grains.x.copy(), grains.y.copy()
        self.settled = Envelope(width)

    def lift_out_of_hollows(
        self,
        g: NDArray[np.int64],
        x: NDArray[np.float64],
        height: NDArray[np.float64],
        speed: NDArray[np.float64],
    ) -> None:
        """Put any grain whose centre lies under the settled polyline back on top of it,
        at rest. Such a grain sits in a hollow of the settled pile, where the solver cannot
        see the grains that left (rare: the solver pushed it through a segment); it is not
        classified this cycle (its ``speed`` becomes infinite)."""
        floor = self.settled.at(x)
        hollow = height < floor
        if hollow.any():
            height[hollow] = floor[hollow] + self.radius[g[hollow]]
            speed[hollow] = np.inf
            self.engine.place(g[hollow], x[hollow], self.height - height[hollow])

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
        slow = speed < self.threshold
        # already under the polyline: the solver's business
        ignored = self.settled.beneath(x, radius, height, unless=np.zeros_like(chosen))
        kept = np.zeros_like(chosen)  # may not leave this cycle
        chosen = chosen.copy()
        while True:
            envelope = self.settled.copy()
            envelope.raise_over(x[chosen], height[chosen], radius[chosen])
            # grains beneath the old polyline are all ignored: only the raised knots matter
            covered = envelope.beneath(
                x, radius, height, unless=chosen | ignored, raised_from=self.settled
            )
            protected = covered & (~slow | kept)
            if protected.any():
                stay = self._over(x, radius, tops, protected, height, among=chosen)
                if not stay.any():  # covered where the old polyline runs high: leave be
                    ignored |= protected
                chosen &= ~stay
                kept |= stay
                continue
            if not covered.any():
                break
            chosen |= covered
        left = g[chosen]
        self.engine.remove(left)
        self.x[left], self.y[left] = x[chosen], self.height - height[chosen]
        self.layer[left] = Layer.FIXED
        self.settled = envelope
        self.engine.set_floor(envelope.x, self.height - envelope.heights)
        return chosen

    def _over(
        self,
        x: NDArray[np.float64],
        radius: NDArray[np.float64],
        tops: NDArray[np.float64],
        protected: NDArray[np.bool_],
        height: NDArray[np.float64],
        *,
        among: NDArray[np.bool_],
    ) -> NDArray[np.bool_]:
        """Grains ``among`` those given whose disc reaches a knot next to a protected grain
        and rises above that grain's centre: the grains that would cover it (the others
        are not tested: a disc's answer is its own)."""
        guard = self.settled.lowest_near(x[protected], radius[protected], height[protected])
        over = np.zeros_like(among)
        over[among] = self.settled.reaches_above(x[among], radius[among], tops[among], guard)
        return over
