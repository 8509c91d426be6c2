"""The body models' searches on a grid, grain by grain: the same answers as testing every
pair, and the same bytes on one thread and on every thread (every search forced over prange)."""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

import sandpic.physics.bodies as bodies
import sandpic.physics.neighbours as neighbours
from sandpic.physics.bodies import clear_of
from sandpic.physics.layers import Envelope
from sandpic.physics.three_layer import SQUEEZED, _squeezed


def grains(rng: np.random.Generator, n: int, width: float = 30.0):
    x, h = rng.uniform(0.0, width, n), rng.uniform(-0.3, width / 3, n)
    return x, h, rng.choice([0.25, 0.5, 0.75], n)


def on_threads(f, *args):
    """``f(*args)`` on one thread and on two, with every search run over prange."""
    out = []
    for threads in (1, 2):
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
        out.append(f(*args))
    return out


@pytest.fixture(autouse=True)
def always_parallel(monkeypatch: pytest.MonkeyPatch):
    threads = numba.get_num_threads()
    monkeypatch.setattr(neighbours, "PARALLEL", 0)
    monkeypatch.setattr(neighbours, "PARALLEL_IN_LOOP", 0)
    yield
    numba.set_num_threads(threads)


def test_bin_on_grid_keeps_the_given_order_in_a_cell() -> None:
    x, y = np.array([0.5, 1.5, 0.2, 0.9]), np.array([0.5, 0.5, 0.1, 0.3])
    start, order = neighbours.bin_on_grid(x, y, 0.0, 0.0, 1.0, 2, 1)
    assert start.tolist() == [0, 3, 4] and order.tolist() == [0, 2, 3, 1]


@pytest.mark.parametrize("seed", range(5))
def test_squeezed_is_every_pair_tested(seed: int) -> None:
    rng = np.random.default_rng(seed)
    x, h, r = grains(rng, 400)
    n = 300  # the rest: fixed grains, partners only
    d = np.hypot(x[:n, None] - x[None, :], h[:n, None] - h[None, :])
    over = r[:n, None] + r[None, :] - d
    hard = over > SQUEEZED * 2.0 * np.minimum(r[:n, None], r[None, :])
    hard[np.arange(n), np.arange(n)] = False
    want = hard.any(axis=1) | (h[:n] < (1.0 - 2.0 * SQUEEZED) * r[:n])
    for got in on_threads(_squeezed, x, h, r, n, 2.0 * r.max()):
        assert (got == want).all()


def test_beneath_a_raised_envelope_looks_only_where_it_rose() -> None:
    rng = np.random.default_rng(3)
    settled = Envelope(30)
    settled.raise_over(*grains(rng, 200))
    raised = settled.copy()
    raised.raise_over(*grains(rng, 20))
    x, h, r = grains(rng, 2000)
    ignored = settled.beneath(x, r, h, unless=np.zeros(x.size, bool))
    every = raised.beneath(x, r, h, unless=ignored)
    for only_raised in on_threads(
        lambda: raised.beneath(x, r, h, unless=ignored, raised_from=settled)
    ):
        assert (only_raised == every).all()


def test_a_lift_has_the_same_bytes_on_every_thread() -> None:
    rng = np.random.default_rng(5)
    x, y, r = rng.uniform(2.0, 6.0, 80), rng.uniform(90.0, 99.0, 80), np.full(80, 0.5)
    sx, sy, sr = np.arange(0.5, 10.0), np.full(10, 99.5), np.full(10, 0.5)
    one, two = on_threads(clear_of, x, y, r, sx, sy, sr)
    assert one.tobytes() == two.tobytes() and (one < y).any()


def lifted_by_every_pair(x, y, r, sx, sy, sr):
    """:func:`clear_of`'s rounds as its docstring says them, every pair tested every round."""
    clear = 1.0 - bodies.ENTRY_OVERLAP
    y = y.copy()
    for _ in range(bodies.LIFT_ROUNDS):
        low, overlapping = y.copy(), False
        for i in range(len(x)):
            for j in range(len(sx)):
                touching, dx = r[i] + sr[j], abs(x[i] - sx[j])
                if math.hypot(dx, y[i] - sy[j]) < touching * clear:
                    overlapping = True
                    low[i] = min(low[i], sy[j] - math.sqrt(touching**2 - dx**2))
            for k in range(len(x)):
                a, b = min(i, k), max(i, k)
                touching, dx = r[a] + r[b], abs(x[a] - x[b])
                if k != i and math.hypot(dx, y[a] - y[b]) < touching * clear:
                    overlapping = True
                    if (b if y[b] <= y[a] else a) == i:
                        low[i] = min(low[i], y[k] - math.sqrt(touching**2 - dx**2))
        if not overlapping:
            break
        y = low
    return np.maximum(y, r)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_lift_finds_every_overlapping_pair(seed: int) -> None:
    # a stream poured into a few columns (stacks many grains deep) and grains scattered
    # over a row of solver grains, which the search by columns and heights must all find
    rng = np.random.default_rng(seed)
    n = 120
    x = np.concatenate([rng.uniform(4.0, 5.5, n // 2), rng.uniform(0.0, 12.0, n // 2)])
    y = rng.uniform(80.0, 99.0, n)
    r = rng.choice([0.25, 0.4, 0.5], n)
    sx, sy, sr = np.arange(0.25, 12.0, 0.5), np.full(24, 99.6), np.full(24, 0.25)
    got = clear_of(x, y, r, sx, sy, sr)
    assert got.tobytes() == lifted_by_every_pair(x, y, r, sx, sy, sr).tobytes()
    assert (got < y - 5.0).any()  # some grains were lifted far, through a stack
