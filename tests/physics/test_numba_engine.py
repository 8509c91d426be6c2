"""The numba engine gives the same bytes whatever its number of threads, and its grid holds
every grain in its cell."""

from __future__ import annotations

import importlib
import pkgutil
import subprocess
import sys
from collections import Counter

import numpy as np
import pytest
from numba.core.caching import FunctionCache
from numba.core.registry import CPUDispatcher

import sandpic.physics
from sandpic.physics.engines import numba_contacts as grid

RUN = """
import hashlib, numba, numpy as np
import sandpic.physics.engines.numba as engine
from sandpic.physics.stability import small_scene
from sandpic.physics.units import stepping
from sandpic.scene import parse_scene
engine.PARALLEL = 0  # the parallel solver from the first contact on
numba.set_num_threads({threads})
raw = small_scene(model="full", engine="numba")
raw["window"] = {{"width": 160, "height": 60, "init_height": 12}}
if {rolling} is not None:
    raw["physics"]["rolling_resistance"] = {rolling}
scene = parse_scene(raw)
n = 3000
rng = np.random.default_rng(0)
radius = rng.choice([0.25, 0.5], n)
e = engine.NumbaEngine(scene, stepping(scene), radius, np.pi * radius**2)
e.add(np.arange(n), rng.uniform(1, 159, n), rng.uniform(20, 59, n), np.zeros(n), np.zeros(n))
e.step(60)
print(numba.get_num_threads(), hashlib.sha256(b"".join(a.tobytes() for a in e.state())).hexdigest())
"""


def run(threads: int, rolling: str = "None") -> list[str]:
    code = RUN.format(threads=threads, rolling=rolling)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return out.stdout.split()


def test_one_and_two_threads_give_the_same_state_bit_for_bit() -> None:
    """3,000 grains dropped at random into a 160 x 60 window and stepped 60 times, their
    contacts solved on 1 and on 2 threads (the parallel solver from the first contact:
    strips of 6 columns, in two parities)."""
    one, two = run(1), run(2)
    assert one[0] == "1" and two[0] == "2"
    assert one[1] == two[1]


def test_rotating_grains_give_the_same_state_on_one_and_two_threads() -> None:
    """The same heap with rotating grains (``physics.rolling_resistance``): the spins and
    the rolling impulses are solved strip by strip as well; and the grains move otherwise
    than the ones that do not rotate."""
    one, two = run(1, "0.1"), run(2, "0.1")
    assert one[1] == two[1]
    assert one[1] != run(1)[1]


def engine_with_a_heap(n: int = 3000):
    """The engine of the test above with ``n`` grains stepped 60 times: a heap forming."""
    from sandpic.physics.engines.numba import NumbaEngine
    from sandpic.physics.stability import small_scene
    from sandpic.physics.units import stepping
    from sandpic.scene import parse_scene

    raw = small_scene(model="full", engine="numba")
    raw["window"] = {"width": 160, "height": 60, "init_height": 12}
    scene = parse_scene(raw)
    rng = np.random.default_rng(0)
    radius = rng.choice([0.25, 0.5], n)
    e = NumbaEngine(scene, stepping(scene), radius, np.pi * radius**2)
    e.add(np.arange(n), rng.uniform(1, 159, n), rng.uniform(20, 59, n), np.zeros(n), np.zeros(n))
    e.step(60)
    return e


def contacts(e, *, parallel: bool) -> dict[str, np.ndarray]:
    """The engine's contacts of its next step, found on one thread or strip by strip."""
    new = e._new
    new.reserve(8 * len(e))
    count = e._find_contacts(e._sorted(), new, parallel=parallel)
    assert count <= new.capacity
    got = {k: getattr(new, k)[:count].copy() for k in ("owner", "other", "key", "nx", "ny", "dist")}
    grains = e._grain
    got |= {k: getattr(new, k)[grains].copy() for k in ("first", "count", "stamp")}
    return got | {"strip_start": e._strip_start.copy()}


def test_the_broadphase_strip_by_strip_gives_the_contacts_of_one_thread() -> None:
    """``find_contacts_parallel`` against ``find_contacts`` on a forming heap: every contact,
    in the same order, with each grain's first, count and stamp and the strips' starts; also
    with no contacts last step to size the strips' scratch regions by."""
    e = engine_with_a_heap()
    one, strips = contacts(e, parallel=False), contacts(e, parallel=True)
    assert len(one["key"]) > 1000
    for name, values in one.items():
        assert values.tobytes() == strips[name].tobytes(), name
    e._strip_start[:] = 0  # no contacts last step: regions of 4 a grain and 16
    fresh = contacts(e, parallel=True)
    assert all(fresh[k].tobytes() == v.tobytes() for k, v in one.items())


