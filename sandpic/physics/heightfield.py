"""Height-field deposit model: grains pile at the angle of repose, batch by batch.

The fast model, with no contact physics. The pile is a height per pixel column,
``h[j]`` in pixels above the floor, starting at 0. Grains are released in the
schedule's order, cell after cell, and within a cell in batches of ``B``
consecutive grains. A batch of total area ``V`` (each grain covers
``pi * d**2 / 4 / packing`` px^2) poured at its cell's outlet column ``c`` slides
until the local slope is below the angle of repose: the new surface is the cone

    ``h_new[j] = max(h[j], P - s * |j - c|)``,    ``s = tan(repose)``,

with apex ``P`` solved exactly so that ``sum(h_new - h) = V``. The side walls of
the window bound it. Every surface this model builds has ``|h[j+1] - h[j]| <= s``,
so the cone's support is automatically the connected run of columns around ``c``
where it rises above the pile: sand never jumps over a higher ridge, and a pour
on a slope at the angle of repose spreads down it as a thin layer (an avalanche).

The batch's grains fill the new layer between ``h`` and ``h_new``: ordered by
their initial ``x`` mirrored about the outlet (Eq. 2 throws a grain across the
outlet's axis, so grains from the cell's left land on the right; ties at random)
they take consecutive shares of its area,
column by column, each at the height of the middle of its share, at a random
``x`` inside its column. Consecutive batches of a cell form thin layers parallel
to the slopes; cells whose grains change colour with the release order (Sec. 6)
show them as strata. Every grain ends in :attr:`Layer.FIXED`.

The repose angle is ``scene.physics.repose_deg``, or ``atan(friction)`` when
unset (Coulomb), capped at :data:`MAX_REPOSE_DEG`: friction 0 gives a flat
layer, very high friction a steep narrow pile.

Advice: the batch size sets how finely strata are resolved and the run time.
``batch_fraction`` of a cell's grains (1 % by default) keeps layers below one
pixel thick on piles of a few hundred grains and more.
"""

from __future__ import annotations

import itertools
import math
import time
from typing import TYPE_CHECKING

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
    ShapeKind,
)
from sandpic.physics.settling import arrival_order
from sandpic.physics.units import stepping

if TYPE_CHECKING:
    from sandpic.scene import Physics, Scene

__all__ = [
    "MAX_REPOSE_DEG",
    "check_fits",
    "check_lengths",
    "grain_area",
    "pour",
    "replay",
    "repose_slope",
    "simulate",
]

#: Highest repose angle the model accepts (degrees): ``tan`` is infinite at 90.
MAX_REPOSE_DEG = 80.0

#: Number of ``progress`` reports over a whole simulation (about every 2 % of grains).
_REPORTS = 50

#: Columns added on each side of the previous run when guessing the next one.
_MARGIN = 4


def repose_slope(physics: Physics) -> float:
    """Slope limit ``s = tan(repose)`` of the pile surface.

    Parameters
    ----------
    physics : Physics
        ``repose_deg`` if set, else ``atan(friction)``; capped at
        :data:`MAX_REPOSE_DEG`.

    Returns
    -------
    float
        Largest height difference between neighbouring columns, in pixels.

    Examples
    --------
    >>> from sandpic.scene import Physics
    >>> round(repose_slope(Physics(friction=0.4)), 6)
    0.4
    >>> repose_slope(Physics(repose_deg=45.0)) == math.tan(math.radians(45.0))
    True
    """
    if physics.repose_deg is not None:
        degrees = physics.repose_deg
    else:
        if physics.friction < 0:
            raise ValueError(f"friction must be >= 0, got {physics.friction}")
        degrees = math.degrees(math.atan(physics.friction))
    if not 0.0 <= degrees < 90.0:
        raise ValueError(f"repose angle must be in [0, 90) degrees, got {degrees}")
    return math.tan(math.radians(min(degrees, MAX_REPOSE_DEG)))


