"""Repeated flips (sandpic.flip): the frame turned over, every pour from the last pile."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import xarray as xr
from PIL import Image

from sandpic.flip import turn_over
from sandpic.metrics import segregation
from sandpic.pipeline import Result, run_scene
from sandpic.scene import parse_scene, scene_tree
from sandpic.scene_file import load_scene
from sandpic.sweep.plan import run_id
from sandpic.sweep.store import Store
from sandpic.sweep.task import compute

#: 200 x 140 px, 12,000 grains: heightfield pours it in well under a second.
SMALL: dict[str, Any] = {
    "seed": 1,
    "window": {"width": 200, "height": 140, "init_height": 60},
    "initialization": {"cell_width": [20, 50], "cell_height": [4, 12]},
    "segmentation": {"semi_major": [20, 40]},
}
#: 40 x 30 px, 480 grains, for the body models.
TINY: dict[str, Any] = {
    "seed": 3,
    "window": {"width": 40, "height": 30, "init_height": 12},
    "initialization": {"cell_width": [8, 20], "cell_height": [3, 8]},
    "segmentation": {"semi_major": [8, 16]},
}


def _run(raw: dict[str, Any], **top: Any) -> Result:
    return run_scene(parse_scene({**raw, **top}))


def test_one_flip_is_the_scene_without_the_key() -> None:
    plain, one = parse_scene(SMALL), parse_scene({**SMALL, "flips": 1})
    assert "flips" not in scene_tree(plain) and "flips" not in scene_tree(one)
    assert run_id(plain) == run_id(one)
    assert run_id(parse_scene({**SMALL, "flips": 2})) != run_id(plain)
    a, b = run_scene(plain), run_scene(one)
    assert len(a.flips) == 1 and np.array_equal(a.picture, b.picture)


@pytest.mark.parametrize("flips", [0, -1, 1.5, "2"])
def test_a_bad_flip_count_is_refused_naming_the_key(flips: object) -> None:
    with pytest.raises(ValueError, match=r"^<scene>: flips: "):
        parse_scene({**SMALL, "flips": flips})


def test_turning_over_is_a_half_turn_in_the_frames_plane() -> None:
    scene = parse_scene(SMALL)
    first = run_scene(scene).flips[0]
    turned = turn_over(scene, first.grains, first.deposit)
    w, h = scene.window.width, scene.window.height
    assert np.array_equal(turned.x, w - first.deposit.x)
    assert np.array_equal(turned.y, h - first.deposit.y)
    assert turned.cls is first.grains.cls and turned.colour is first.grains.colour
    # the pile hangs from the old floor, its old surface now its underside
    assert turned.y.min() < 1.0 and turned.y.max() < h - first.deposit.surface.min() + 1.0
    back = turn_over(scene, turned, replace(first.deposit, x=turned.x, y=turned.y))
    assert np.allclose(back.x, first.deposit.x) and np.allclose(back.y, first.deposit.y)


def test_grains_are_conserved_over_ten_flips() -> None:
    result = _run(SMALL, flips=10)
    assert len(result.flips) == 10
    start = result.flips[0].grains
    w, h = SMALL["window"]["width"], SMALL["window"]["height"]
    for k, flip in enumerate(result.flips, start=1):
        d = flip.deposit
        assert len(d) == len(start), f"flip {k}"
        assert np.array_equal(flip.grains.cls, start.cls), f"flip {k}"
        assert np.array_equal(flip.grains.colour, start.colour), f"flip {k}"
        assert np.isfinite(d.x).all() and np.isfinite(d.y).all(), f"flip {k}"
        assert (d.x >= 0).all() and (d.x <= w).all() and (d.y <= h).all(), f"flip {k}"
        # every grain poured again: the pile sits on the floor, nothing left hanging
        assert (d.y > h - d.surface.max() - 2).all(), f"flip {k}"
    assert result.picture is result.flips[-1].picture


def test_a_flip_of_a_flip_is_deterministic() -> None:
    a, b = _run(SMALL, flips=3), _run(SMALL, flips=3)
    for fa, fb in zip(a.flips, b.flips, strict=True):
        assert fa.picture.tobytes() == fb.picture.tobytes()
        assert fa.deposit.x.tobytes() == fb.deposit.x.tobytes()
    other = _run({**SMALL, "seed": 2}, flips=3)
    assert other.picture.tobytes() != a.picture.tobytes()


def test_the_first_flip_of_several_is_the_single_flip() -> None:
    one, three = _run(SMALL), _run(SMALL, flips=3)
    assert np.array_equal(one.picture, three.flips[0].picture)
    assert not np.array_equal(three.flips[1].picture, three.flips[0].picture)


def test_colours_mix_more_with_each_flip() -> None:
    background = parse_scene(SMALL).rendering.background
    for seed in (1, 2):
        result = _run({**SMALL, "seed": seed}, flips=6)
        s = [segregation(f.picture, background) for f in result.flips]
        assert s[0] > s[1] > s[2] > s[5], (seed, s)
        assert s[5] < 0.6 * s[0], (seed, s)


@pytest.mark.parametrize("model", ["surface_flow", "full", "bcre", "three_layer"])
def test_every_model_pours_a_turned_pile(model: str) -> None:
    result = _run({**TINY, "physics": {"model": model}}, flips=2)
    w, h = TINY["window"]["width"], TINY["window"]["height"]
    for flip in result.flips:
        d = flip.deposit
        assert d.model == model and len(d) == len(result.flips[0].grains)
        assert (d.y > h / 2).all(), "every grain fell to the pile below"
        assert (d.x >= 0).all() and (d.x <= w).all()
    assert result.flips[1].picture.tobytes() != result.flips[0].picture.tobytes()


def test_render_writes_every_flips_picture(tmp_path: Path) -> None:
    scene = tmp_path / "scene.toml"
    scene.write_text(
        "seed = 1\n[window]\nwidth = 60\nheight = 40\ninit_height = 16\n"
        "[segmentation]\nsemi_major = [8, 16]\n"
    )
    out = tmp_path / "out.png"
    done = subprocess.run(
        [sys.executable, "-m", "sandpic", "render", str(scene), "-o", str(out), "--flips", "3"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    assert "3 flips" in done.stderr
    names = sorted(p.name for p in tmp_path.glob("*.png"))
    assert names == ["out-1.png", "out-2.png", "out-3.png", "out.png"]
    last, third = np.asarray(Image.open(out)), np.asarray(Image.open(tmp_path / "out-3.png"))
    assert np.array_equal(last, third)
    assert not np.array_equal(np.asarray(Image.open(tmp_path / "out-1.png")), third)
    bad = subprocess.run(
        [
            sys.executable,
            "-m",
            "sandpic",
            "render",
            str(scene),
            "-o",
            str(tmp_path / "b.png"),
            "--flips",
            "0",
        ],
        capture_output=True,
        text=True,
    )
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "flips" in bad.stderr
    assert not (tmp_path / "b.png").exists()


def test_a_run_file_keeps_every_flips_picture_and_surface(tmp_path: Path) -> None:
    scene = tmp_path / "scene.toml"
    scene.write_text(
        "seed = 1\nflips = 3\n[window]\nwidth = 60\nheight = 40\ninit_height = 16\n"
        "[segmentation]\nsemi_major = [8, 16]\n"
    )
    expected = run_id(load_scene(scene))
    ds = compute(str(scene), {}, expected)
    result = run_scene(load_scene(scene))
    assert ds.flip_image.dims == ("flip", "y", "x", "rgb") and ds.flip.values.tolist() == [1, 2, 3]
    for k, flip in enumerate(result.flips):
        assert np.array_equal(ds.flip_image.values[k], flip.picture)
        assert np.array_equal(ds.flip_surface.values[k], flip.deposit.surface)
    assert np.array_equal(ds.image.values, result.picture)
    assert np.array_equal(ds.grain_x.values, result.deposit.x)
    assert int(ds.steps) == sum(f.deposit.steps for f in result.flips)
    store = Store(tmp_path / "out")
    path = store.write_run(ds)
    with xr.open_dataset(path) as read:
        assert read.flip_image.attrs["long_name"].startswith("picture of the window after")
        assert np.array_equal(read.flip_image.values, ds.flip_image.values)
    one = tmp_path / "one.toml"
    one.write_text(scene.read_text().replace("flips = 3", "flips = 1"))
    plain = compute(str(one), {}, run_id(load_scene(one)))
    assert "flip_image" not in plain and "flip" not in plain.dims


def test_flips_is_a_sweep_axis_with_the_ids_of_its_scenes(tmp_path: Path) -> None:
    from sandpic.scene_file import resolve_scene
    from sandpic.sweep.plan import plan_sweep
    from sandpic.sweep.spec import load_sweep

    (tmp_path / "tiny.toml").write_text("[window]\nwidth = 40\nheight = 30\ninit_height = 12\n")
    (tmp_path / "s.toml").write_text('scene = "tiny.toml"\n[grid]\nflips = [1, 2, 4]\n')
    plan = plan_sweep(load_sweep(tmp_path / "s.toml"))
    assert [r.scene.flip_count for r in plan.runs] == [1, 2, 4]
    for run in plan.runs:
        assert run.id == run_id(resolve_scene(tmp_path / "tiny.toml", run.values))
        assert run.scene.params == scene_tree(run.scene)
    assert plan.runs[0].id == run_id(load_scene(tmp_path / "tiny.toml"))
    assert plan.runs[2].estimate > plan.runs[1].estimate > plan.runs[0].estimate
