"""The speed-against-error report on a small real sweep: the reference sits at its spread."""

from __future__ import annotations

from pathlib import Path

from benchmarks.bench_speed_error import analyse, write
from sandpic.sweep.plan import plan_sweep
from sandpic.sweep.spec import load_sweep
from sandpic.sweep.store import Store
from sandpic.sweep.task import compute
from tests.sweep.conftest import TINY


def test_report_of_a_small_study(tmp_path: Path) -> None:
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
    # the reference compared with its other seeds is exactly its own spread
    assert all(c["ratio"] in (None, 1.0) for k in reference["by_kind"].values() for c in k.values())
    assert reference["speedup"] == 1.0 and fast["speedup"] > 1.0
    assert fast["pareto"]  # the fastest is always on the front
    write(report, tmp_path / "report")
    for name in ("speed_error.json", "speed_error.md", "speed_error.png"):
        assert (tmp_path / "report" / name).stat().st_size > 100
