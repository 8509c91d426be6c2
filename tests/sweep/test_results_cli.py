"""``sandpic browse``, ``show`` and ``compare`` through real subprocesses."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import xarray as xr
from PIL import Image

from sandpic.sweep.plan import plan_sweep
from sandpic.sweep.spec import load_sweep
from sandpic.sweep.store import Store
from sandpic.sweep.task import compute
from tests.helpers import sandpic


def ids(store: Store) -> list[str]:
    return [r["id"] for r in store.read_plan()["runs"]]


def test_browse_table_json_filters(results: Store, tmp_path: Path) -> None:
    done = sandpic("browse", results.root, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0].split()[:3] == ["id", "physics.friction", "seed"] and lines[-1] == "4 runs"
    assert "RuntimeError: boom" in done.stdout
    done = sandpic(
        "browse",
        results.dataset,
        "--where",
        "physics.friction=0.9",
        "--where",
        "status=done",
        "--sort",
        "seed",
        "--reverse",
        "--json",
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    rows = json.loads(done.stdout)
    assert [(r["physics.friction"], r["seed"]) for r in rows] == [(0.9, 1)]
    bad = sandpic("browse", results.root, "--where", "nope=1", cwd=tmp_path)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "unknown key" in bad.stderr


def test_show_exports_picture_summary_and_provenance(results: Store, tmp_path: Path) -> None:
    run_id = ids(results)[0]
    out = tmp_path / "pic.png"
    done = sandpic("show", run_id[:8], "-o", out, "--results", results.root, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    stored = xr.open_dataset(results.run_path(run_id), engine="h5netcdf")
    assert np.array_equal(np.asarray(Image.open(out)), stored.image.values)
    info = json.loads(out.with_suffix(".json").read_text())
    assert info["id"] == run_id and info["grains"]["count"] == 1200
    assert sum(info["grains"]["by_class"].values()) == 1200
    assert info["provenance"]["params"]["physics"]["friction"] == 0.2
    assert info["provenance"]["git_commit"]
    # the default place to look is ./results
    assert sandpic("show", run_id, "-o", "again.png", cwd=results.root.parents[1]).returncode == 0


def test_compare_writes_pictures_profiles_and_report(results: Store, tmp_path: Path) -> None:
    a, b = ids(results)[0], ids(results)[2]  # friction 0.2 and 0.9, seed 1
    out = tmp_path / "cmp"
    done = sandpic("compare", a, b, "-o", out, "--results", results.root, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "physics.friction: 0.2 -> 0.9" in done.stdout
    report = json.loads((out / "report.json").read_text())
    assert set(report["parameters"]) == {"physics.friction"}
    assert report["profiles"]["relative_l1"] > 0 and 0 < report["pixels"]["differing_fraction"] < 1
    side = np.asarray(Image.open(out / "side-by-side.png"))
    assert side.shape == (40, 2 * 60 + 8, 3)
    assert np.asarray(Image.open(out / "difference.png")).shape == (40, 60, 3)
    assert (out / "profiles.png").stat().st_size > 1000
    same = sandpic(
        "compare", a, a, "-o", tmp_path / "same", "--results", results.root, cwd=tmp_path
    )
    assert same.returncode == 0
    assert json.loads((tmp_path / "same" / "report.json").read_text())["pixels"] == {
        "differing_fraction": 0.0
    }


def test_unknown_and_unreadable_inputs_exit_2(results: Store, tmp_path: Path) -> None:
    for args in (
        ("show", "ffffffff", "-o", "x.png", "--results", results.root),
        ("show", "zz", "-o", "x.png", "--results", results.root),
        ("compare", ids(results)[0], "ffff", "-o", "c", "--results", results.root),
        ("browse", tmp_path / "nothing-here"),
        ("show", ids(results)[0], "-o", "x.png", "--results", tmp_path / "nothing-here"),
    ):
        done = sandpic(*args, cwd=tmp_path)
        assert done.returncode == 2, args
        assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
    assert not (tmp_path / "x.png").exists() and not (tmp_path / "c").exists()


def test_show_animation_writes_every_frame(
    sweep_file: Path, results: Store, tmp_path: Path
) -> None:
    sweep_file.write_text(
        sweep_file.read_text() + '[set]\n"rendering.frame_cycles" = 1\n"physics.release_rate" = 8\n'
    )
    plan = plan_sweep(load_sweep(sweep_file))
    store = Store(tmp_path / "framed")
    store.write_plan(plan)
    run = plan.runs[0]
    store.write_run(compute(str(run.scene.source), run.values, run.id))
    frames = xr.open_dataset(store.run_path(run.id), engine="h5netcdf").frames.values
    for name in ("a.gif", "a.webp"):
        done = sandpic(
            "show",
            run.id,
            "-o",
            "p.png",
            "--animation",
            name,
            "--results",
            store.root,
            cwd=tmp_path,
        )
        assert done.returncode == 0, done.stderr
        with Image.open(tmp_path / name) as animation:
            assert animation.n_frames == frames.shape[0] >= 3
            assert animation.size == (60, 40)
    plain = sandpic(
        "show",
        ids(results)[0],
        "-o",
        "q.png",
        "--animation",
        "b.gif",
        "--results",
        results.root,
        cwd=tmp_path,
    )
    assert plain.returncode == 2 and "no frames recorded" in plain.stderr
    assert not (tmp_path / "b.gif").exists() and not (tmp_path / "q.png").exists()
