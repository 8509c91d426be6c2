"""``sandpic browse``, ``show`` and ``compare`` through real subprocesses."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from PIL import Image

from sandpic.grains import Layer
from sandpic.pipeline import run_scene
from sandpic.sweep.plan import plan_sweep
from sandpic.sweep.spec import load_sweep
from sandpic.sweep.store import Store
from sandpic.sweep.task import compute
from tests.helpers import assert_bad_input, sandpic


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


def test_show_exports_picture_summary_and_provenance(
    sweep_file: Path, results: Store, tmp_path: Path
) -> None:
    """``show`` by an id prefix writes the stored picture and a sidecar whose grain counts
    by class, colour and layer are those of the run's own grains (the scene run again
    here), its parameters and its commit; ./results is where it looks by default."""
    run_id = ids(results)[0]
    out = tmp_path / "pic.png"
    done = sandpic("show", run_id[:8], "-o", out, "--results", results.root, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    stored = xr.open_dataset(results.run_path(run_id), engine="h5netcdf")
    assert np.array_equal(np.asarray(Image.open(out)), stored.image.values)
    info = json.loads(out.with_suffix(".json").read_text())
    assert info["id"] == run_id and info["grains"]["count"] == 1200
    run = plan_sweep(load_sweep(sweep_file)).runs[0]
    assert run.id == run_id
    again = run_scene(run.scene)
    for name, labels, values in (
        ("by_class", "S", again.grains.cls),
        ("by_colour", "C", again.grains.colour),
    ):
        assert info["grains"][name] == {
            f"{labels}{k + 1}": int((values == k).sum()) for k in range(4)
        }
    layers = {layer.name.lower(): int((again.deposit.layer == layer).sum()) for layer in Layer}
    assert info["grains"]["by_layer"] == layers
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
    with xr.open_dataset(store.run_path(run.id), engine="h5netcdf") as ds:
        frames, picture = ds.frames.values, ds.image.values
    assert not np.array_equal(frames[-1], picture)  # the picture fills the pile's holes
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
        shots = frames.shape[0] + 1  # the recorded frames, then the picture
        assert (
            f"  {name}: animation of {shots} frames, 100 ms each, ending on the picture "
            "(held 2 s)\n" in done.stderr
        )
        with Image.open(tmp_path / name) as animation:
            assert animation.n_frames == shots >= 4
            assert animation.size == (60, 40)
            animation.seek(0)
            assert np.array_equal(np.asarray(animation.convert("RGB")), frames[0])
            animation.seek(shots - 1)  # every colour kept, GIF and WebP alike
            assert np.array_equal(np.asarray(animation.convert("RGB")), picture)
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


def test_catalog_output_problems_exit_2(results: Store, tmp_path: Path) -> None:
    """``catalog -o``: a file, a folder inside the results folder (reading never writes
    there), and a folder nothing can create (under a regular file: the tests run as root,
    for whom no permission bit makes a folder read-only) each exit 2 with one line; the
    file is left as it was and nothing is made in the results folder."""
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder\n")
    before = sorted(p.relative_to(results.root) for p in results.root.rglob("*"))
    for out, message in (
        (blocker, f"{blocker}: -o: is not a folder"),
        (results.root / "catalog", "-o: must be outside the results folder"),
        (blocker / "catalog", "cannot write output: "),
    ):
        assert_bad_input(sandpic("catalog", results.root, "-o", out, cwd=tmp_path), message)
    assert blocker.read_text() == "not a folder\n"
    assert sorted(p.relative_to(results.root) for p in results.root.rglob("*")) == before


def test_compare_output_problems_exit_2(results: Store, tmp_path: Path) -> None:
    """``compare -o``: the same three problems as the catalog's, the same answers."""
    a, b = ids(results)[:2]
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder\n")
    before = sorted(p.relative_to(results.root) for p in results.root.rglob("*"))
    for out, message in (
        (blocker, f"{blocker}: -o: is not a folder"),
        (results.root / "cmp", "-o: must be outside the results folder"),
        (blocker / "cmp", "cannot write output: "),
    ):
        done = sandpic("compare", a, b, "-o", out, "--results", results.root, cwd=tmp_path)
        assert_bad_input(done, message)
    assert blocker.read_text() == "not a folder\n"
    assert sorted(p.relative_to(results.root) for p in results.root.rglob("*")) == before


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--frame-ms", "0"], "--frame-ms: must be >= 1, got 0"),
        (["--frame-ms", "-40"], "--frame-ms: must be >= 1, got -40"),
        (["--animation", "a.mp4"], "a.mp4: --animation must be a .gif or .webp file"),
        (["--animation", "a"], "a: --animation must be a .gif or .webp file"),
    ],
)
def test_show_flags_exit_2_and_write_nothing(
    results: Store, tmp_path: Path, args: list[str], message: str
) -> None:
    """``show``'s checks of ``--frame-ms`` and of the animation's suffix, made before the
    run is read: exit 2, one line, neither picture nor sidecar written."""
    run_id = ids(results)[0]
    done = sandpic("show", run_id, "-o", "p.png", *args, "--results", results.root, cwd=tmp_path)
    assert_bad_input(done, message)
    assert not list(tmp_path.glob("p.*")) and not list(tmp_path.glob("a*"))


