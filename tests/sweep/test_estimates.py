"""``sweep plan``'s estimates hold against measured runs.

``benchmarks/results/estimates.json`` holds, for every shipped sweep, its cheapest, median
and dearest run by estimate, each computed alone on one thread on a quiet machine
(``benchmarks/bench_estimates.py``). Today's plan of each sweep must estimate its sample
within 1.25 times the sample's measured time: a change to the cost model, to a sweep or to
the physics' speed that breaks this fails here, until the sample is measured again. So
must the reference's runs on fig14 at the README's sizes, in no shipped sweep.
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

import pytest

from sandpic.scene_file import resolve_scene
from sandpic.sweep.cost import estimate_seconds
from sandpic.sweep.plan import Plan, plan_sweep
from sandpic.sweep.spec import load_sweep

ROOT = Path(__file__).resolve().parents[2]
TABLE = json.loads((ROOT / "benchmarks" / "results" / "estimates.json").read_text())
SWEEPS = sorted(p.name for p in (ROOT / "sweeps").glob("*.toml"))
#: How far an estimate may be from the measured time, either way.
WITHIN = 1.25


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
    assert 1 / WITHIN <= ratio <= WITHIN, (
        f"{name}: estimated {estimate:.1f} s, measured {measured:.1f} s"
    )


def test_the_reference_at_fig14s_sizes_is_estimated_within_a_quarter() -> None:
    """Numba ``full`` on fig14 at 400 px, 600 px and full size, in no shipped sweep
    (``bench_estimates.py --large``): the plan's estimate of each within 1.25 of its time."""
    large = TABLE["large"]
    assert {r["width"] for r in large} == {400, 600, 1000}
    for r in large:
        scene = resolve_scene(ROOT / "sweeps" / "scenes" / Path(r["scene"]).name, r["values"])
        ratio = estimate_seconds(scene) / r["sample_day_s"]  # its time, at the sample's speed
        assert 1 / WITHIN <= ratio <= WITHIN, f"{r['width']} px: {ratio:.2f}"
