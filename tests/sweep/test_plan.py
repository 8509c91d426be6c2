"""Run ids: pinned, independent of key order, sensitive to every resolved input; the cost
estimate follows the benchmark."""

from __future__ import annotations

import hashlib
import json
import re
import shutil
from pathlib import Path

import pytest

from benchmarks import bench_plan
from benchmarks.bench_physics import RESULTS
from sandpic.scene import SceneError, parse_scene, scene_tree
from sandpic.scene_file import resolve_scene
from sandpic.sweep.cost import estimate_seconds
from sandpic.sweep.plan import plan_sweep, run_id
from sandpic.sweep.spec import load_sweep
from sandpic.sweep.store import Store
from tests.sweep.conftest import TINY

ASSETS = Path(__file__).parents[2] / "sweeps" / "scenes" / "assets"


def ids(path: Path) -> list[str]:
    return [r.id for r in plan_sweep(load_sweep(path)).runs]


def test_golden_ids(sweep_file: Path) -> None:
    # Pinned: a change here means every stored run of every sweep would be redone.
    # Change them only with a change of the resolved parameters (a new default, say).
    # Grains start across their pixels (grains.jitter, a new key and a new physics): every
    # id changed (5d277db6900d5b7c, ... before it).
    assert ids(sweep_file) == [
        "d51de9a48ba65d5f",
        "3cdb242c9a35e94c",
        "a55fc1e5020a8804",
        "32b4bd7b465c8dfa",
    ]


def test_reordering_keys_changes_no_id(tmp_path: Path) -> None:
    (tmp_path / "tiny.toml").write_text(TINY)
    (tmp_path / "reordered.toml").write_text(  # TINY with its tables and keys reordered
        "seed = 3\n[segmentation]\nsemi_major = [8, 16]\n"
        "[initialization]\ncell_height = [3, 8]\ncell_width = [8, 20]\n"
        "[window]\ninit_height = 20\nheight = 40\nwidth = 60\n"
    )
    a = tmp_path / "a.toml"
    a.write_text('scene = "tiny.toml"\n[grid]\n"physics.friction" = [0.2, 0.9]\nseed = [1, 2]\n')
    b = tmp_path / "b.toml"
    b.write_text(
        'scene = "reordered.toml"\n[grid]\nseed = [1, 2]\n[grid.physics]\nfriction = [0.2, 0.9]\n'
    )
    assert sorted(ids(a)) == sorted(ids(b))
    # the same point reached through set or an axis has the same id
    c = tmp_path / "c.toml"
    c.write_text('scene = "tiny.toml"\n[set]\n"physics.friction" = 0.2\n[grid]\nseed = [1]\n')
    assert ids(c) == ids(a)[:1]


def test_ids_follow_the_resolved_parameters(tmp_path: Path) -> None:
    (tmp_path / "tiny.toml").write_text(TINY)
    s = tmp_path / "s.toml"
    s.write_text('scene = "tiny.toml"\n[grid]\nseed = [1, 2]\n"physics.model" = ["heightfield"]\n')
    first = ids(s)
    assert len(set(first)) == 2  # the seed is part of the id
    s.write_text('scene = "tiny.toml"\n[grid]\nseed = [1, 2]\n')
    assert ids(s) == first  # heightfield is the default: the same runs
    s.write_text('scene = "tiny.toml"\n[grid]\nseed = [1, 2]\n"physics.cycle" = [41]\n')
    assert not set(ids(s)) & set(first)  # any resolved parameter counts


def test_ids_hash_input_file_contents_not_names(tmp_path: Path) -> None:
    image = tmp_path / "picture.png"
    shutil.copy(ASSETS / "fig16-desert.png", image)
    scene = tmp_path / "tiny.toml"
    scene.write_text(TINY + '[rendering]\nbackground_image = "picture.png"\n')
    s = tmp_path / "s.toml"
    s.write_text('scene = "tiny.toml"\n[grid]\nseed = [1]\n')
    before = ids(s)
    moved = tmp_path / "elsewhere"
    moved.mkdir()
    shutil.copy(image, moved / "picture.png")
    scene.write_text(TINY + '[rendering]\nbackground_image = "elsewhere/picture.png"\n')
    assert ids(s) == before  # same bytes under another name: the same run
    shutil.copy(ASSETS / "fig15-source.png", moved / "picture.png")
    assert ids(s) != before  # other bytes: another run


def test_run_id_is_the_documented_hash(tmp_path: Path) -> None:
    """The recipe of docs/sweeps.md, followed here with hashlib: the first 16 lowercase hex digits
    of the SHA-256 of the resolved scene (defaults filled in, the seed included) as sorted
    compact JSON, with each input file replaced by the SHA-256 of its bytes."""
    image = tmp_path / "sky.png"
    shutil.copy(ASSETS / "fig16-desert.png", image)
    (tmp_path / "tiny.toml").write_text(TINY + '[rendering]\nbackground_image = "sky.png"\n')
    s = tmp_path / "s.toml"
    s.write_text('scene = "tiny.toml"\n[grid]\nseed = [11]\n')
    run = plan_sweep(load_sweep(s)).runs[0]
    image_digest = hashlib.sha256(image.read_bytes()).hexdigest()
    tree = scene_tree(
        run.scene, path=lambda p: {"sha256": hashlib.sha256(p.read_bytes()).hexdigest()}
    )
    assert tree["rendering"]["background_image"] == {"sha256": image_digest}
    assert tree["seed"] == 11 and tree["physics"]["friction"] == 0.4  # a default, filled in
    text = json.dumps(tree, sort_keys=True, separators=(",", ":"))
    assert re.fullmatch(r"[0-9a-f]{16}", run.id)
    assert run.id == hashlib.sha256(text.encode()).hexdigest()[:16]


