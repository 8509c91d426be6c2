"""Tiny scenes and sweeps on disk, and one real Dask cluster (worker processes) per module."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from distributed import LocalCluster

from sandpic.sweep.plan import plan_sweep
from sandpic.sweep.spec import load_sweep
from sandpic.sweep.store import Store
from sandpic.sweep.task import compute

#: A 60 x 40 window, 1,200 grains: a run takes a fraction of a second.
TINY = """
seed = 3
[window]
width = 60
height = 40
init_height = 20
[initialization]
cell_width = [8, 20]
cell_height = [3, 8]
[segmentation]
semi_major = [8, 16]
"""

SWEEP = """
scene = "tiny.toml"
description = "friction against seed"
[grid]
"physics.friction" = [0.2, 0.9]
seed = [1, 2]
"""


@pytest.fixture
def sweep_file(tmp_path: Path) -> Path:
    """A 2 x 2 sweep over the tiny scene."""
    (tmp_path / "tiny.toml").write_text(TINY)
    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP)
    return path


@pytest.fixture(scope="module")
def scheduler() -> Iterator[str]:
    """Address of a real scheduler with two single-threaded worker processes."""
    with LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:
        yield cluster.scheduler_address


@pytest.fixture
def results(sweep_file: Path, tmp_path: Path) -> Store:
    """The 2 x 2 sweep with three runs stored and one failed."""
    plan = plan_sweep(load_sweep(sweep_file))
    store = Store(tmp_path / "results" / "sweep")
    store.write_plan(plan)
    for run in plan.runs[:3]:
        store.write_run(compute(str(run.scene.source), run.values, run.id))
    store.write_failure(plan.runs[3].id, "RuntimeError: boom")
    store.write_dataset()
    return store


#: Two palettes (a named one, and one of RGB lists) on two window widths.
PALETTE_SWEEP = """
scene = "tiny.toml"
[grid]
colours = ["sunset", [[255, 0, 0], [0, 128, 0], [0, 0, 255], [250, 250, 250]]]
"window.width" = [60, 80]
"""
HEX = "#ff0000/#008000/#0000ff/#fafafa"


@pytest.fixture
def palettes(tmp_path: Path) -> Store:
    """Every run of :data:`PALETTE_SWEEP` stored, and its dataset."""
    (tmp_path / "tiny.toml").write_text(TINY)
    (tmp_path / "palettes.toml").write_text(PALETTE_SWEEP)
    plan = plan_sweep(load_sweep(tmp_path / "palettes.toml"))
    store = Store(tmp_path / "results" / "palettes")
    store.write_plan(plan)
    for run in plan.runs:
        store.write_run(compute(str(run.scene.source), run.values, run.id))
    store.write_dataset()
    return store
