"""What the rest of sandpic knows of a deposit model: its :class:`Model` descriptor.

A descriptor names the function that runs the model (imported only when a run needs it,
so that reading scenes and planning sweeps load no physics), the physics keys whose
default the model sets, its checks of the scene's physics, whether it steps grains in an
engine (``physics.engine`` applies), and what a run costs (for ``sandpic sweep plan``).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from sandpic.grains import Deposit
    from sandpic.scene import Physics

__all__ = ["ANY_ENGINE", "Model"]

#: The key of :attr:`Model.cost` for a model that steps no engine.
ANY_ENGINE = "any"


@dataclass(frozen=True)
class Model:
    """A registered deposit model.

    ``target`` is ``"module:function"``, the function
    ``f(scene, grains, cells, schedule, *, rng, progress, record) -> Deposit``.
    ``defaults``: physics keys whose default this model sets (a scene that leaves them
    out gets these, however it was built); ``engine_defaults[engine]`` sets more of them,
    or other values, on that engine (:meth:`defaults_on`). ``check(physics)`` returns
    ``(key, problem)`` for a physics the model cannot run, or None.
    ``cost[engine] = (a, b)``: a run's deposit on that engine takes
    ``a * (grains / 1e5) * (width / 1000) ** b`` seconds on one core of the benchmark
    machine (:func:`sandpic.sweep.plan.estimate_seconds`); a
    model without an engine has one entry, :data:`ANY_ENGINE`.
    """

    name: str
    target: str
    summary: str
    cost: Mapping[str, tuple[float, float]]
    engine: bool = False
    defaults: Mapping[str, Any] = field(default_factory=dict)
    engine_defaults: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    check: Callable[[Physics], tuple[str, str] | None] | None = None

    def cost_on(self, engine: str) -> tuple[float, float]:
        """``(a, b)`` of a run on ``engine`` (the same for every engine if the model has
        none)."""
        return self.cost[engine if self.engine else ANY_ENGINE]

    def defaults_on(self, engine: str) -> dict[str, Any]:
        """The physics keys this model sets by default when it runs on ``engine``."""
        own = self.engine_defaults.get(engine, {}) if self.engine else {}
        return {**self.defaults, **own}

    def load(self) -> Callable[..., Deposit]:
        """The function that runs the model."""
        module, _, name = self.target.partition(":")
        run: Callable[..., Deposit] = getattr(importlib.import_module(module), name)
        return run
