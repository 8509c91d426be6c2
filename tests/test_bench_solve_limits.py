"""The solve-limits benchmark's variants of a call keep its contacts and its grains' states:
only their order, or which slots the grains sit at, changes."""

from __future__ import annotations

from typing import Any

import numpy as np

from benchmarks.solve_limits import CACHED, STRIDE, interleaved, own_pairs, shared

#: Slots of the synthetic call's grains, and contacts in each of its two strips.
SLOTS, PER_STRIP = 12, 2 * STRIDE + 3


def call(rng: np.random.Generator) -> list[Any]:
    """``_solve_serial``'s arguments for random contacts among ``SLOTS`` grains (a tenth of
    them against a wall), in two strips."""
    count = 2 * PER_STRIP
    owner = rng.integers(0, SLOTS, count)
    other = (owner + rng.integers(1, SLOTS, count)) % SLOTS
    other[rng.random(count) < 0.1] = -1
    contact = [rng.random(count) for _ in range(9)]  # nx, ny, mass, ..., jr
    grains = [rng.random(SLOTS) for _ in range(5)]  # vx, vy, bx, by, w by slot
    grain = rng.permutation(SLOTS)  # each slot's grain
    inv_mass, radius = rng.random(SLOTS), rng.random(SLOTS)
    strips = np.array([0, PER_STRIP, count])
    return [owner, other, *contact, *grains, inv_mass, radius, grain, 0.5, -1.0, 10, strips]


def rows(args: list[Any], start: int, end: int) -> list[tuple[float, ...]]:
    """Contacts ``start .. end`` as sorted rows of their arrays, grains as their states."""
    grain, inv_mass = args[18], args[16]
    out = []
    for m in range(start, end):
        i, j = int(args[0][m]), int(args[1][m])
        state = [args[k][i] for k in range(11, 16)] + [inv_mass[grain[i]]]
        if j >= 0:
            state += [args[k][j] for k in range(11, 16)] + [inv_mass[grain[j]]]
        out.append((*(args[k][m] for k in range(2, 11)), j < 0, *state))
    return sorted(out)


def test_interleaved_reorders_each_strip_and_keeps_its_contacts() -> None:
    args = call(np.random.default_rng(1))
    again = interleaved(args)
    for a, b in ((0, PER_STRIP), (PER_STRIP, 2 * PER_STRIP)):
        assert rows(again, a, b) == rows(args, a, b)
    assert not np.array_equal(again[0], args[0])
    assert shared(again) < shared(args)


def test_own_pairs_give_each_contact_its_grains_states() -> None:
    args = call(np.random.default_rng(2))
    count = args[0].shape[0]
    for slot in (np.arange(2 * count), np.random.default_rng(3).permutation(2 * count)):
        pairs = own_pairs(args, slot)
        assert rows(pairs, 0, count) == rows(args, 0, count)
        used = np.concatenate([pairs[0], pairs[1][pairs[1] >= 0]])
        assert np.unique(used).size == used.size  # no grain in two contacts
        assert shared(pairs) == 0.0
    cached = own_pairs(args, np.arange(2 * count) % (2 * CACHED))
    assert cached[0].max() < 2 * CACHED and cached[11].shape[0] <= 2 * CACHED
