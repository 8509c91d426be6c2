"""``sandpic browse``, ``show`` and ``compare`` through real subprocesses."""

from __future__ import annotations

import json
import re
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
from tests.sweep.conftest import HEX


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
    assert re.search(r"^physics\.friction\s+0\.2\s+0\.9\s*$", done.stdout, re.M), done.stdout
    assert re.search(r"^wall_time\s+[\d.]+ s\s+[\d.]+ s\s+[\d.]+$", done.stdout, re.M)
    assert "None" not in done.stdout and "{" not in done.stdout and "warning" not in done.stderr
    report = json.loads((out / "report.json").read_text())
    assert set(report["parameters"]) == {"physics.friction"} and report["warnings"] == []
    assert report["profiles"]["relative_l1"] > 0 and 0 < report["pixels"]["differing_fraction"] < 1
    side = np.asarray(Image.open(out / "side-by-side.png"))
    top = side.shape[0] - 40  # the labels' band above the pictures
    assert top > 0 and side.shape[1:] == (2 * 60 + 8, 3)
    stored_a = xr.open_dataset(results.run_path(a), engine="h5netcdf").image.values
    assert np.array_equal(side[top:, :60], stored_a)
    assert (side[:top, :60] < 128).any() and (side[:top, 68:] < 128).any()  # text on both
    for name in ("side-by-side.png", "profiles.png"):
        label_a, label_b = Image.open(out / name).text["Description"].splitlines()
        assert label_a == f"A  run {a}; physics.friction = 0.2", name
        assert label_b == f"B  run {b}; physics.friction = 0.9", name
    assert np.asarray(Image.open(out / "difference.png")).shape == (40, 60, 3)
    assert (out / "profiles.png").stat().st_size > 1000
    same = sandpic(
        "compare", a, a, "-o", tmp_path / "same", "--results", results.root, cwd=tmp_path
    )
    assert same.returncode == 0
    assert f"sandpic: warning: A and B are the same run ({a})" in same.stderr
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
REGISTRY = {
    "sandpic.physics",
    "sandpic.physics.engines",
    "sandpic.physics.model",
    "sandpic.physics.settling",
}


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


#: Bad ``--where`` values and what the one line says of each.
BAD_WHERE = [
    (
        "physics.friction=abc",
        "--where physics.friction=abc: physics.friction is a number, got 'abc'",
    ),
    ("physics.friction=0.9..0.2", "--where physics.friction=0.9..0.2: empty range, 0.9 > 0.2"),
    ("physics.friction=..", "--where physics.friction=..: a range needs at least one end"),
    ("seed=a..b", "--where seed=a..b: a range needs numbers"),
    ("physics.friction=0.5", "not a value of physics.friction (values: 0.2, 0.9)"),
    ("status=Done", "--where status=Done: no run has this value; did you mean 'done'?"),
    ("status=finished", "not a value of status (values: missing, done, failed, corrupt)"),
    ("model=HeightField", "did you mean 'heightfield'?"),
    ("wall_time=fast", "--where wall_time=fast: wall_time is a number"),
    ("Seed=1", "--where Seed=1: unknown key 'Seed'; did you mean 'seed'?"),
]


def test_bad_where_values_exit_2_with_one_line(results: Store, tmp_path: Path) -> None:
    """Each bad value: exit 2, one line naming it and the problem, in ``browse`` and in
    ``catalog`` (which writes nothing)."""
    for where, message in BAD_WHERE:
        assert_bad_input(sandpic("browse", results.root, "--where", where, cwd=tmp_path), message)
    for where, message in BAD_WHERE[:2]:
        done = sandpic("catalog", results.root, "--where", where, "-o", "cat", cwd=tmp_path)
        assert_bad_input(done, message)
    assert not (tmp_path / "cat").exists()


def test_good_where_values_that_match_nothing_are_not_errors(
    results: Store, tmp_path: Path
) -> None:
    """``status=corrupt`` (none is) and a range beside every value are fine: no runs."""
    for where in ("status=corrupt", "physics.friction=0.3..0.4", "wall_time=1000.."):
        done = sandpic("browse", results.root, "--where", where, cwd=tmp_path)
        assert done.returncode == 0, done.stderr
        assert done.stdout.splitlines()[-1] == "0 runs"


def test_browse_table_units_error_column_and_sort_column(results: Store, tmp_path: Path) -> None:
    """Times with units and rounding, counts with separators; the error column only when
    a run shown has an error; a sort key the table does not show is shown."""
    done = sandpic("browse", results.root, "--where", "status=done", cwd=tmp_path)
    header, *lines, count = done.stdout.splitlines()
    assert header.split() == [
        "id",
        "physics.friction",
        "seed",
        "status",
        "model",
        "wall_time",
        "grains",
    ]
    assert count == "3 runs"
    for line in lines:
        assert re.search(r"\s\d+\.\d\d s\s+1,200$", line), line
    failed = sandpic("browse", results.root, cwd=tmp_path)
    assert failed.stdout.splitlines()[0].split()[-1] == "error"
    assert "RuntimeError: boom" in failed.stdout
    by_steps = sandpic("browse", results.root, "--sort", "peak_memory_mib", cwd=tmp_path)
    header, *lines, _ = by_steps.stdout.splitlines()
    assert header.split()[-2:] == ["peak_memory_mib", "error"]
    memory = [float(m) for m in re.findall(r"\s(\d+) MiB", by_steps.stdout)]
    assert len(memory) == 3 and memory == sorted(memory)
    assert_bad_input(
        sandpic("browse", results.root, "--sort", "Wall_time", cwd=tmp_path),
        "--sort Wall_time: unknown key; did you mean 'wall_time'?",
    )


