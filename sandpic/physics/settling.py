"""How fast each grain class sinks: ``physics.settling`` = ``"uniform"`` or ``"water"``.

Under ``"uniform"`` (the default, left out of the scene tree) every class shares one
terminal speed ``c`` and gravity ``G`` a step (:mod:`sandpic.physics.units`).

Under ``"water"`` each class sinks at its own speed through the frame's fluid, by the law
of Ferguson and Church (2004) for natural grains (sieve diameters, ``C1 = 18``,
``C2 = 1``)::

    w = R g D**2 / (C1 nu + sqrt(0.75 C2 R g D**3)),   R = (rho_s - rho_f) / rho_f

with ``D`` the class's ``grains.diameter_mm``, ``rho_s`` its ``grains.density``, ``rho_f``
the fluid's density ``physics.fluid_density`` (g/cm^3) and ``nu`` its kinematic viscosity,
``physics.fluid_viscosity`` (dynamic, mPa s) over ``rho_f``; water at 20 C by default
(0.998 g/cm^3, 1.002 mPa s). The speeds are scaled so that the fastest class keeps
today's step limit: class ``k`` sinks at ``c_k = c w_k / max(w)`` px a step. Buoyancy
weighs each class by ``b_k = 1 - rho_f / rho_s``: its gravity a step is
``G_k = G b_k / b_fast`` (``fast`` the fastest class, which keeps today's ``G``), so a grain
in the pile weighs its submerged weight against its full mass. With the default classes
S3 and S4 (0.1 mm, 2.7 g/cm^3) sink at 0.26 of the speed of S1 and S2 (0.2 mm,
3.2 g/cm^3), and take about 3.8 times the steps to fall as far.

The body models hold each grain within its class's ``c_k`` and pull it with ``G_k`` (the
engines, flights and release); ``heightfield`` and ``surface_flow``, which have no time, take
each class's fall as a delay of its arrival: each outlet's stream is poured in the order
the grains would reach the floor (:func:`arrival_order`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from sandpic.physics.units import fall_time
from sandpic.registry import SETTLING

if TYPE_CHECKING:
    from sandpic.grains import Cells, GrainField, Schedule
    from sandpic.physics.units import Stepping
    from sandpic.scene import Scene

__all__ = [
    "SETTLING",
    "WATER_DENSITY",
    "WATER_VISCOSITY",
    "Sinking",
    "arrival_order",
    "settling_speed",
    "sinking",
]

#: Water at 20 C: density, g/cm^3, and dynamic viscosity, mPa s.
WATER_DENSITY = 0.998
WATER_VISCOSITY = 1.002
#: Ferguson and Church's constants for natural grains measured by sieving.
C1, C2 = 18.0, 1.0


def settling_speed(
    diameter_mm: float, density: float, fluid_density: float, fluid_viscosity: float, g: float
) -> float:
    """Terminal sinking speed of a grain in still fluid, m/s (Ferguson and Church 2004).

    Examples
    --------
    >>> round(settling_speed(0.2, 3.2, 0.998, 1.002, 9.81), 4)  # S1 in water
    0.0294
    >>> round(settling_speed(0.1, 2.7, 0.998, 1.002, 9.81), 5)  # S3
    0.00774
    """
    d = diameter_mm * 1e-3
    r = (density - fluid_density) / fluid_density
    nu = fluid_viscosity * 1e-3 / (fluid_density * 1e3)
    return r * g * d**2 / (C1 * nu + math.sqrt(0.75 * C2 * r * g * d**3))


@dataclass(frozen=True)
class Sinking:
    """Each class's sinking under water: terminal speed ``terminal`` (px a step), gravity
    ``gravity`` (px a step^2) and the law's speed ``speed`` (m/s), S1..S4."""

    terminal: NDArray[np.float64]
    gravity: NDArray[np.float64]
    speed: NDArray[np.float64]


def sinking(scene: Scene, steps: Stepping) -> Sinking | None:
    """The classes' sinking under ``"water"``; None under ``"uniform"`` (every class
    ``steps.terminal`` and ``steps.gravity``)."""
    p = scene.physics
    if p.settling != "water":
        return None
    rho_f = WATER_DENSITY if p.fluid_density is None else p.fluid_density
    mu = WATER_VISCOSITY if p.fluid_viscosity is None else p.fluid_viscosity
    diameter, density = scene.grains.diameter_mm, scene.grains.density
    if rho_f >= min(density):
        raise ValueError(
            f"physics.fluid_density: {rho_f:g} g/cm3 is not below every grains.density "
            f"({min(density):g}): the grains would float"
        )
    speed = np.array(
        [settling_speed(d, s, rho_f, mu, p.gravity) for d, s in zip(diameter, density, strict=True)]
    )
    buoyant = 1.0 - rho_f / np.asarray(density, np.float64)
    fast = int(np.argmax(speed))
    return Sinking(
        terminal=steps.terminal * speed / speed[fast],
        gravity=steps.gravity * buoyant / buoyant[fast],
        speed=speed,
    )


def arrival_order(
    scene: Scene, steps: Stepping, grains: GrainField, cells: Cells, schedule: Schedule
) -> NDArray[np.int64]:
    """The release order with each outlet's stream (a run of consecutive grains of one
    cell) sorted by when its grains would reach the window's floor: released
    ``physics.release_rate`` a step, then falling from rest at their class's gravity to
    its terminal speed. Under ``"uniform"`` the release order itself."""
    order = schedule.grain_order
    sink = sinking(scene, steps)
    if sink is None:
        return order
    cls = grains.cls[order]
    depth = np.maximum(scene.window.height - grains.y[order], 0.5)
    arrival = np.arange(order.shape[0]) / scene.physics.release_rate + fall_time(
        depth, gravity=sink.gravity[cls], terminal=sink.terminal[cls]
    )
    cell = cells.grain_cell[order]
    stream = np.cumsum(np.diff(cell, prepend=cell[:1] - 1) != 0)
    return order[np.lexsort((arrival, stream))]
