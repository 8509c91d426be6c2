"""The numba engine's broadphase: the grid of cells its grains are sorted into each step,
and every contact found on it (:class:`~sandpic.physics.engines.numba.NumbaEngine`).

The grid is cells one large grain wide, numbered strip by strip (:func:`grid_index`), so
that the contacts of one strip of columns are consecutive and two strips apart share no
grain; the grains are sorted into it by a radix sort (:func:`radix_order`), whose cost grows
with the grains and not with the cells. The kernels compile on first use and are cached on
disk.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = [
    "FLOOR_BLOCK",
    "RADIX_BITS",
    "cell_of",
    "cells_total",
    "disc_block",
    "find_contacts",
    "find_contacts_parallel",
    "floor_lows",
    "grid_index",
    "grid_sort",
    "jit",
    "radix_order",
    "strip_bounds",
]

#: Bits of a cell's index sorted per pass of the grid's radix sort.
RADIX_BITS = 11
#: Knots of the settled pile's polyline summed up by one entry of :func:`floor_lows`.
FLOOR_BLOCK = 8

#: The engine's kernels: compiled once and cached on disk, IEEE arithmetic (no fastmath).
jit = numba.njit(cache=True, nogil=True, fastmath=False, error_model="numpy")


@jit
def grid_index(col, row, sw, gh):
    """A grid cell's place in the grid's order: strip by strip (``sw`` columns each), in a
    strip row by row from the top, in a row left to right."""
    return (col // sw) * (gh * sw) + row * sw + col % sw


@jit
def cell_of(x, y, cell, gw, gh, sw):
    cx = min(max(math.floor(x / cell), 0), gw - 1)
    cy = min(max(math.floor(y / cell), 0), gh - 1)
    return grid_index(cx, cy, sw, gh)


def cells_total(gw: int, gh: int, sw: int) -> int:
    """Cells of the grid, whole strips of ``sw`` columns (:func:`grid_index`)."""
    return ((gw + sw - 1) // sw) * sw * gh


def floor_lows(floor_y: np.ndarray) -> np.ndarray:
    """The highest point (least window y) of each run of the polyline's knots
    ``q * FLOOR_BLOCK .. (q + 1) * FLOOR_BLOCK``: a disc wholly above it meets no block of
    the run, which :func:`find_contacts` then passes without testing them one by one.

    Examples
    --------
    >>> floor_lows(np.array([9.0, 8.0, 7.0, 6.0, 5.0, 4.0, 3.0, 2.0, 1.0, 0.5, 4.0])).tolist()
    [1.0, 0.5]
    """
    runs = (floor_y.shape[0] - 2) // FLOOR_BLOCK + 1
    padded = np.full(runs * FLOOR_BLOCK + 1, np.inf)
    padded[: floor_y.shape[0]] = floor_y
    inner = padded[:-1].reshape(runs, FLOOR_BLOCK).min(axis=1)
    return np.minimum(inner, padded[FLOOR_BLOCK::FLOOR_BLOCK])


@jit
def radix_order(keys, bound, order, spare, key, spare_key, count):
    """The stable order of ``keys`` (each in ``0 .. bound - 1``): a least-significant-digit
    radix sort, ``RADIX_BITS`` a pass, in the work arrays ``order``, ``spare``, ``key``
    and ``spare_key`` (as long as ``keys``) and ``count`` (``2**RADIX_BITS``); the order
    returned is one of the first two."""
    n = keys.shape[0]
    for a in range(n):
        order[a], key[a] = a, keys[a]
    digits = count.shape[0]
    shift = 0
    while shift == 0 or (bound - 1) >> shift:
        count[:] = 0
        for a in range(n):
            count[(key[a] >> shift) & (digits - 1)] += 1
        total = 0
        for d in range(digits):
            count[d], total = total, total + count[d]
        for a in range(n):
            k = key[a]
            d = (k >> shift) & (digits - 1)
            p = count[d]
            spare[p], spare_key[p] = order[a], k
            count[d] = p + 1
        order, spare = spare, order
        key, spare_key = spare_key, key
        shift += RADIX_BITS
    return order


@jit
def grid_sort(
    x, y, cell, gw, gh, sw, first_of, last_of, filled, cells, order, spare, key, spare_key,
    count,
):  # fmt: skip
    """The slots sorted by grid cell (in the grid's order, :func:`grid_index`; in a cell in slot
    order). Sets ``first_of[c] .. last_of[c]``, the sorted slots of cell ``c``, for every
    cell holding a grain, after clearing the cells of the last call
    (``filled[1 : 1 + filled[0]]``, rewritten with this call's). ``cells`` and the rest
    are work arrays (:func:`radix_order`); the order returned is one of them."""
    n = x.shape[0]
    for k in range(filled[0]):
        c = filled[1 + k]
        first_of[c], last_of[c] = 0, 0
    for i in range(n):
        cells[i] = cell_of(x[i], y[i], cell, gw, gh, sw)
    sorted_slots = radix_order(cells, first_of.shape[0], order, spare, key, spare_key, count)
    filled_cells = 0
    previous = -1
    for a in range(n):
        c = cells[sorted_slots[a]]
        if c != previous:
            first_of[c] = a
            filled[1 + filled_cells] = c
            filled_cells += 1
            previous = c
        last_of[c] = a + 1
    filled[0] = filled_cells
    return sorted_slots


@jit
def find_contacts(
    x, y, radius, grain, first_of, last_of, sorted_slots, cell, gw, gh, sw, width, height,
    floor_x0, floor_dx, floor_y, skin, partners, owner, other, key, nx, ny, dist,
    first, count, stamp, step, strip_start, inv_mass, floor_low, qx, qy, qr, qg, qw, bounds,
):  # fmt: skip
    """Every overlapping pair once (the grain met first in grid order owns it), then each
    grain's walls and floor blocks, a grain's contacts together (``first``, ``count`` and
    ``stamp`` by grain); returns the count (more than the arrays hold: call again with
    room for it). Two sleeping grains (``inv_mass`` 0) have no contact, nor a sleeping
    grain with a wall or block. The contacts of strip ``s`` of the grid are
    ``strip_start[s] .. strip_start[s + 1]``: their grains lie in it and the strips beside
    (its sorted slots are ``bounds[s] .. bounds[s + 1]``, :func:`strip_bounds`). On one
    thread, in grid order (:func:`find_contacts_parallel` gives the same bytes).

    The grains' positions, radii, grains and inverse masses are first copied in the grid's
    order into ``qx``, ``qy``, ``qr``, ``qg`` and ``qw`` (work arrays as long as
    ``sorted_slots``), so that a cell's grains are read from consecutive places;
    ``floor_low`` is :func:`floor_lows` of ``floor_y``."""
    for a in range(sorted_slots.shape[0]):
        _gather(a, x, y, radius, grain, inv_mass, sorted_slots, qx, qy, qr, qg, qw)
    m = 0
    strips = strip_start.shape[0] - 1
    for s in range(strips):
        strip_start[s] = m
        m = _strip_contacts(
            bounds[s], bounds[s + 1], m, key.shape[0], qx, qy, qr, qg, qw, first_of, last_of,
            sorted_slots, cell, gw, gh, sw, width, height, floor_x0, floor_dx, floor_y,
            floor_low, skin, partners, owner, other, key, nx, ny, dist, first, count, stamp,
            step, radius.shape[0],
        )  # fmt: skip
    strip_start[strips] = m
    return m


@jit
def strip_bounds(cells, sorted_slots, gh, sw, bounds):
    """``bounds[s]``: the first sorted slot in strip ``s`` of the grid (``bounds[-1]``: all
    of them), from each slot's grid cell ``cells`` (:func:`grid_sort`'s, in the grid's
    order when sorted, so strip by strip)."""
    n = sorted_slots.shape[0]
    per_strip = gh * sw
    for s in range(bounds.shape[0]):
        lo, hi = 0, n  # the first sorted slot whose cell is in strip s or later
        while lo < hi:
            mid = (lo + hi) // 2
            if cells[sorted_slots[mid]] < s * per_strip:
                lo = mid + 1
            else:
                hi = mid
        bounds[s] = lo


@numba.njit(cache=True, nogil=True, parallel=True, error_model="numpy")
def find_contacts_parallel(
    x, y, radius, grain, first_of, last_of, sorted_slots, cell, gw, gh, sw, width, height,
    floor_x0, floor_dx, floor_y, skin, partners, owner, other, key, nx, ny, dist,
    first, count, stamp, step, strip_start, inv_mass, floor_low, qx, qy, qr, qg, qw, bounds,
    region, s_owner, s_other, s_key, s_nx, s_ny, s_dist, used,
):  # fmt: skip
    """:func:`find_contacts` on every thread, with the same bytes. The strips of the grid
    (sorted slots ``bounds[s] .. bounds[s + 1]``, :func:`strip_bounds`) are found at once,
    each into its own region of the scratch arrays ``s_*`` (``region[s] .. region[s + 1]``),
    then copied in strip order into place. Returns the count, or -1 when a strip had more
    contacts than its region holds (then call :func:`find_contacts`). Called with a chunk
    size of 1, strips are handed out one at a time (contacts crowd where the pile stands)."""
    strips = strip_start.shape[0] - 1
    for s in numba.prange(strips):  # strip by strip: the chunk size of 1 is a strip's
        for a in range(bounds[s], bounds[s + 1]):
            _gather(a, x, y, radius, grain, inv_mass, sorted_slots, qx, qy, qr, qg, qw)
    for s in numba.prange(strips):
        m = _strip_contacts(
            bounds[s], bounds[s + 1], region[s], region[s + 1], qx, qy, qr, qg, qw, first_of,
            last_of, sorted_slots, cell, gw, gh, sw, width, height, floor_x0, floor_dx,
            floor_y, floor_low, skin, partners, s_owner, s_other, s_key, s_nx, s_ny, s_dist,
            first, count, stamp, step, radius.shape[0],
        )  # fmt: skip
        used[s] = m - region[s]
    total = 0
    for s in range(strips):
        if used[s] > region[s + 1] - region[s]:
            return -1
        strip_start[s] = total
        total += used[s]
    strip_start[strips] = total
    if total > key.shape[0]:
        return total
    for s in numba.prange(strips):
        shift = strip_start[s] - region[s]
        for k in range(used[s]):
            e, f = region[s] + k, strip_start[s] + k
            owner[f], other[f], key[f] = s_owner[e], s_other[e], s_key[e]
            nx[f], ny[f], dist[f] = s_nx[e], s_ny[e], s_dist[e]
        for a in range(bounds[s], bounds[s + 1]):
            first[grain[sorted_slots[a]]] += shift
    return total


@jit
def _gather(a, x, y, radius, grain, inv_mass, sorted_slots, qx, qy, qr, qg, qw):
    """Sorted slot ``a``'s grain into the work arrays of :func:`find_contacts`."""
    i = sorted_slots[a]
    g = grain[i]
    qx[a], qy[a], qr[a], qg[a], qw[a] = x[i], y[i], radius[g], g, inv_mass[g]


