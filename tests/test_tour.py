"""``docs/tour.ipynb`` run top to bottom in a real Jupyter kernel (nbclient, ipykernel), in
a folder of its own: every cell runs without an error, each shows what it should, and the
notebook is kept in git with its outputs stripped. Its wall time is printed."""

from __future__ import annotations

import time
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

TOUR = Path(__file__).parents[1] / "docs" / "tour.ipynb"


def test_the_tour_is_stored_without_outputs() -> None:
    nb = nbformat.read(TOUR, as_version=4)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, cell.source[:60]


def test_the_tour_runs_top_to_bottom(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    nb = nbformat.read(TOUR, as_version=4)
    client = NotebookClient(
        nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    )
    start = time.perf_counter()
    client.execute()  # raises CellExecutionError at the first cell that fails
    wall = time.perf_counter() - start
    with capsys.disabled():
        print(f"\ndocs/tour.ipynb: {len(nb.cells)} cells run in {wall:.1f} s")
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert all(c.execution_count for c in code)
    shown = {c.source.splitlines()[0]: [o.get("data", {}) for o in c.outputs] for c in code}
    plan = next(v for k, v in shown.items() if k.startswith("plan = "))
    assert "<table>" in plan[0]["text/html"] and "6 runs" in plan[0]["text/html"]
    ran = next(c for c in code if c.source.startswith("ds = sandpic.run_sweep"))
    text = "".join(o.get("text", "") for o in ran.outputs if o.output_type == "stream")
    assert "6/6" in text and "run/s" in text  # tqdm's bar, in a kernel
    assert "6 of 6 runs already stored; 0 to run" in text  # the second call resumed
    grid = shown["ds.sandpic"][0]["text/html"]
    assert grid.count("<img") == 6 and "6 done" in grid
    pictures = [c for c in code if any("image/png" in o.get("data", {}) for o in c.outputs)]
    assert len(pictures) == 6  # picture, sheet, metric, the three studies (compare: HTML)
    assert (tmp_path / "results" / "tour" / "sweep.h5").is_file()
    assert (tmp_path / "catalog" / "tour" / "index.html").is_file()
