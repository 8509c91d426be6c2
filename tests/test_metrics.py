"""Errors against a reference: zero for the same run, growing with what changes."""

from __future__ import annotations

from pathlib import Path

import pytest
import xarray as xr

from sandpic.metrics import MEASURES, errors, slope_angle, spread
from sandpic.sweep.plan import plan_sweep
from sandpic.sweep.spec import load_sweep
from sandpic.sweep.task import compute
from tests.sweep.conftest import TINY


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[tuple[float, int], xr.Dataset]:
    """Tiny heightfield runs by (friction, seed)."""
    folder: Path = tmp_path_factory.mktemp("metrics")
    (folder / "tiny.toml").write_text(TINY.replace("width = 60", "width = 120"))
    (folder / "s.toml").write_text(
        'scene = "tiny.toml"\n[grid]\n"physics.friction" = [0.3, 1.2]\nseed = [1, 2, 3]\n'
    )
    plan = plan_sweep(load_sweep(folder / "s.toml"))
    return {
        (r.values["physics.friction"], r.values["seed"]): compute(
            str(r.scene.source), r.values, r.id
        )
        for r in plan.runs
    }


def test_a_run_against_itself_is_exact(runs: dict) -> None:
    run = runs[(0.3, 1)]
    assert errors(run, run) == dict.fromkeys(MEASURES, 0.0)


def test_errors_grow_with_what_changes(runs: dict) -> None:
    same_physics = errors(runs[(0.3, 2)], runs[(0.3, 1)])  # another seed only
    other_physics = errors(runs[(1.2, 1)], runs[(0.3, 1)])
    assert all(0 <= v for v in same_physics.values()) and same_physics["picture"] > 0
    # a steeper repose angle: a rougher, steeper surface, further from the reference
    assert other_physics["slope"] > same_physics["slope"]
    assert other_physics["profile"] > same_physics["profile"]
    assert slope_angle(runs[(1.2, 1)].surface.values) > slope_angle(runs[(0.3, 1)].surface.values)


def test_spread_of_an_ensemble(runs: dict) -> None:
    ensemble = [runs[(0.3, s)] for s in (1, 2, 3)]
    s = spread(ensemble)
    assert set(s) == set(MEASURES)
    assert all(0 <= v["mean"] <= v["max"] for v in s.values())
    assert s["picture"]["mean"] > 0  # seeds differ
    with pytest.raises(ValueError, match="at least two"):
        spread(ensemble[:1])