def test_each_run_is_the_scene_resolved_alone(tmp_path: Path) -> None:
    # The plan reads each part of the scene once for the runs that share it; each run must
    # still be exactly its scene resolved on its own: axes on the window (which the regions
    # read too), the model (which sets physics defaults), an input file, a zip axis, seeds.
    shutil.copy(ASSETS / "fig16-desert.png", tmp_path / "sky.png")
    (tmp_path / "tiny.toml").write_text(TINY + '[rendering]\nbackground_image = "sky.png"\n')
    s = tmp_path / "s.toml"
    s.write_text(
        'scene = "tiny.toml"\n[set]\n"physics.restitution" = 0.3\n[grid]\n'
        '"window.width" = [60, 80]\n"physics.model" = ["heightfield", "three_layer"]\n'
        "seed = [1, 2]\n"
        '[zip.cells]\n"initialization.cell_width" = [[8, 20], [10, 30]]\n'
        '"initialization.cell_height" = [[3, 8], [4, 9]]\n'
    )
    sweep = load_sweep(s)
    plan = plan_sweep(sweep)
    assert len(plan.runs) == 16 and len({r.id for r in plan.runs}) == 16
    for run in plan.runs:
        alone = resolve_scene(sweep.scene, run.values)
        assert run.scene == alone
        assert run.scene.params == alone.params
        assert run.id == run_id(alone)
    widths = {r.values["window.width"]: r.scene.regions[0].x1 for r in plan.runs}
    assert widths == {60: 60, 80: 80}  # the default region spans each run's window


def test_a_bad_combination_names_its_run(tmp_path: Path) -> None:
    # each value is valid alone (against the base scene); together they are not
    (tmp_path / "tiny.toml").write_text(TINY)
    s = tmp_path / "s.toml"
    s.write_text(
        'scene = "tiny.toml"\n[grid]\n"window.height" = [40, 30]\n"window.init_height" = [20, 35]\n'
    )
    with pytest.raises(SceneError) as error:
        plan_sweep(load_sweep(s))
    assert str(error.value) == (
        f"{s}: run window.height=30, window.init_height=35: window.init_height: "
        "must be < window.height (30)"
    )


def test_a_100000_point_plan_is_whole_and_round_trips(tmp_path: Path) -> None:
    # the benchmark's sweep (benchmarks/bench_plan.py): five axes of ten values
    (tmp_path / "tiny.toml").write_text(bench_plan.TINY)
    (tmp_path / "sweep.toml").write_text(bench_plan.sweep_text())
    plan = plan_sweep(load_sweep(tmp_path / "sweep.toml"))
    assert len(plan.runs) == 100_000 and len({r.id for r in plan.runs}) == 100_000
    assert plan.runs[-1].index == (9, 9, 9, 9, 9)
    for run in (plan.runs[0], plan.runs[12_345], plan.runs[-1]):  # spot checks
        assert run.id == run_id(resolve_scene(plan.sweep.scene, run.values))
    store = Store(tmp_path / "out")
    store.write_plan(plan)
    doc = store.read_plan()
    assert [r["id"] for r in doc["runs"]] == [r.id for r in plan.runs]
    assert doc["runs"][777]["values"] == plan.runs[777].values


def test_estimates_follow_the_convergence_study() -> None:
    """The estimate's ratio between a setting of substeps and iterations and today's is
    within 1.25 of what the committed convergence study measured for numba ``full``."""
    study = json.loads((RESULTS / "convergence.json").read_text())
    rows = [r for r in study["rows"] if r["settings"]["physics.overlap_fix"] == 0.3]
    rows = [r for r in rows if r["settings"]["physics.slop"] == 0.05]
    today = next(r for r in rows if r["settings"]["physics.substeps"] == 1
                 and r["settings"]["physics.iterations"] == 10)  # fmt: skip

    def estimate(settings: dict[str, int]) -> float:
        physics = {"model": "full", "engine": "numba",
                   "substeps": settings["physics.substeps"],
                   "iterations": settings["physics.iterations"]}  # fmt: skip
        return estimate_seconds(parse_scene({"window": {"width": 250}, "physics": physics}))

    assert len(rows) >= 8
    for r in rows:
        measured = r["deposit_s"] / today["deposit_s"]
        estimated = estimate(r["settings"]) / estimate(today["settings"])
        assert 1 / 1.25 < estimated / measured < 1.25, (r["settings"], estimated, measured)
