"""How a scene's physical units map onto solver steps, the same for every engine.

- Length: 1 unit = 1 window pixel = ``window.mm_per_px`` mm (0.2 mm), so S1/S2 grains
  are 1 px wide and S3/S4 grains 0.5 px. y points down, as in the window.
- Steps: what matters is the displacement per step. No grain may move more than
  ``v_max = step_fraction * d_min`` px per step (0.45 of the smallest diameter: a 1 px
  grain starts to pass a zero-thickness segment at 0.55 px per step).
- Water: the frame holds water, so grains fall at a terminal speed. Each velocity
  component is held within ``c = v_max / sqrt(2)`` px per step (so ``|v| <= v_max``):
  before every step an engine clips its velocities to ``c`` (vertically to ``c - G``,
  which gravity tops up to ``c``). Gravity per step ``G = c**2 / (2 h)`` makes a grain
  reach ``c`` after falling ``h = physics.terminal_fall_mm`` from rest.
- Real time: one step stands for the paper's PhysX step, ``physics.step_seconds`` =
  0.016 s; gravity is the paper's 9.81 m/s^2 scaled by ``G / (g * dt**2)`` (about 1e-4
  at the defaults: sand in the frame sinks slowly through water), which keeps
  displacements per step small while speeds given in m/s keep their meaning per step:
  the static-layer threshold 3e-5 m/s is 0.48 micrometres = 0.0024 px per step.
- Mass: ``density * pi * r**2`` (a 2D disc of the class's density); only mass ratios matter.
- Substeps: the keys above, and ``release_rate``, ``cycle`` and ``settle_steps``, count
  base steps. ``physics.substeps = N`` cuts each base step into N solver steps at the same
  physics: ``v_max``, ``c`` and the static threshold (px per step) are divided by N, ``G``
  by N**2 (the same ``h``: the same mm/s and mm/s^2), a step stands for
  ``step_seconds / N``, ``release_rate / N`` grains are released a solver step (a running
  count, so fractions add up), and a cycle and the settling last N times as many solver
  steps (the same seconds). At N = 1 every number is the one it was without the key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from sandpic.scene import Scene

__all__ = ["Stepping", "fall_time", "stepping"]


@dataclass(frozen=True)
class Stepping:
    """How a scene maps onto solver steps (see the module docstring)."""

    gravity: float  # G, px per step^2
    v_max: float  # largest speed the scheme allows, px per step
    terminal: float  # c, largest velocity component, px per step
    static_speed: float  # static-layer speed threshold, px per step
    substeps: int = 1  # solver steps a base step
    cycle: int = 40  # solver steps a cycle of Algorithm 2
    settle_steps: int = 4000  # most solver steps of settling after the last landing

    def released_by(self, t: int, release_rate: int) -> int:
        """Grains released in solver steps ``0 .. t`` at ``release_rate`` a base step."""
        return (t + 1) * release_rate // self.substeps


def stepping(scene: Scene) -> Stepping:
    """The stepping of ``scene`` (gravity per step, speed limit, real time per step).

    Examples
    --------
    >>> from sandpic.scene import Scene
    >>> s = stepping(Scene())
    >>> round(s.v_max, 3), round(s.terminal, 4), f"{s.gravity:.2e}", round(s.static_speed, 6)
    (0.225, 0.1591, '1.27e-03', 0.0024)
    >>> f"{s.gravity / (9.81e3 / 0.2 * 0.016**2):.2e}"  # over the paper's g, one step = 16 ms
    '1.01e-04'
    >>> from dataclasses import replace
    >>> half = stepping(replace(Scene(), physics=replace(Scene().physics, substeps=2)))
    >>> half.terminal / s.terminal, half.gravity / s.gravity, half.cycle, half.settle_steps
    (0.5, 0.25, 80, 8000)
    """
    p, w = scene.physics, scene.window
    n = p.substep_count
    d_min = min(scene.diameter_px())
    v_max = p.step_fraction * d_min / n
    terminal = v_max / math.sqrt(2.0)
    gravity = terminal**2 / (2.0 * p.terminal_fall_mm / w.mm_per_px)
    static = p.static_speed * 1000.0 / w.mm_per_px * (p.step_seconds / n)
    return Stepping(gravity, v_max, terminal, static, n, p.cycle * n, p.settle_steps * n)


def fall_time(
    depth: NDArray[np.float64],
    *,
    gravity: float | NDArray[np.float64],
    terminal: float | NDArray[np.float64],
) -> NDArray[np.float64]:
    """Steps a grain needs to fall ``depth`` px from rest under the engines' step: it holds
    the velocity within ``c - G``, moves by it, then adds ``G``, so it moves ``min(k G, c - G)``
    in step ``k + 1`` (``G`` and ``c`` one for all, or one per grain).

    Examples
    --------
    >>> import numpy as np
    >>> fall_time(np.array([0.75, 5.5]), gravity=0.25, terminal=1.0)  # 0, .25, .5, .75, .75
    array([3.        , 9.33333333])
    """
    knee = np.floor(np.divide(terminal, gravity)) - 1.0  # the last k with k G <= c - G
    knee_depth = gravity * knee * (knee + 1) / 2.0  # fallen after moving 0, G, .., knee G
    accelerating = (np.sqrt(1.0 + 8.0 * depth / gravity) + 1.0) / 2.0
    cruising = knee + 1.0 + (depth - knee_depth) / (terminal - gravity)
    return np.where(depth <= knee_depth, accelerating, cruising)
