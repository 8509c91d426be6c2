"""The speed-against-error report on a small real sweep: the reference sits at its spread."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from benchmarks.bench_speed_error import analyse, write
from sandpic.metrics import MEASURES, errors
from sandpic.sweep.plan import plan_sweep
from sandpic.sweep.spec import load_sweep
from sandpic.sweep.store import Store
from sandpic.sweep.task import compute
from tests.sweep.conftest import TINY


def load(store: Store, run_id: str) -> xr.Dataset:
    with xr.open_dataset(store.run_path(run_id), engine="h5netcdf") as ds:
        return ds.load()


def test_report_of_a_small_study(tmp_path: Path) -> None:
    """``analyse`` on a real 2-variant x 3-seed study: each error, spread and ratio is the
    docstring's comparison of the stored runs (computed here with ``metrics.errors``),
    the times and speed-ups are the stored deposit times', the Pareto flags follow the
    reported numbers, and ``write`` leaves its three files."""
    (tmp_path / "tiny.toml").write_text(TINY)
    (tmp_path / "s.toml").write_text(
        'scene = "tiny.toml"\n[grid]\nseed = [1, 2, 3]\n'
        '[zip.variant]\n"physics.model" = ["bcre", "heightfield"]\n'
    )
    plan = plan_sweep(load_sweep(tmp_path / "s.toml"))
    store = Store(tmp_path / "out")
    store.write_plan(plan)
    for run in plan.runs:
        store.write_run(compute(str(run.scene.source), run.values, run.id))
    report = analyse(store)
    reference, fast = report["rows"]
    assert reference["variant"] == {"physics.model": "bcre"}
    assert fast["variant"] == {"physics.model": "heightfield"}
    # each variant's error on each measure is its runs against the reference's runs of the
    # other seeds, and the spread the reference's runs against each other: computed here
    runs = {(r.values["physics.model"], r.values["seed"]): load(store, r.id) for r in plan.runs}

    def mean_error(model: str, measure: str) -> float:
        pairs = [(s, t) for s in (1, 2, 3) for t in (1, 2, 3) if s != t]
        return float(np.mean([errors(runs[model, s], runs["bcre", t])[measure] for s, t in pairs]))

    for measure in MEASURES:
        cell = fast["by_kind"][0][measure]
        error, spread = mean_error("heightfield", measure), mean_error("bcre", measure)
        assert cell["error"] == pytest.approx(error) and cell["spread"] == pytest.approx(spread)
        assert cell["ratio"] == (pytest.approx(error / spread) if spread > 0 else None)
    # times are the runs' stored deposit times (never compared: speed is not a test's)
    for row, model in ((reference, "bcre"), (fast, "heightfield")):
        times = [float(runs[model, s].deposit_time) for s in (1, 2, 3)]
        assert row["deposit_s"] == pytest.approx(np.mean(times))
        assert row["speedup"] == pytest.approx(reference["deposit_s"] / row["deposit_s"])
    # the front is the rows no other row is both as fast as and as close as, one of them better
    points = [(r["deposit_s"], r["mean_ratio"]) for r in report["rows"]]
    for row, (t, e) in zip(report["rows"], points, strict=True):
        beaten = any(t2 <= t and e2 <= e and (t2, e2) != (t, e) for t2, e2 in points)
        assert row["pareto"] == (not beaten)
    write(report, tmp_path / "report")
    for name in ("speed_error.json", "speed_error.md", "speed_error.png"):
        assert (tmp_path / "report" / name).stat().st_size > 100


def test_an_added_sweep_is_read_against_the_first_ones_reference(tmp_path: Path) -> None:
    """The variants of a second sweep on the same seeds follow the first one's, numbered
    on, each compared with the first sweep's reference runs of the other seeds."""
    (tmp_path / "tiny.toml").write_text(TINY)
    stores = []
    for name, models in (("a", '["bcre"]'), ("b", '["heightfield"]')):
        (tmp_path / f"{name}.toml").write_text(
            'scene = "tiny.toml"\n[grid]\nseed = [1, 2]\n'
            f'[zip.variant]\n"physics.model" = {models}\n'
        )
        plan = plan_sweep(load_sweep(tmp_path / f"{name}.toml"))
        store = Store(tmp_path / name)
        store.write_plan(plan)
        for run in plan.runs:
            store.write_run(compute(str(run.scene.source), run.values, run.id))
        stores.append((store, plan))
    report = analyse(stores[0][0], added=[stores[1][0]])
    assert [r["index"] for r in report["rows"]] == [0, 1]
    assert report["rows"][1]["variant"] == {"physics.model": "heightfield"}
    (ref_store, ref_plan), (other, other_plan) = stores
    ref = [load(ref_store, r.id) for r in ref_plan.runs]
    mine = [load(other, r.id) for r in other_plan.runs]
    for m in MEASURES:
        expected = np.mean([errors(mine[0], ref[1])[m], errors(mine[1], ref[0])[m]])
        assert report["rows"][1]["by_kind"][0][m]["error"] == pytest.approx(expected)
