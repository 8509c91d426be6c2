"""The reference model: every released grain is a body in the engine until the end of the
run, its flight included, and nothing leaves the solver."""

from __future__ import annotations

from functools import partial

from sandpic.physics import bodies

__all__ = ["Full", "simulate"]


class Full(bodies.Rules):
    """Flights are bodies from their release; no grain ever settles."""

    flies = False


#: The ``full`` deposit model (:func:`sandpic.physics.bodies.run` with these rules).
simulate = partial(bodies.run, Full)