def grain_area(scene: Scene, cls: NDArray[np.uint8]) -> NDArray[np.float64]:
    """Area each grain takes in the pile, ``pi * d**2 / 4 / packing`` px^2.

    Parameters
    ----------
    scene : Scene
        Gives the class diameters (:meth:`Scene.diameter_px`) and ``physics.packing``.
    cls : ndarray of uint8, shape (n,)
        Grain classes 0..3.

    Returns
    -------
    ndarray of float64, shape (n,)

    Examples
    --------
    >>> import numpy as np
    >>> from sandpic.scene import Scene
    >>> grain_area(Scene(), np.array([0, 2], dtype=np.uint8)).round(4)
    array([0.9817, 0.2454])
    """
    packing = scene.physics.packing
    if not 0.0 < packing <= 1.0:
        raise ValueError(f"physics.packing must be in (0, 1], got {packing}")
    diameter = np.asarray(scene.diameter_px(), dtype=np.float64)
    if not (diameter > 0).all():
        raise ValueError(f"grain diameters must be > 0 px, got {scene.diameter_px()}")
    return np.pi * diameter[cls] ** 2 / 4.0 / packing


def _solve(
    h: NDArray[np.float64], c: int, area: float, slope: float, left: int, right: int
) -> tuple[int, NDArray[np.bool_], NDArray[np.float64], float]:
    """Apex of the cone of ``area`` poured at column ``c`` onto ``h``.

    Works on the columns ``c - left .. c + right`` and widens a side (doubling it)
    until the sand no longer reaches that side's last column or the wall.
    Returns the first column of the window, the mask of columns that receive
    sand, their new heights over the window, and the apex.
    """
    width = h.shape[0]
    while True:
        lo, hi = max(c - left, 0), min(c + right + 1, width)
        distance = np.abs(np.arange(lo - c, hi - c, dtype=np.float64))
        # g[j]: apex height at which column j starts to receive sand.
        g = h[lo:hi] + slope * distance
        g_sorted = np.sort(g)
        cumulative = np.cumsum(g_sorted)
        # Area added when the apex reaches each breakpoint g_sorted[i].
        at_break = np.arange(g.shape[0]) * g_sorted - (cumulative - g_sorted)
        k = int(np.searchsorted(at_break, area, side="right"))
        apex = float((area + cumulative[k - 1]) / k)
        grow_left = lo > 0 and apex > g[0]
        grow_right = hi < width and apex > g[-1]
        if not (grow_left or grow_right):
            active = g < apex
            return lo, active, np.maximum(h[lo:hi], apex - slope * distance), apex
        if grow_left:
            left = 2 * left + 1
        if grow_right:
            right = 2 * right + 1


def pour(
    surface: NDArray[np.float64], column: int, area: float, *, slope: float
) -> NDArray[np.float64]:
    """Pour ``area`` px^2 of sand at ``column``: the model's single step.

    Parameters
    ----------
    surface : ndarray of float64, shape (width,)
        Pile height per column; must satisfy ``|diff(surface)| <= slope``.
    column : int
        Outlet column, ``0 <= column < width``.
    area : float
        Area of sand poured, px^2, ``>= 0``.
    slope : float
        Slope limit ``s >= 0``.

    Returns
    -------
    ndarray of float64, shape (width,)
        ``max(surface, P - slope * |j - column|)`` with ``P`` such that the area
        added is ``area``.

    Examples
    --------
    >>> import numpy as np
    >>> pour(np.zeros(7), 3, 4.0, slope=1.0)
    array([0., 0., 1., 2., 1., 0., 0.])
    >>> pour(np.zeros(4), 0, 2.0, slope=0.0)
    array([0.5, 0.5, 0.5, 0.5])
    """
    h = np.asarray(surface, dtype=np.float64)
    if h.ndim != 1 or h.shape[0] == 0:
        raise ValueError(f"surface must have shape (width,), got {h.shape}")
    if not 0 <= column < h.shape[0]:
        raise ValueError(f"column must be in [0, {h.shape[0]}), got {column}")
    if area < 0 or slope < 0:
        raise ValueError(f"area and slope must be >= 0, got {area} and {slope}")
    out = h.copy()
    if area > 0:
        lo, _, new, _ = _solve(h, column, area, slope, 1, 1)
        out[lo : lo + new.shape[0]] = new
    return out


