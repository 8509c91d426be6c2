"""Sweep files: structure, and one clear line for every kind of bad file."""

from __future__ import annotations

from pathlib import Path

import pytest

from sandpic.scene import SceneError
from sandpic.sweep.plan import plan_sweep
from sandpic.sweep.spec import load_sweep
from tests.sweep.conftest import TINY


def write(tmp_path: Path, text: str) -> Path:
    (tmp_path / "tiny.toml").write_text(TINY)
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


def test_grid_and_zip_axes_in_file_order(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        'scene = "tiny.toml"\n[set]\n"physics.restitution" = 0.2\n'
        "[grid]\nphysics.friction = [0.1, 0.4]\n"
        '[zip.size]\n"window.width" = [50, 70]\n"window.height" = [40, 50]\n',
    )
    sweep = load_sweep(path)
    assert [(a.name, a.keys, a.zipped) for a in sweep.axes] == [
        ("physics.friction", ("physics.friction",), False),
        ("size", ("window.width", "window.height"), True),
    ]
    assert sweep.axes[1].values == ((50, 40), (70, 50))
    assert sweep.fixed == {"physics.restitution": 0.2}
    plan = plan_sweep(sweep)
    assert plan.shape == (2, 2)
    assert [r.index for r in plan.runs] == [(0, 0), (0, 1), (1, 0), (1, 1)]
    last = plan.runs[-1].scene
    assert (last.physics.friction, last.window.width, last.window.height) == (0.4, 70, 50)
    assert last.physics.restitution == 0.2


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[grid]\nseed = [1]\n", "s.toml: scene: missing"),
        ('scene = "nowhere.toml"\n', "s.toml: scene: file not found"),
        ("scene = 3\n", "s.toml: scene: must be a file path string, got 3"),
        ('scene = "tiny.toml"\nbogus = 1\n', "s.toml: bogus: unknown key"),
        ('scene = "tiny.toml"\n[grid]\nseed = []\n', "s.toml: grid.seed: empty"),
        ('scene = "tiny.toml"\n[grid]\nseed = 1\n', "s.toml: grid.seed: must be a list of values"),
        (
            'scene = "tiny.toml"\n[grid]\n"physics.friction" = [0.1, 0.4, 0.1]\n',
            "s.toml: grid.physics.friction[2]: duplicate value 0.1",
        ),
        (
            'scene = "tiny.toml"\n[grid]\n"physics.friction" = [0.1, -1]\n',
            "s.toml: grid.physics.friction[1]: physics.friction: must be >= 0.0, got -1",
        ),
        (
            'scene = "tiny.toml"\n[grid]\n"physics.frictoin" = [0.1]\n',
            "s.toml: grid.physics.frictoin[0]: physics.frictoin: unknown key",
        ),
        (
            'scene = "tiny.toml"\n[grid]\n"physics.friction" = ["high"]\n',
            "s.toml: grid.physics.friction[0]: physics.friction: must be a number",
        ),
        (
            'scene = "tiny.toml"\n[set]\n"physics.friction" = 0.2\n'
            '[grid]\n"physics.friction" = [0.1]\n',
            "s.toml: grid.physics.friction: also in set",
        ),
        (
            'scene = "tiny.toml"\n[zip.size]\n"window.width" = [50, 60]\n"window.height" = [40]\n',
            "s.toml: zip.size: keys must have as many values each: window.width has 2, "
            "window.height has 1",
        ),
        (
            'scene = "tiny.toml"\n[grid]\n"window.height" = [40, 15]\n',
            "s.toml: grid.window.height[1]: window.init_height: must be < window.height (15)",
        ),
        ('scene = "tiny.toml"\n[grid\n', "s.toml: sweep file not valid TOML"),
    ],
)
def test_bad_sweep_files_name_the_place(tmp_path: Path, text: str, message: str) -> None:
    path = write(tmp_path, text)
    with pytest.raises(SceneError) as caught:
        plan_sweep(load_sweep(path))
    assert message in str(caught.value)
    assert "\n" not in str(caught.value)


def test_zip_keys_may_repeat_values_but_points_may_not(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        'scene = "tiny.toml"\n[zip.size]\n"window.width" = [50, 50]\n"window.height" = [40, 50]\n',
    )
    assert len(load_sweep(path).axes[0]) == 2
    path.write_text(
        'scene = "tiny.toml"\n[zip.size]\n"window.width" = [50, 50]\n"window.height" = [40, 40]\n'
    )
    with pytest.raises(SceneError, match=r"zip.size\[1\]: duplicate point \[50,40\]"):
        load_sweep(path)


