"""``sweep plan``'s estimates hold against measured runs.

``benchmarks/results/estimates.json`` holds, for every shipped sweep, its cheapest, median
and dearest run by estimate, each computed alone on one thread on a quiet machine
(``benchmarks/bench_estimates.py``). Today's plan of each sweep must estimate its sample
within 1.25 times the sample's measured time: a change to the cost model, to a sweep or to
the physics' speed that breaks this fails here, until the sample is measured again. Two
sweeps miss it today (:data:`MISSES`); they may not get further off.
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

import pytest

from sandpic.sweep.plan import Plan, plan_sweep
from sandpic.sweep.spec import load_sweep

ROOT = Path(__file__).resolve().parents[2]
TABLE = json.loads((ROOT / "benchmarks" / "results" / "estimates.json").read_text())
SWEEPS = sorted(p.name for p in (ROOT / "sweeps").glob("*.toml"))
#: How far an estimate may be from the measured time, either way.
WITHIN = 1.25
#: The sweeps whose estimate misses today, and by how much (estimate over measured): the
#: study scene's ``full`` runs at 10 iterations cost less a grain than the other scenes' at
#: their height (0.65-0.71 of the cost model's fit to every body run, where the fig9 scenes'
#: are 0.8-1.3), and the cost model reads nothing that tells the scenes apart.
MISSES = {
    "models.toml": 1.30,
    "speed-vs-error-converged.toml": 1.29,
}


@cache
def plan(name: str) -> Plan:
    return plan_sweep(load_sweep(ROOT / "sweeps" / name))


def test_every_shipped_sweep_has_measured_runs() -> None:
    measured = {s for r in TABLE["runs"] for s in r["sweeps"]}
    assert measured == set(SWEEPS), "run benchmarks/bench_estimates.py for the sweeps added"


@pytest.mark.parametrize("name", SWEEPS)
def test_the_plan_estimates_its_sample_within_a_quarter(name: str) -> None:
    runs = {r.id: r for r in plan(name).runs}
    sample = [r for r in TABLE["runs"] if name in r["sweeps"]]
    missing = [r["id"] for r in sample if r["id"] not in runs]
    assert not missing, f"{name}: runs {missing} are no longer in the plan; measure again"
    estimate = sum(runs[r["id"]].estimate for r in sample)
    measured = sum(r["measured_s"] for r in sample)
    ratio = estimate / measured
    if name in MISSES:  # no further off than today (to 0.01)
        low, high = sorted((MISSES[name], 1.0))
        assert low - 0.01 <= ratio <= high + 0.01, f"{name}: {ratio:.2f}, was {MISSES[name]}"
    else:
        assert 1 / WITHIN <= ratio <= WITHIN, (
            f"{name}: estimated {estimate:.1f} s, measured {measured:.1f} s"
        )
