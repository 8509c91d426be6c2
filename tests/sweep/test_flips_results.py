"""Runs of several flips in the results commands: browse, show (pictures and animation
through the flips) and the catalog (a row of flips on the run page)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from PIL import Image

from sandpic.sweep.plan import Plan, plan_sweep
from sandpic.sweep.spec import load_sweep
from sandpic.sweep.store import Store
from sandpic.sweep.task import compute
from tests.helpers import sandpic
from tests.sweep.conftest import TINY


def _stored(tmp_path: Path, name: str, extra: str = "") -> tuple[Store, Plan]:
    (tmp_path / "tiny.toml").write_text(TINY)
    sweep = tmp_path / f"{name}.toml"
    sweep.write_text(f'scene = "tiny.toml"\n[grid]\nflips = [1, 3]\n{extra}')
    plan = plan_sweep(load_sweep(sweep))
    store = Store(tmp_path / "results" / name)
    store.write_plan(plan)
    for run in plan.runs:
        store.write_run(compute(str(run.scene.source), run.values, run.id))
    store.write_dataset()
    return store, plan


@pytest.fixture
def framed(tmp_path: Path) -> tuple[Store, Plan]:
    """flips 1 and 3 of the tiny scene, formation recorded every cycle."""
    return _stored(
        tmp_path, "framed", '[set]\n"rendering.frame_cycles" = 2\n"physics.release_rate" = 16\n'
    )


def test_browse_has_flips_as_a_column(framed: tuple[Store, Plan], tmp_path: Path) -> None:
    store, plan = framed
    done = sandpic("browse", store.root, "--where", "flips=3", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0].split()[:2] == ["id", "flips"] and lines[-1] == "1 run"
    assert lines[1].split()[:2] == [plan.runs[1].id, "3"]


def test_show_writes_every_flips_picture_and_animates_through_them(
    framed: tuple[Store, Plan], tmp_path: Path
) -> None:
    store, plan = framed
    run = plan.runs[1]
    done = sandpic(
        "show",
        run.id,
        "-o",
        "p.png",
        "--animation",
        "a.gif",
        "--results",
        store.root,
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    with xr.open_dataset(store.run_path(run.id), engine="h5netcdf") as ds:
        ds.load()
    assert ds.sizes["flip"] == 3 and set(ds.frame_flip.values.tolist()) == {1, 2, 3}
    for k in range(3):
        written = np.asarray(Image.open(tmp_path / f"p-{k + 1}.png").convert("RGB"))
        assert np.array_equal(written, ds.flip_image.values[k])
    assert np.array_equal(
        np.asarray(Image.open(tmp_path / "p.png").convert("RGB")), ds.image.values
    )
    assert "3 flips: p-1.png ... p-3.png" in done.stderr
    # each flip's frames, then its picture
    shots = sum(int((ds.frame_flip.values == k + 1).sum()) + 1 for k in range(3))
    assert f"a.gif: animation of {shots} frames" in done.stderr
    assert "each flip's picture held 2 s" in done.stderr
    with Image.open(tmp_path / "a.gif") as animation:
        assert animation.n_frames == shots
        first_end = int((ds.frame_flip.values == 1).sum())
        animation.seek(first_end)
        assert np.array_equal(np.asarray(animation.convert("RGB")), ds.flip_image.values[0])
        animation.seek(shots - 1)
        assert np.array_equal(np.asarray(animation.convert("RGB")), ds.flip_image.values[2])
    single = sandpic("show", plan.runs[0].id, "-o", "s.png", "--results", store.root, cwd=tmp_path)
    assert single.returncode == 0 and "flips" not in single.stderr
    assert not (tmp_path / "s-1.png").exists()


def test_show_animates_the_flips_of_a_run_without_frames(tmp_path: Path) -> None:
    store, plan = _stored(tmp_path, "plain")
    done = sandpic(
        "show",
        plan.runs[1].id,
        "-o",
        "p.png",
        "--animation",
        "a.webp",
        "--results",
        store.root,
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    with Image.open(tmp_path / "a.webp") as animation:
        assert animation.n_frames == 3
    refused = sandpic(
        "show",
        plan.runs[0].id,
        "-o",
        "q.png",
        "--animation",
        "b.gif",
        "--results",
        store.root,
        cwd=tmp_path,
    )
    assert refused.returncode == 2 and "no frames recorded" in refused.stderr


def test_the_catalog_shows_a_row_of_flips(framed: tuple[Store, Plan], tmp_path: Path) -> None:
    store, plan = framed
    out = tmp_path / "catalog"
    done = sandpic("catalog", store.root, "-o", out, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    one, three = plan.runs
    page = (out / "runs" / f"{three.id}.html").read_text()
    assert "<h2>Flips</h2>" in page and "turned over 3 times" in page
    shown = re.findall(r'<img src="\.\./pictures/(\w+-flip-\d)\.png"', page)
    assert shown == [f"{three.id}-flip-{k}" for k in (1, 2, 3)]
    with xr.open_dataset(store.run_path(three.id), engine="h5netcdf") as ds:
        pictures = ds.flip_image.values
    for k in range(3):
        written = Image.open(out / "pictures" / f"{three.id}-flip-{k + 1}.png").convert("RGB")
        assert np.array_equal(np.asarray(written), pictures[k])
    assert "<h2>Flips</h2>" not in (out / "runs" / f"{one.id}.html").read_text()
    assert not list((out / "pictures").glob(f"{one.id}-flip-*"))


def test_compare_takes_a_flip_of_each_run(framed: tuple[Store, Plan], tmp_path: Path) -> None:
    store, plan = framed
    one, three = plan.runs
    done = sandpic(
        "compare",
        one.id,
        three.id,
        "-o",
        "c",
        "--flip",
        "1",
        "--json",
        "--results",
        store.root,
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert report["labels"]["b"].startswith(f"B  run {three.id}, flip 1")
    with xr.open_dataset(store.run_path(three.id), engine="h5netcdf") as ds:
        first, last = ds.flip_image.values[0], ds.image.values
    with xr.open_dataset(store.run_path(one.id), engine="h5netcdf") as ds:
        alone = ds.image.values
    # flip 1 of the three-flip run is the one-flip run: the same seed, the same first pour
    assert np.array_equal(first, alone) and report["pixels"]["differing_fraction"] == 0.0
    default = sandpic(
        "compare", one.id, three.id, "-o", "d", "--json", "--results", store.root, cwd=tmp_path
    )
    assert default.returncode == 0, default.stderr
    assert json.loads(default.stdout)["pixels"]["differing_fraction"] > 0.0
    assert not np.array_equal(first, last)
    bad = sandpic(
        "compare",
        one.id,
        three.id,
        "-o",
        "e",
        "--flip",
        "2",
        "--results",
        store.root,
        cwd=tmp_path,
    )
    assert (
        bad.returncode == 2 and bad.stderr == f"sandpic: error: --flip 2: run {one.id} has 1 flip\n"
    )
    assert not (tmp_path / "e").exists()
