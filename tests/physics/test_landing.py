"""Flights bounce off the side walls and enter the solver clear of the grains there and of
each other."""

from __future__ import annotations

import numpy as np

from sandpic.physics.bodies import ENTRY_OVERLAP, clear_of
from sandpic.physics.release import Flights


def overlaps(x, y, r) -> float:
    """Largest overlap of any pair, as a fraction of the touching distance."""
    d = np.hypot(x[:, None] - x[None, :], y[:, None] - y[None, :])
    touching = r[:, None] + r[None, :]
    np.fill_diagonal(d, np.inf)
    return float((1.0 - d / touching).max())


def test_overlapping_entries_are_lifted_straight_up_onto_each_other_and_the_pile() -> None:
    rng = np.random.default_rng(4)
    sx, sy, sr = np.arange(0.5, 20.0), np.full(20, 99.5), np.full(20, 0.5)  # a row at rest
    x = rng.uniform(2.0, 18.0, 60)
    y = rng.uniform(97.0, 99.5, 60)  # 60 grains in a 16 x 2.5 px band: deep inside each other
    r = rng.choice([0.25, 0.5], 60)
    lifted = clear_of(x, y, r, sx, sy, sr)
    assert (lifted <= y).all() and (lifted < y).any()
    assert overlaps(np.r_[x, sx], np.r_[lifted, sy], np.r_[r, sr]) <= ENTRY_OVERLAP + 1e-9
    assert overlaps(np.r_[x, sx], np.r_[y, sy], np.r_[r, sr]) > 0.5  # they did overlap


def test_grains_that_fit_are_left_where_they_are() -> None:
    x, y, r = np.array([1.0, 3.0]), np.array([50.0, 50.0]), np.array([0.5, 0.5])
    assert clear_of(x, y, r, np.array([1.0]), np.array([60.0]), np.array([0.5])).tolist() == [
        50.0,
        50.0,
    ]


def test_a_lift_never_leaves_the_window() -> None:
    x, y, r = np.zeros(30) + 5.0, np.full(30, 3.0), np.full(30, 0.5)  # 30 in one place
    assert clear_of(x, y, r, np.zeros(0), np.zeros(0), np.zeros(0)).min() >= 0.5


def test_a_stream_thrown_at_a_wall_bounces_off_it_spread_out() -> None:
    """Grains thrown past the right wall come back by the restitution's share of how far
    past they would be, moving away from it: not held in one line at the wall."""
    flights = Flights(
        gravity=0.01, terminal=0.3, width=50, restitution=0.1, radius=np.full(40, 0.5)
    )
    n = 40
    vx = np.linspace(0.1, 0.3, n)
    flights.launch(np.arange(n), np.full(n, 30.0), np.zeros(n), vx, 0)
    x, _, _, bounced_vx = flights.at(400)
    free = 30.0 + 400 * vx
    assert np.allclose(x, 49.5 - 0.1 * (free - 49.5))
    assert (bounced_vx < 0).all() and np.unique(x.round(6)).size == n
