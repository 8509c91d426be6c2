"""Surface-flow deposit model: grains of two sizes roll over the pile and stop by angle.

A height-field model like :mod:`sandpic.physics.heightfield`, with no contact physics:
the static pile is a height per pixel column, ``h[j]`` px above the floor. Over it rolls
a layer of moving grains, one species at a time for each grain: the large (classes S1,
S2) and the small (S3, S4). It is the discrete form of the surface-flow models of
granular piles: BCRE (Bouchaud, Cates, Ravi Prakash and Edwards, J. Phys. I France 4,
1383, 1994; a rolling layer over a static bed, exchanging grains by the local angle
against the angle of repose), extended to two species by Boutreux and de Gennes (J.
Phys. I France 6, 1295, 1996), in the form of Makse, Cizeau and Stanley's model of
stratification (Phys. Rev. Lett. 78, 3298, 1997): a rolling grain of species ``a``
stops on a surface of species ``b`` only where the local angle is below its angle of
repose there, ``theta[a, b]``.

The rules, grain by grain in the release order (the rolling layer is dilute: one grain
rolls at a time, and it settles before the next lands):

- Source: the outlet's stream. A grain leaves its cell with Eq. 2's horizontal speed
  towards the outlet, as in the body models (:func:`~sandpic.physics.release.
  launch_velocity`: grains above the 15 mm outlet fall straight, the others are thrown
  into it, no faster than the terminal speed), and flies on below the outlet under the
  same stepping until it meets the pile (or a side wall): the landing column. It starts
  to roll in the direction it flew.
- Rolling: at column ``j`` the grain looks at its lower neighbour (the steeper drop
  ``h[j] - h[j +- 1]``; on a tie it keeps its direction). Where that drop is above
  ``tan(theta[a, b])`` (``b``: the species on top of column ``j``) it rolls on.
- Capture (the rolling-to-static exchange): below its angle it is captured with
  probability ``min(1, capture[a] * deficit)`` per column, ``deficit = 1 - drop /
  tan(theta[a, b])``: so a grain on a slope just under its angle runs on, and the large
  grains, with a lower capture rate and a lower angle on small grains, run further down
  the slope than the small ones (size segregation). A grain with no lower neighbour (a
  pit, or a wall ahead on the flat) stops.
- Static: the captured grain adds its area ``pi * d**2 / 4 / packing`` to ``h[j]``; its
  centre goes to the middle of its share, at a random ``x`` in the column. Every grain
  ends in :attr:`Layer.FIXED`.

The angles come from friction: ``tan(theta0) = A * mu / (mu + mu0)`` saturates at high
friction (round grains roll; they do not pile steeper than about ``atan(A)`` however
rough), unless ``physics.repose_deg`` sets ``theta0``. The species' angles are ``theta0``
shifted by :class:`Constants`: small on small ``theta0 + size/2``, large on large
``theta0 - size/2 + rough``, small on large ``theta0 + size/2 + rough``, large on small
``theta0 - size/2`` (a large grain rolls easily over small ones; a small one is trapped
by large ones: Makse et al.'s condition for stratification is ``rough > 0``).

Limits: no erosion of the static bed by the flow (the pile never exceeds its angles, so
BCRE's erosion term has nothing to act on), no inertia beyond the capture rate, no
bouncing, no time (the frames replay the release order, as ``heightfield``'s do), one
grain rolling at a time (no collisions inside the flowing layer, so no kinetic sieving
of small grains through it: segregation comes from the angles and capture rates alone).

The constants were fitted to pymunk ``full`` by ``benchmarks/calibrate_surface_flow.py``
(``benchmarks/results/surface_flow_fit.json``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numba
import numpy as np
from numpy.typing import NDArray

from sandpic.grains import (
    Cells,
    Deposit,
    GrainField,
    Layer,
    Progress,
    Recorder,
    Schedule,
)
from sandpic.physics.heightfield import MAX_REPOSE_DEG, grain_area, replay
from sandpic.physics.release import fall_time, launch_velocity
from sandpic.physics.units import stepping

if TYPE_CHECKING:
    from sandpic.scene import Physics, Scene

__all__ = ["CONSTANTS", "Constants", "angles", "simulate"]

#: Species of a grain class: 0 large (S1, S2), 1 small (S3, S4).
SPECIES = np.array([0, 0, 1, 1], dtype=np.int64)


@dataclass(frozen=True)
class Constants:
    """The model's constants (module docstring).

    ``saturation`` (A) and ``friction_scale`` (mu0): ``tan(theta0) = A * mu / (mu +
    mu0)``. ``size_deg``: how much steeper the small grains stop than the large.
    ``rough_deg``: how much steeper any grain stops on large grains than on small.
    ``capture``: capture rate per column of the large and the small grains.
    """

    saturation: float = 0.5
    friction_scale: float = 0.06
    size_deg: float = 2.0
    rough_deg: float = 1.0
    capture: tuple[float, float] = (0.3, 1.0)


#: The fitted constants (``benchmarks/results/surface_flow_fit.json``).
CONSTANTS = Constants()


def angles(physics: Physics, constants: Constants = CONSTANTS) -> NDArray[np.float64]:
    """``theta[a, b]`` (degrees) of a grain of species ``a`` rolling on species ``b``.

    Examples
    --------
    >>> from sandpic.scene import Physics
    >>> c = Constants(saturation=1.0, friction_scale=0.0, size_deg=2.0, rough_deg=1.0)
    >>> angles(Physics(friction=1.0), c).round(2).tolist()
    [[44.0, 43.0], [47.0, 46.0]]
    """
    if physics.repose_deg is not None:
        theta0 = physics.repose_deg
    else:
        mu = physics.friction
        if mu < 0:
            raise ValueError(f"friction must be >= 0, got {mu}")
        slope = constants.saturation * mu / (mu + constants.friction_scale) if mu > 0 else 0.0
        theta0 = math.degrees(math.atan(slope))
    if not 0.0 <= theta0 < 90.0:
        raise ValueError(f"repose angle must be in [0, 90) degrees, got {theta0}")
    half, rough = constants.size_deg / 2, constants.rough_deg
    table = np.array(
        [[theta0 - half + rough, theta0 - half], [theta0 + half + rough, theta0 + half]]
    )
    return np.clip(table, 0.0, MAX_REPOSE_DEG)


def simulate(
    scene: Scene,
    grains: GrainField,
    cells: Cells,
    schedule: Schedule,
    *,
    rng: np.random.Generator,
    progress: Progress | None = None,
    record: Recorder | None = None,
    constants: Constants = CONSTANTS,
) -> Deposit:
    """Pile the grains with the surface-flow model (see the module docstring).

    Parameters
    ----------
    scene : Scene
        Window, grain diameters, ``physics.packing``, ``physics.friction`` (or
        ``physics.repose_deg``).
    grains : GrainField
        ``n`` grains; their classes and initial ``x``.
    cells : Cells
        Outlets and the cell of every grain.
    schedule : Schedule
        Release order.
    rng : numpy.random.Generator
        The key of the capture draws, the order of ties and the positions in a column.
    progress : callable, optional
        ``progress("simulate", n, n)`` once, at the end.
    record : callable, optional
        Gets the frames of ``rendering.frame_cycles`` (replayed, as ``heightfield``'s).
    constants : Constants
        The model's constants (default: the fitted :data:`CONSTANTS`).

    Returns
    -------
    Deposit
        Every grain :attr:`Layer.FIXED`; ``steps`` = columns rolled, ``body_steps`` = grains.

    Raises
    ------
    ValueError
        Inconsistent inputs, or a pile that overflows the window.
    """
    start = time.perf_counter()
    n = len(grains)
    width, height = scene.window.width, scene.window.height
    if cells.grain_cell.shape != (n,) or schedule.grain_order.shape != (n,):
        raise ValueError(
            f"grains ({n}), cells.grain_cell {cells.grain_cell.shape} and "
            f"schedule.grain_order {schedule.grain_order.shape} must have the same length"
        )
    tangent = np.tan(np.radians(angles(scene.physics, constants)))
    capture = np.asarray(constants.capture, dtype=np.float64)
    area = grain_area(scene, grains.cls)
    key = int(rng.integers(0, 2**63 - 1))
    jitter = rng.random(n)

    order = schedule.grain_order
    steps = stepping(scene)
    vx = launch_velocity(scene, grains, cells, steps)[order]
    depth = np.maximum(cells.outlet_y[cells.grain_cell] - grains.y, 0.5)[order]
    t_out = fall_time(depth, gravity=steps.gravity, terminal=steps.terminal)
    x_out = np.clip(grains.x[order] + vx * t_out, 0.0, np.nextafter(width, 0.0))
    z_out = height - cells.outlet_y[cells.grain_cell[order]]

    h = np.zeros(width, dtype=np.float64)
    column = np.empty(n, dtype=np.int64)
    level = np.empty(n, dtype=np.float64)
    rolled = _roll(
        h,
        np.stack([x_out, z_out, vx, t_out]),
        np.array([steps.gravity, steps.terminal]),
        SPECIES[grains.cls[order]],
        area[order],
        tangent,
        capture,
        key,
        column,
        level,
    )
    top = float(h.max()) if width else 0.0
    if top > height:
        raise ValueError(
            f"pile overflows the window: the pile would reach {top:.1f} px above the "
            f"floor, but the window is {height} px high; use a taller window, fewer "
            "grains or a lower friction (repose angle)"
        )
    x = np.empty(n, dtype=np.float64)
    y = np.empty(n, dtype=np.float64)
    x[order] = column + jitter[order]
    y[order] = np.clip(height - level, 0.0, np.nextafter(height, 0.0))
    if progress is not None:
        progress("simulate", n, n)
    if record is not None:
        replay(scene, grains, x, y, order, record)
    return Deposit(
        x=x,
        y=y,
        layer=np.full(n, Layer.FIXED, dtype=np.uint8),
        release_index=schedule.release_index(),
        surface=h,
        steps=int(rolled),
        body_steps=n,
        wall_time=time.perf_counter() - start,
        model="surface_flow",
    )


@numba.njit(cache=True, nogil=True)
def _uniform(key: int, grain: int, step: int) -> float:  # pragma: no cover - compiled
    """A uniform draw in [0, 1) from ``key`` for a grain's step (splitmix64's mixer)."""
    z = np.uint64(key) ^ (np.uint64(grain) * np.uint64(0x9E3779B97F4A7C15))
    z = z ^ (np.uint64(step) * np.uint64(0xD1B54A32D192ED03))
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    return float(z >> np.uint64(11)) / 9007199254740992.0


@numba.njit(cache=True, nogil=True)
def _fallen(time: float, gravity: float, terminal: float) -> float:  # pragma: no cover
    """Depth fallen from rest in ``time`` steps, ``v_n = min(G n, c)`` (inverse of
    :func:`~sandpic.physics.release.fall_time`)."""
    knee = math.floor(terminal / gravity)
    if time <= knee:
        return gravity * time * (time + 1.0) / 2.0
    return gravity * knee * (knee + 1.0) / 2.0 + terminal * (time - knee)


@numba.njit(cache=True, nogil=True)
def _land(
    h: NDArray[np.float64], flight: NDArray[np.float64], i: int, fall: NDArray[np.float64]
) -> tuple[int, int]:  # pragma: no cover - compiled
    """Column where grain ``i``'s flight below the outlet meets the pile, and its
    direction (the sign of its horizontal speed)."""
    width = h.shape[0]
    x, z, vx, t_out = flight[0, i], flight[1, i], flight[2, i], flight[3, i]
    j = int(x)
    if vx == 0.0:
        return j, 0
    ahead = 1 if vx > 0 else -1
    start = _fallen(t_out, fall[0], fall[1])
    while True:
        centre = j + 0.5
        time = t_out + max(0.0, (centre - x) / vx)
        if z - (_fallen(time, fall[0], fall[1]) - start) <= h[j]:
            return j, ahead
        if not 0 <= j + ahead < width:
            return j, 0
        j += ahead


@numba.njit(cache=True, nogil=True)
def _roll(
    h: NDArray[np.float64],
    flight: NDArray[np.float64],
    fall: NDArray[np.float64],
    species: NDArray[np.int64],
    area: NDArray[np.float64],
    tangent: NDArray[np.float64],
    capture: NDArray[np.float64],
    key: int,
    column: NDArray[np.int64],
    level: NDArray[np.float64],
) -> int:  # pragma: no cover - compiled
    """Fly every grain (in release order) from the outlet to the pile, roll it until it is
    captured; write its column and the height of its centre; update ``h``. Returns the
    columns rolled."""
    width = h.shape[0]
    top = np.full(width, -1, dtype=np.int64)  # species on top of each column (-1: floor)
    rolled = 0
    for i in range(species.shape[0]):
        a = species[i]
        j, direction = _land(h, flight, i, fall)
        step = 0
        while True:
            left = h[j] - h[j - 1] if j > 0 else -np.inf
            right = h[j] - h[j + 1] if j < width - 1 else -np.inf
            if left > right or (left == right and direction < 0):
                drop, ahead = left, -1
            elif right > left or direction > 0:
                drop, ahead = right, 1
            else:
                ahead = -1 if _uniform(key, i, step) < 0.5 else 1
                drop = left
            if drop < 0.0 or drop == -np.inf:
                break  # a pit: no lower neighbour
            b = top[j] if top[j] >= 0 else a
            limit = tangent[a, b]
            if drop <= limit:
                deficit = 1.0 - drop / limit if limit > 0 else 1.0
                if _uniform(key, i, step + 1_000_003) < capture[a] * deficit:
                    break
            j += ahead
            direction = ahead
            step += 1
        rolled += step
        column[i] = j
        level[i] = h[j] + 0.5 * area[i]
        h[j] += area[i]
        top[j] = a
    return rolled