@jit
def _strip_contacts(
    a0, a1, m, cap, qx, qy, qr, qg, qw, first_of, last_of, sorted_slots, cell, gw, gh, sw,
    width, height, floor_x0, floor_dx, floor_y, floor_low, skin, partners, owner, other,
    key, nx, ny, dist, first, count, stamp, step, n_grains,
):  # fmt: skip
    """The contacts that the grains at sorted slots ``a0 .. a1`` own, written from ``m``
    while below ``cap`` (:func:`find_contacts`, whose work arrays ``q*`` hold the grains
    in sorted order); returns the count after them."""
    segments = floor_y.shape[0] - 1
    for a in range(a0, a1):
        i = sorted_slots[a]
        gi = qg[a]
        first[gi], stamp[gi] = m, step
        xi, yi, ri = qx[a], qy[a], qr[a]
        asleep = qw[a] == 0.0
        cx = min(max(math.floor(xi / cell), 0), gw - 1)
        cy = min(max(math.floor(yi / cell), 0), gh - 1)
        own = grid_index(cx, cy, sw, gh)
        for oy in range(-1, 2):
            row = cy + oy
            if row < 0 or row >= gh:
                continue
            for ox in range(-1, 2):
                col = cx + ox
                if col < 0 or col >= gw:
                    continue
                c = grid_index(col, row, sw, gh)
                if c < own:  # each pair once: owned by the grain earlier in grid order
                    continue
                for b in range(first_of[c], last_of[c]):
                    if c == own and b <= a:
                        continue
                    if asleep and qw[b] == 0.0:
                        continue
                    dx, dy = qx[b] - xi, qy[b] - yi
                    reach = ri + qr[b]
                    d2 = dx * dx + dy * dy
                    if d2 >= reach * reach:
                        continue
                    if m < cap:
                        d = math.sqrt(d2)
                        if d > 0.0:
                            nx[m], ny[m] = dx / d, dy / d
                        else:
                            nx[m], ny[m] = 0.0, -1.0
                        dist[m] = d - reach
                        owner[m], other[m] = i, sorted_slots[b]
                        key[m] = gi * partners + qg[b]
                    m += 1
        if asleep:
            count[gi] = m - first[gi]
            continue
        # walls: the normal points from the grain to the wall
        for wall, depth, wx, wy in (
            (0, xi - ri, -1.0, 0.0),
            (1, width - xi - ri, 1.0, 0.0),
            (2, yi - ri, 0.0, -1.0),
            (3, height - yi - ri, 0.0, 1.0),
        ):
            if depth < 0.0:
                if m < cap:
                    nx[m], ny[m], dist[m] = wx, wy, depth
                    owner[m], other[m] = i, -1
                    key[m] = gi * partners + n_grains + wall
                m += 1
        # the settled pile's blocks under the grain (where the pile has risen)
        k0 = max(math.floor((xi - ri - floor_x0) / floor_dx) - 1, 0)
        k1 = min(math.floor((xi + ri - floor_x0) / floor_dx) + 1, segments - 1)
        top = np.inf  # the highest knot of the runs holding knots k0 .. k1 + 1
        for q in range(k0 // FLOOR_BLOCK, k1 // FLOOR_BLOCK + 1):
            top = min(top, floor_low[q])
        if yi + ri <= top:  # above every block it spans: the test below would pass each
            count[gi] = m - first[gi]
            continue
        for k in range(k0, k1 + 1):
            ya, yb = floor_y[k], floor_y[k + 1]
            if (ya >= height and yb >= height) or yi + ri <= min(ya, yb):
                continue  # no block yet, or the disc is wholly above the block's top
            xa = floor_x0 + k * floor_dx
            gap, cnx, cny = disc_block(xi, yi, ri, xa, ya, xa + floor_dx, yb, skin)
            if gap >= 0.0:
                continue
            if m < cap:
                nx[m], ny[m], dist[m] = cnx, cny, gap
                owner[m], other[m] = i, -1
                key[m] = gi * partners + n_grains + 4 + k
            m += 1
        count[gi] = m - first[gi]
    return m


@jit
def disc_block(cx, cy, r, xa, ya, xb, yb, skin):
    """Contact of a disc with the block whose top runs from ``(xa, ya)`` to ``(xb, yb)``
    and whose sides reach ``skin`` px below its lower knot (the pymunk engine's blocks):
    ``(gap, nx, ny)``, the normal from the disc towards the block, the gap negative when
    they overlap. Outside, the closest point of the block's outline; inside, the side the
    disc's centre is nearest to."""
    bottom = max(ya, yb) + skin
    px = (xa, xb, xb, xa)
    py = (ya, yb, bottom, bottom)
    inside = True
    best, bx, by = np.inf, 0.0, 0.0  # closest point of the outline
    shallow, ox, oy = np.inf, 0.0, 0.0  # nearest side from inside, its outward normal
    for e in range(4):
        x0, y0 = px[e], py[e]
        x1, y1 = px[(e + 1) % 4], py[(e + 1) % 4]
        sx, sy = x1 - x0, y1 - y0
        length = math.sqrt(sx * sx + sy * sy)
        if length == 0.0:
            continue
        # the corners run clockwise on screen (y down): outward is (sy, -sx)
        ux, uy = sy / length, -sx / length
        side = (cx - x0) * ux + (cy - y0) * uy
        if side > 0.0:
            inside = False
        elif -side < shallow:
            shallow, ox, oy = -side, ux, uy
        t = min(max(((cx - x0) * sx + (cy - y0) * sy) / (length * length), 0.0), 1.0)
        qx, qy = x0 + t * sx, y0 + t * sy
        d2 = (qx - cx) ** 2 + (qy - cy) ** 2
        if d2 < best:
            best, bx, by = d2, qx, qy
    if inside:
        return -shallow - r, -ox, -oy
    d = math.sqrt(best)
    if d == 0.0:
        return -r, 0.0, 1.0
    return d - r, (bx - cx) / d, (by - cy) / d