def test_a_strip_that_outgrows_its_region_is_reported() -> None:
    """With regions too small, ``find_contacts_parallel`` returns -1 and writes no contact."""
    e = engine_with_a_heap()
    new = e._new.reserve(8 * len(e))
    slots = e._sorted()
    grid.strip_bounds(e._work.cell[: len(e)], slots, e._grid_h, e._strip, e._bounds)
    region = np.arange(e._region.shape[0], dtype=np.int64)  # one contact a strip
    s = e._scratch.reserve(int(region[-1]))
    before = new.key.copy()
    count = grid.find_contacts_parallel(
        e._x, e._y, e._radius, e._grain, e._first_of, e._last_of, slots, e._cell, e._grid_w,
        e._grid_h, e._strip, e._width, e._height, e._floor_x0, e._floor_dx, e._floor_y, 2.0,
        e._partners, new.owner, new.other, new.key, new.nx, new.ny, new.dist, new.first,
        new.count, new.stamp, e.steps, e._strip_start, e._inv_mass, e._floor_low,
        *(getattr(e._work, q)[: len(e)] for q in ("qx", "qy", "qr", "qg", "qw")), e._bounds,
        region, s.owner, s.other, s.key, s.nx, s.ny, s.dist, e._used,
    )  # fmt: skip
    assert count == -1
    assert new.key.tobytes() == before.tobytes()


@pytest.mark.parametrize("bound", [1, 5, 2048, 2049, 718_848, 1 << 40])
def test_radix_order_is_the_stable_sort(bound: int) -> None:
    """Keys below one digit, at a digit's edges, over two digits and over four: the order is
    numpy's stable argsort (equal keys in index order)."""
    rng = np.random.default_rng(bound)
    keys = rng.integers(0, bound, 5_000)
    keys[:50] = bound - 1
    work = [np.full(keys.shape[0], -7, np.int64) for _ in range(4)]  # dirty: not cleared
    count = np.full(1 << grid.RADIX_BITS, -7, np.int64)
    order = grid.radix_order(keys, bound, *work, count)
    np.testing.assert_array_equal(order, np.argsort(keys, kind="stable"))


def test_grid_runs_hold_each_cell_and_clear_the_last_call() -> None:
    """Grains at random in and beyond a 300 x 200 window, sorted three times with the same
    run arrays: the slots are in cell order, each filled cell's run is where its grains
    are, and a cell filled by an earlier call but empty now has an empty run."""
    rng = np.random.default_rng(3)
    gw, gh, sw = 301, 201, 10
    cells = grid.cells_total(gw, gh, sw)
    first_of, last_of = np.zeros(cells, np.int64), np.zeros(cells, np.int64)
    filled = np.zeros(1, np.int64)
    for n in (4_000, 300, 2_500):
        filled = np.concatenate([filled, np.zeros(n + 1, np.int64)])
        x, y = rng.uniform(-3, 303, n), rng.uniform(-3, 203, n)
        work = [np.full(n, -7, np.int64) for _ in range(5)]  # dirty: not cleared
        count = np.zeros(1 << grid.RADIX_BITS, np.int64)
        slots = grid.grid_sort(x, y, 1.0, gw, gh, sw, first_of, last_of, filled, *work, count)
        cell = np.array([grid.cell_of(x[i], y[i], 1.0, gw, gh, sw) for i in range(n)])
        np.testing.assert_array_equal(slots, np.argsort(cell, kind="stable"))
        held = np.bincount(cell, minlength=cells)
        np.testing.assert_array_equal(last_of - first_of, held)  # empty cells: empty runs
        starts = np.cumsum(held) - held
        np.testing.assert_array_equal(first_of[held > 0], starts[held > 0])


def test_no_two_cached_kernels_share_a_cache_entry() -> None:
    """numba's disk cache names a compilation by its module and function name: two kernels
    compiled from one function (a serial and a parallel build) would share an entry, and
    whichever compiled first would run for both (the parallel solver on one thread)."""
    kernels: dict[int, CPUDispatcher] = {}
    for info in pkgutil.walk_packages(sandpic.physics.__path__, "sandpic.physics."):
        for value in vars(importlib.import_module(info.name)).values():
            if isinstance(value, CPUDispatcher) and isinstance(value._cache, FunctionCache):
                kernels[id(value)] = value
    names = Counter((k.py_func.__module__, k.py_func.__qualname__) for k in kernels.values())
    assert len(kernels) > 10
    assert [name for name, count in names.items() if count > 1] == []
