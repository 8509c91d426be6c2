"""Surface-flow deposit model: grains of two sizes roll over the pile and stop by angle.

A height-field model like :mod:`sandpic.physics.heightfield`, with no contact physics.
The static pile is a height per pixel column, ``f[j]`` px above the floor; the flow over
it sees the pile on a coarser lattice, cells of ``cell_px`` columns (3: three large
grain diameters), each at the mean height ``h[k]`` of its columns. Over it rolls a layer
of moving grains of two species: the large (classes S1, S2) and the small (S3, S4). It
is the discrete form of the surface-flow models of granular piles: BCRE (Bouchaud,
Cates, Ravi Prakash and Edwards, J. Phys. I France 4, 1383, 1994: a rolling layer over a
static bed, exchanging grains by the local angle against the angle of repose), extended
to two species by Boutreux and de Gennes (J. Phys. I France 6, 1295, 1996), in the form
of Makse, Cizeau and Stanley's model of stratification (Phys. Rev. Lett. 78, 3298,
1997): a rolling grain of species ``a`` stops on a surface of species ``b`` only where
the local angle is below its angle of repose there, ``theta[a, b]``.

The rules, grain by grain in the release order (the rolling layer is dilute: one grain
rolls at a time, and it comes to rest before the next lands):

- Source: the outlet's stream. A grain leaves its cell with Eq. 2's horizontal speed
  towards the outlet, as in the body models (:func:`~sandpic.physics.release.
  launch_velocity`: grains above the 15 mm outlet fall straight, the others are thrown
  into it, no faster than the terminal speed), and flies on below the outlet under the
  same stepping until it meets the pile (or a side wall): the landing cell. It starts
  to roll in the direction it flew.
- Rolling: at cell ``k`` the grain looks at its lower neighbour (the steeper drop per px
  of run, ``(h[k] - h[k +- 1]) / cell_px``; on a tie it keeps its direction). Where that
  drop is above ``tan(theta[a, b])`` (``b``: the species last settled in cell ``k``) it
  rolls on.
- Capture (the rolling-to-static exchange): below its angle it is captured with
  probability ``min(1, capture[a] * deficit)`` per cell, ``deficit = 1 - drop /
  tan(theta[a, b])``: a grain on a slope just under its angle runs on, and the species
  with the lower capture rate and angle runs further down the slope (size segregation).
  A grain with no lower neighbour (a pit, or a wall ahead on the level) stops.
- Settling: the captured grain takes a random column of its cell and, with probability
  ``settle[a]``, moves to the lowest of that column and its two neighbours (random
  deposition with surface relaxation, Family, J. Phys. A 19, L441, 1986), where that is
  more than ``tolerance[a]`` px lower (a grain rests on a step lower than that, as in
  restricted solid-on-solid growth, Kim and Kosterlitz, Phys. Rev. Lett. 62, 2289, 1989):
  the grains that do not settle leave the surface as rough as a loose layer's. It adds its area
  ``pi * d**2 / 4 / packing`` to ``f[j]`` (and that over the cell's width to its
  ``h``); its centre goes to the middle of its share, at a random ``x`` in the column.
  Every grain ends in :attr:`Layer.FIXED`.
- Surface: the top of the highest grain of each column, as the body models measure it.

The angles come from friction: ``tan(theta0) = A * mu / (mu + mu0)`` saturates at high
friction (round grains roll: they do not pile steeper than about ``atan(A)`` however
rough), unless ``physics.repose_deg`` sets ``theta0``. The species' angles are ``theta0``
shifted by :class:`Constants`: small on small ``theta0 + size/2``, large on large
``theta0 - size/2 + rough``, small on large ``theta0 + size/2 + rough``, large on small
``theta0 - size/2`` (``rough > 0``: every grain is held more by large grains than by
small ones, Makse et al.'s condition for stratification).

Limits: no erosion of the static bed by the flow (the pile never exceeds its angles, so
BCRE's erosion term has nothing to act on), no inertia beyond the capture rate, no
bouncing, no time (the frames replay the release order, as ``heightfield``'s do), one
grain rolling at a time (no collisions inside the flowing layer, so no kinetic sieving
of small grains through it: segregation comes from the angles and capture rates alone).
``docs/models.md`` has what it gets right and wrong against ``full``.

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
from sandpic.physics.heightfield import (
    MAX_REPOSE_DEG,
    check_fits,
    check_lengths,
    grain_area,
    replay,
)
from sandpic.physics.layers import raise_to
from sandpic.physics.release import class_fall, launch_velocity
from sandpic.physics.settling import arrival_order
from sandpic.physics.units import fall_time, stepping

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
    ``capture``: capture rate per cell of the large and the small grains. ``settle``: the
    chance that a captured grain of each species moves to the lowest neighbouring column,
    where that is more than ``tolerance`` (px, per species) lower than its own.
    ``cell_px``: the width of the flow's cells.
    """

    saturation: float = 0.5
    friction_scale: float = 0.06
    size_deg: float = 2.0
    rough_deg: float = 1.0
    capture: tuple[float, float] = (0.3, 1.0)
    settle: tuple[float, float] = (1.0, 1.0)
    tolerance: tuple[float, float] = (0.0, 0.0)
    cell_px: int = 3