def test_show_output_problems_exit_2(results: Store, tmp_path: Path) -> None:
    """``show -o`` not a PNG, or in a folder nothing can create: exit 2, one line."""
    run_id = ids(results)[0]
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder\n")
    for out, message in (
        (tmp_path / "p.jpg", "p.jpg: output must be a .png file"),
        (blocker / "p.png", "cannot write output: "),
    ):
        done = sandpic("show", run_id, "-o", out, "--results", results.root, cwd=tmp_path)
        assert_bad_input(done, message)
    assert not list(tmp_path.glob("p.*")) and blocker.read_text() == "not a folder\n"


def test_show_refuses_another_runs_file_under_this_id(results: Store, tmp_path: Path) -> None:
    """A whole run file at another run's place (its ``run_id`` is not the one its name
    says) is not shown as that run: exit 2, one line, nothing written."""
    done_ids = ids(results)
    shutil.copy(results.run_path(done_ids[0]), results.run_path(done_ids[3]))  # the failed one
    done = sandpic("show", done_ids[3], "-o", "p.png", "--results", results.root, cwd=tmp_path)
    assert_bad_input(done, f"not a whole run file of run {done_ids[3]}")
    assert not list(tmp_path.glob("p.*"))


#: What only a simulation needs: commands that read results must not import it.
SIMULATION = ("pymunk", "numba", "sandpic.pipeline", "sandpic.initialize", "sandpic.segment")
#: The physics registry (model and engine descriptors) is all that reading a scene loads.
REGISTRY = {"sandpic.physics", "sandpic.physics.engines", "sandpic.physics.model"}


@pytest.mark.parametrize(
    "command",
    [
        ("browse", "{results}", "--sort", "wall_time"),
        ("sweep", "status", "{results}"),
        ("sweep", "plan", "{sweep}"),
        ("show", "{run}", "-o", "{tmp}/run.png", "--results", "{results}"),
        ("catalog", "{results}", "-o", "{tmp}/catalog"),
    ],
)
def test_commands_that_do_not_simulate_import_no_physics(
    command: tuple[str, ...], results: Store, sweep_file: Path, tmp_path: Path
) -> None:
    names = {
        "results": results.root,
        "sweep": sweep_file,
        "run": ids(results)[0],
        "tmp": tmp_path,
    }
    argv = [part.format(**names) for part in command]
    script = (
        "import json, sys\n"
        "from sandpic.cli.main import main\n"
        f"status = main({argv!r})\n"
        "print(json.dumps(sorted(sys.modules)), file=sys.stderr)\n"
        "sys.exit(status)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    loaded = set(json.loads(done.stderr.splitlines()[-1]))
    assert not {m for m in loaded if m.split(".")[0] in ("pymunk", "numba")}
    assert not {m for m in loaded for s in SIMULATION if m == s or m.startswith(s + ".")}
    assert {m for m in loaded if m.startswith("sandpic.physics")} <= REGISTRY