def simulate(
    scene: Scene,
    grains: GrainField,
    cells: Cells,
    schedule: Schedule,
    *,
    rng: np.random.Generator,
    progress: Progress | None = None,
    record: Recorder | None = None,
    batch_fraction: float = 0.01,
) -> Deposit:
    """Pile the grains with the height-field model (see the module docstring).

    Parameters
    ----------
    scene : Scene
        Window, grain diameters, ``physics.packing``, ``physics.repose_deg`` or
        ``physics.friction``.
    grains : GrainField
        ``n`` grains; only their classes matter here.
    cells : Cells
        Outlets and the cell of every grain.
    schedule : Schedule
        Release order; each run of consecutive grains of one cell is poured at
        that cell's outlet.
    rng : numpy.random.Generator
        Order of grains within a layer and their position inside a column.
    progress : callable, optional
        ``progress("simulate", done, total)``, called about every 2 % of grains.
    record : callable, optional
        Gets the frames of ``rendering.frame_cycles`` (:func:`replay`).
    batch_fraction : float
        Batch size as a fraction of the cell's grains (at least one grain).

    Returns
    -------
    Deposit
        Every grain :attr:`Layer.FIXED`; ``steps`` = batches, ``body_steps`` = grains.

    Raises
    ------
    ValueError
        Inconsistent inputs, or a pile that overflows the window.
    """
    start = time.perf_counter()
    n = len(grains)
    width, height = scene.window.width, scene.window.height
    check_lengths(grains, cells, schedule)
    if not 0.0 < batch_fraction <= 1.0:
        raise ValueError(f"batch_fraction must be in (0, 1], got {batch_fraction}")
    slope = repose_slope(scene.physics)
    area = grain_area(scene, grains.cls)
    rank = rng.permutation(n)
    jitter = rng.random(n)

    h = np.zeros(width, dtype=np.float64)
    x = np.empty(n, dtype=np.float64)
    y = np.empty(n, dtype=np.float64)
    order = arrival_order(scene, stepping(scene), grains, cells, schedule)
    cell_of = cells.grain_cell[order]
    # Runs of consecutive grains of one cell: [bounds[i], bounds[i + 1]).
    bounds = np.flatnonzero(np.diff(cell_of, prepend=-1, append=-1))
    outlet = np.clip(np.floor(cells.outlet_x), 0, width - 1).astype(np.int64)
    steps = 0
    next_report = 1
    for run_start, run_end in itertools.pairwise(bounds.tolist()):
        cell = int(cell_of[run_start])
        c = int(outlet[cell])
        batch = max(1, round(batch_fraction * (run_end - run_start)))
        left = right = _MARGIN
        for first in range(run_start, run_end, batch):
            ids = order[first : min(first + batch, run_end)]
            ids = ids[np.lexsort((rank[ids], -grains.x[ids]))]
            if cells.kind[cell] == ShapeKind.RECT:
                # A rectangle's outlet is its whole bottom line (the thin separators
                # of Sec. 10): grains fall straight down, poured column by column.
                group = np.clip(np.floor(grains.x[ids]), 0, width - 1).astype(np.int64)
                for column in np.unique(group).tolist():
                    part = ids[group == column]
                    _pour_batch(
                        h, part, column, area, slope, _MARGIN, _MARGIN, jitter, x, y, height
                    )
                    steps += 1
            else:
                left, right = _pour_batch(h, ids, c, area, slope, left, right, jitter, x, y, height)
                steps += 1
            done = first + ids.shape[0]
            if progress is not None and done * _REPORTS >= next_report * n:
                progress("simulate", done, n)
                next_report = done * _REPORTS // n + 1
    if record is not None:
        replay(scene, grains, x, y, order, record)
    return Deposit(
        x=x,
        y=y,
        layer=np.full(n, Layer.FIXED, dtype=np.uint8),
        release_index=schedule.release_index(),
        surface=h,
        steps=steps,
        body_steps=n,
        wall_time=time.perf_counter() - start,
        model="heightfield",
    )