#: The fitted constants: ``benchmarks/results/surface_flow_fit.json``, from
#: ``benchmarks/calibrate_surface_flow.py`` (pymunk ``full``'s study runs at seeds 1 and 2 of
#: the mountains and pattern kinds, and its Fig. 9 flank angles at seed 1).
CONSTANTS = Constants(
    saturation=0.6272,
    friction_scale=0.1995,
    size_deg=7.862,
    rough_deg=0.2436,
    capture=(1.9217, 4.1675),
    settle=(0.8914, 0.3658),
    cell_px=3,
)


def angles(physics: Physics, constants: Constants = CONSTANTS) -> NDArray[np.float64]:
    """``theta[a, b]`` (degrees) of a grain of species ``a`` rolling on species ``b``.

    Examples
    --------
    >>> from sandpic.scene import Physics
    >>> c = Constants(saturation=1.0, friction_scale=0.0, size_deg=2.0, rough_deg=1.0)
    >>> angles(Physics(friction=1.0), c).round(2).tolist()
    [[45.0, 44.0], [47.0, 46.0]]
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
    check_lengths(grains, cells, schedule)
    tangent = np.tan(np.radians(angles(scene.physics, constants)))
    capture = np.asarray(constants.capture, dtype=np.float64)
    area = grain_area(scene, grains.cls)
    key = int(rng.integers(0, 2**63 - 1))
    jitter = rng.random(n)

    steps = stepping(scene)
    order = arrival_order(scene, steps, grains, cells, schedule)
    vx = launch_velocity(scene, grains, cells, steps)[order]
    depth = np.maximum(cells.outlet_y[cells.grain_cell] - grains.y, 0.5)[order]
    c, g = class_fall(scene, steps, grains.cls[order])
    t_out = fall_time(depth, gravity=g, terminal=c)
    x_out = np.clip(grains.x[order] + vx * t_out, 0.0, np.nextafter(width, 0.0))
    z_out = height - cells.outlet_y[cells.grain_cell[order]]

    fine = np.zeros(width, dtype=np.float64)
    column = np.empty(n, dtype=np.int64)
    level = np.empty(n, dtype=np.float64)
    rolled = _roll(
        fine,
        constants.cell_px,
        np.stack([x_out, z_out, vx, t_out]),
        np.array([steps.gravity, steps.terminal]),
        SPECIES[grains.cls[order]],
        area[order],
        tangent,
        capture,
        np.asarray(constants.settle, dtype=np.float64),
        np.asarray(constants.tolerance, dtype=np.float64),
        key,
        column,
        level,
    )
    check_fits(float(fine.max()) if width else 0.0, height)
    x = np.empty(n, dtype=np.float64)
    y = np.empty(n, dtype=np.float64)
    x[order] = column + jitter[order]
    y[order] = np.clip(height - level, 0.0, np.nextafter(height, 0.0))
    # The surface as the body models measure it: the top of the highest grain per column.
    radius = 0.5 * np.asarray(scene.diameter_px())[grains.cls]
    surface = np.zeros(width, dtype=np.float64)
    raise_to(surface, x, height - y + radius)
    if progress is not None:
        progress("simulate", n, n)
    if record is not None:
        replay(scene, grains, x, y, order, record)
    return Deposit(
        x=x,
        y=y,
        layer=np.full(n, Layer.FIXED, dtype=np.uint8),
        release_index=schedule.release_index(),
        surface=surface,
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
    """Depth fallen from rest in ``time`` steps, moving ``min(k G, c - G)`` in step ``k + 1``
    (the inverse of :func:`~sandpic.physics.units.fall_time`)."""
    knee = math.floor(terminal / gravity) - 1.0
    if time <= knee + 1.0:
        return gravity * time * (time - 1.0) / 2.0
    return gravity * knee * (knee + 1.0) / 2.0 + (terminal - gravity) * (time - knee - 1.0)


@numba.njit(cache=True, nogil=True)
def _land(
    h: NDArray[np.float64],
    cell: float,
    flight: NDArray[np.float64],
    i: int,
    fall: NDArray[np.float64],
) -> tuple[int, int]:  # pragma: no cover - compiled
    """Cell where grain ``i``'s flight below the outlet meets the pile (``h`` per cell of
    ``cell`` px), and its direction (the sign of its horizontal speed)."""
    cells = h.shape[0]
    x, z, vx, t_out = flight[0, i], flight[1, i], flight[2, i], flight[3, i]
    k = min(int(x / cell), cells - 1)
    if vx == 0.0:
        return k, 0
    ahead = 1 if vx > 0 else -1
    start = _fallen(t_out, fall[0], fall[1])
    while True:
        centre = (k + 0.5) * cell
        time = t_out + max(0.0, (centre - x) / vx)
        if z - (_fallen(time, fall[0], fall[1]) - start) <= h[k]:
            return k, ahead
        if not 0 <= k + ahead < cells:
            return k, 0
        k += ahead


@numba.njit(cache=True, nogil=True)
def _roll(
    fine: NDArray[np.float64],
    cell: int,
    flight: NDArray[np.float64],
    fall: NDArray[np.float64],
    species: NDArray[np.int64],
    area: NDArray[np.float64],
    tangent: NDArray[np.float64],
    capture: NDArray[np.float64],
    settle: NDArray[np.float64],
    tolerance: NDArray[np.float64],
    key: int,
    column: NDArray[np.int64],
    level: NDArray[np.float64],
) -> int:  # pragma: no cover - compiled
    """Fly every grain (in release order) from the outlet to the pile, roll it from cell
    to cell until it is captured, settle it into the lowest pixel column around a random
    one of its cell; write its column and the height of its centre; raise ``fine`` (the
    height of each pixel column) by its area. Returns the cells rolled."""
    width = fine.shape[0]
    cells = (width + cell - 1) // cell
    size = np.empty(cells)
    h = np.zeros(cells)  # mean height of each cell's columns
    for k in range(cells):
        size[k] = min(cell, width - k * cell)
        h[k] = fine[k * cell : k * cell + int(size[k])].mean()
    top = np.full(cells, -1, dtype=np.int64)  # species last settled in each cell (-1: none)
    rolled = 0
    for i in range(species.shape[0]):
        a = species[i]
        k, direction = _land(h, float(cell), flight, i, fall)
        step = 0
        while True:
            # Drops per px of run to each neighbour (the last cell may be narrower).
            left = (h[k] - h[k - 1]) / (0.5 * (size[k] + size[k - 1])) if k > 0 else -np.inf
            right = (
                (h[k] - h[k + 1]) / (0.5 * (size[k] + size[k + 1])) if k < cells - 1 else -np.inf
            )
            if left > right or (left == right and direction < 0):
                drop, ahead = left, -1
            elif right > left or direction > 0:
                drop, ahead = right, 1
            else:
                ahead = -1 if _uniform(key, i, step) < 0.5 else 1
                drop = left
            if drop < 0.0 or drop == -np.inf:
                break  # a pit: no lower neighbour
            b = top[k] if top[k] >= 0 else a
            limit = tangent[a, b]
            if drop <= limit:
                deficit = 1.0 - drop / limit if limit > 0 else 1.0
                if _uniform(key, i, step + 1_000_003) < capture[a] * deficit:
                    break
            k += ahead
            direction = ahead
            step += 1
        rolled += step
        # Settle: a random column of the cell, then the lowest of it and its neighbours.
        j = k * cell + min(int(_uniform(key, i, 2_000_003) * size[k]), int(size[k]) - 1)
        if _uniform(key, i, 3_000_017) < settle[a]:
            lowest = j
            if j > 0 and fine[j - 1] < fine[j] - tolerance[a]:
                lowest = j - 1
            if j < width - 1 and fine[j + 1] < min(fine[lowest], fine[j] - tolerance[a]):
                lowest = j + 1
            j = lowest
        column[i] = j
        level[i] = fine[j] + 0.5 * area[i]
        fine[j] += area[i]
        c = j // cell
        h[c] += area[i] / size[c]
        top[c] = a
    return rolled