def sampled(tmp_path: Path, method: str, count: int, seed: int = 0, extra: str = "") -> Path:
    return write(
        tmp_path,
        f'scene = "tiny.toml"\n{extra}[sample]\nmethod = "{method}"\ncount = {count}\n'
        f'seed = {seed}\n[sample.ranges]\n"physics.friction" = [0.1, 0.9]\n'
        "seed = [0, 1000]\n",
    )


def test_sampling_is_reproducible_and_random_points_grow_by_count(tmp_path: Path) -> None:
    first = plan_sweep(load_sweep(sampled(tmp_path, "random", 6)))
    again = plan_sweep(load_sweep(sampled(tmp_path, "random", 6)))
    more = plan_sweep(load_sweep(sampled(tmp_path, "random", 9)))
    other = plan_sweep(load_sweep(sampled(tmp_path, "random", 6, seed=1)))
    ids = [r.id for r in first.runs]
    assert ids == [r.id for r in again.runs] == [r.id for r in more.runs][:6]
    assert not set(ids) & {r.id for r in other.runs}
    axis = first.sweep.axes[0]
    assert (axis.name, axis.keys, axis.zipped, axis.sampled) == (
        "sample",
        ("physics.friction", "seed"),
        True,
        True,
    )
    for run in first.runs:  # a float range gives floats, a whole-number range integers
        friction, seed = run.values["physics.friction"], run.values["seed"]
        assert 0.1 <= friction < 0.9 and type(seed) is int and 0 <= seed <= 1000
        assert run.scene.physics.friction == friction and run.scene.seed == seed


def test_latin_hypercube_puts_one_point_in_every_stratum(tmp_path: Path) -> None:
    plan = plan_sweep(load_sweep(sampled(tmp_path, "latin", 10, seed=3)))
    friction = [r.values["physics.friction"] for r in plan.runs]
    seeds = [r.values["seed"] for r in plan.runs]
    assert sorted(int((f - 0.1) / 0.08) for f in friction) == list(range(10))
    assert sorted(s * 10 // 1001 for s in seeds) == list(range(10))


def test_a_sample_crosses_the_grid(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        'scene = "tiny.toml"\n[grid]\n"physics.model" = ["heightfield", "bcre"]\n'
        '[sample]\ncount = 3\nseed = 0\n[sample.ranges]\n"physics.friction" = [0.1, 0.9]\n',
    )
    plan = plan_sweep(load_sweep(path))
    assert plan.shape == (2, 3) and len({r.id for r in plan.runs}) == 6
    assert [r.values["physics.friction"] for r in plan.runs[:3]] == [
        r.values["physics.friction"] for r in plan.runs[3:]
    ]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[sample]\ncount = 3\n", "s.toml: sample.seed: missing"),
        ("[sample]\ncount = 0\nseed = 1\n", "s.toml: sample.count: must be a whole number >= 1"),
        (
            '[sample]\nmethod = "sobol"\ncount = 3\nseed = 1\n',
            "s.toml: sample.method: must be one of 'random', 'latin', got 'sobol'",
        ),
        ("[sample]\ncount = 3\nseed = 1\n", "s.toml: sample.ranges: empty"),
        ("[sample]\ncount = 3\nseed = 1\nsize = 2\n", "s.toml: sample.size: unknown key"),
        (
            '[sample]\ncount = 3\nseed = 1\n[sample.ranges]\n"physics.friction" = [0.9, 0.1]\n',
            "s.toml: sample.ranges.physics.friction: low must be < high, got [0.9, 0.1]",
        ),
        (
            '[sample]\ncount = 3\nseed = 1\n[sample.ranges]\n"physics.friction" = 0.5\n',
            "s.toml: sample.ranges.physics.friction: must be [low, high], two numbers",
        ),
        (
            '[sample]\ncount = 3\nseed = 1\n[sample.ranges]\n"physics.friction" = [-1.0, 0.5]\n',
            "s.toml: sample.ranges.physics.friction[0]: physics.friction: must be >= 0.0",
        ),
        (
            "[sample]\ncount = 30\nseed = 1\n[sample.ranges]\nseed = [0, 3]\n",
            "s.toml: sample[",
        ),
        (
            '[grid]\n"physics.friction" = [0.1]\n[sample]\ncount = 3\nseed = 1\n'
            '[sample.ranges]\n"physics.friction" = [0.1, 0.5]\n',
            "s.toml: sample.ranges.physics.friction: also in grid.physics.friction",
        ),
        ('keep = "everything"\n', "s.toml: keep: must be one of 'image', 'surface', 'grains'"),
    ],
)
def test_bad_samples_and_keeps_are_one_line(tmp_path: Path, text: str, message: str) -> None:
    path = write(tmp_path, 'scene = "tiny.toml"\n' + text)
    with pytest.raises(SceneError) as caught:
        plan_sweep(load_sweep(path))
    assert str(caught.value).startswith(
        str(tmp_path / message) if message.startswith("s.toml") else message
    ), str(caught.value)