def check_lengths(grains: GrainField, cells: Cells, schedule: Schedule) -> None:
    """Raise ValueError unless the cells and the schedule hold one entry per grain."""
    n = len(grains)
    if cells.grain_cell.shape != (n,) or schedule.grain_order.shape != (n,):
        raise ValueError(
            f"grains ({n}), cells.grain_cell {cells.grain_cell.shape} and "
            f"schedule.grain_order {schedule.grain_order.shape} must have the same length"
        )


def check_fits(apex: float, height: int) -> None:
    """Raise ValueError when a pile ``apex`` px above the floor overflows the window."""
    if apex > height:
        raise ValueError(
            f"pile overflows the window: the pile would reach {apex:.1f} px above the "
            f"floor, but the window is {height} px high; use a taller window, fewer "
            "grains or a lower friction (repose angle)"
        )


def replay(
    scene: Scene,
    grains: GrainField,
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    order: NDArray[np.int64],
    record: Recorder,
) -> None:
    """Frames of a deposit without time, every ``rendering.frame_cycles`` cycles (none at
    0): the grains released so far (the first of ``order``) at their final ``(x, y)``, the
    others where they started; each frame releases as many grains as the body models do
    in that many cycles, and the last shows them all."""
    every = scene.rendering.frame_cycles
    if not every:
        return
    share = every * scene.physics.cycle * scene.physics.release_rate
    n = len(grains)
    for released in [*range(0, n, share), n]:
        fx, fy = grains.x.copy(), grains.y.copy()
        down = order[:released]
        fx[down], fy[down] = x[down], y[down]
        record(fx, fy)


def _pour_batch(
    h: NDArray[np.float64],
    ids: NDArray[np.int64],
    c: int,
    area: NDArray[np.float64],
    slope: float,
    left: int,
    right: int,
    jitter: NDArray[np.float64],
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    height: int,
) -> tuple[int, int]:
    """Pour grains ``ids`` (in layer order) at column ``c``, updating ``h`` and ``x, y``.

    ``left, right`` guess the columns the sand reaches on each side of ``c``; the
    returned pair is the guess for the next batch at the same outlet.
    """
    share = area[ids]
    lo, active, new, apex = _solve(h, c, float(share.sum()), slope, left, right)
    check_fits(apex, height)
    columns = np.flatnonzero(active)
    old = h[lo + columns]
    thickness = new[columns] - old
    h[lo : lo + new.shape[0]] = new
    _place(ids, share, lo + columns, old, thickness, jitter, x, y, height)
    return c - (lo + int(columns[0])) + _MARGIN, lo + int(columns[-1]) - c + _MARGIN


def _place(
    ids: NDArray[np.int64],
    share: NDArray[np.float64],
    columns: NDArray[np.int64],
    old: NDArray[np.float64],
    thickness: NDArray[np.float64],
    jitter: NDArray[np.float64],
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    height: int,
) -> None:
    """Write the positions of a batch's grains (in layer order) into ``x, y``.

    Grain ``i`` takes the ``share[i]`` of the layer's area after the grains
    before it, column by column; its centre goes to the middle of that share.
    """
    filled = np.cumsum(thickness)
    middle = (np.cumsum(share) - 0.5 * share) * (filled[-1] / share.sum())
    k = np.minimum(np.searchsorted(filled, middle, side="right"), columns.shape[0] - 1)
    level = old[k] + np.clip(middle - (filled[k] - thickness[k]), 0.0, thickness[k])
    x[ids] = columns[k] + jitter[ids]
    y[ids] = np.clip(height - level, 0.0, np.nextafter(height, 0.0))