def test_palettes_of_rgb_lists_show_by_short_name(palettes: Store, tmp_path: Path) -> None:
    """``browse``, ``sweep status`` and ``show`` name a palette of RGB lists by its hex
    colours, ``--where`` finds it by that name and by its case, and the catalog's run
    page shows it as a swatch of its colours."""
    for args in (("browse", palettes.root), ("sweep", "status", palettes.root)):
        done = sandpic(*args, cwd=tmp_path)
        assert done.returncode == 0, done.stderr
        assert HEX in done.stdout and "[[" not in done.stdout and "255, 0, 0" not in done.stdout
    found = sandpic("browse", palettes.root, "--where", f"colours={HEX}", "--json", cwd=tmp_path)
    rows = json.loads(found.stdout)
    assert len(rows) == 2 and all(r["colours"][0] == [255, 0, 0] for r in rows)
    assert_bad_input(
        sandpic("browse", palettes.root, "--where", "colours=Sunset", cwd=tmp_path),
        "--where colours=Sunset: no run has this value; did you mean 'sunset'?",
    )
    run_id = rows[0]["id"]
    shown = sandpic("show", run_id, "-o", "p.png", "--results", palettes.root, cwd=tmp_path)
    assert f"colours={HEX}" in shown.stdout.splitlines()[0]
    catalog = sandpic("catalog", palettes.root, "-o", tmp_path / "cat", cwd=tmp_path)
    assert catalog.returncode == 0, catalog.stderr
    page = (tmp_path / "cat" / "runs" / f"{run_id}.html").read_text()
    assert 'class="swatch" title="#ff0000 #008000 #0000ff #fafafa"' in page
    assert "[[255" not in page


def test_compare_warns_about_different_windows(palettes: Store, tmp_path: Path) -> None:
    """Runs of different windows: a warning on standard error; ``--json`` prints the
    report (the one it writes), palettes by value in it and by short name in the labels."""
    rows = {
        (r["colours"] if isinstance(r["colours"], str) else "rgb", r["window.width"]): r["id"]
        for r in json.loads(sandpic("browse", palettes.root, "--json", cwd=tmp_path).stdout)
    }
    a, b = rows[("sunset", 60)], rows[("rgb", 80)]
    out = tmp_path / "c"
    done = sandpic("compare", a, b, "-o", out, "--json", "--results", palettes.root, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    warning = "the runs have different windows (A 60 x 40, B 80 x 40 px)"
    assert f"sandpic: warning: {warning}" in done.stderr
    report = json.loads(done.stdout)
    assert report == json.loads((out / "report.json").read_text())
    assert report["warnings"][0].startswith(warning)
    assert report["parameters"]["colours"]["b"][0] == [255, 0, 0]
    label_b = Image.open(out / "profiles.png").text["Description"].splitlines()[1]
    # the region's right edge follows the window's width: it differs too
    assert label_b == f"B  run {b}; colours = {HEX}; regions.0.x1 = 80; window.width = 80"
    assert Image.open(out / "side-by-side.png").width == 2 * 80 + 8


def test_errors_point_to_the_results(sweep_file: Path, results: Store, tmp_path: Path) -> None:
    """``browse`` of a sweep file says so and where its results are (or how to make
    them); of a scene file, that it is one; ``show`` with no results folder to look in
    names ``--results``."""
    done = sandpic("browse", sweep_file, cwd=tmp_path)  # results/sweep holds its results
    assert_bad_input(
        done, "sweep.toml: is a sweep file, not a results folder; its results are in results/sweep"
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    done = sandpic("browse", sweep_file, cwd=elsewhere)
    assert_bad_input(done, f"sandpic sweep run {sweep_file} writes its results to results/sweep")
    assert_bad_input(sandpic("browse", tmp_path / "tiny.toml", cwd=tmp_path), "is a scene file")
    run_id = ids(results)[0]
    for command in (("show", run_id, "-o", "p.png"), ("compare", run_id, run_id, "-o", "c")):
        done = sandpic(*command, cwd=elsewhere)
        assert_bad_input(
            done, "no results folder to look in (none under ./results)", "--results DIR"
        )
    assert not list(elsewhere.iterdir())


def test_output_cut_short_by_its_reader_ends_quietly(results: Store, tmp_path: Path) -> None:
    """``sandpic browse DIR --json | head -c 0``: the reader is gone before the command
    writes; no traceback, the pipeline's exit status."""
    import subprocess
    import sys

    browse = subprocess.Popen(
        [sys.executable, "-m", "sandpic", "browse", str(results.root), "--json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        cwd=tmp_path,
    )
    assert browse.stdout is not None and browse.stderr is not None
    browse.stdout.close()  # as head does, before the command has written
    err = browse.stderr.read().decode()
    assert browse.wait(timeout=60) == 141
    assert err == "", err
