"""``sandpic render`` driven through a real subprocess."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from tests.helpers import assert_bad_input, sandpic

SMALL = """
seed = 3
[window]
width = 160
height = 120
init_height = 50
[initialization]
cell_width = [10, 30]
cell_height = [4, 10]
[segmentation]
semi_major = [15, 30]
"""


@pytest.fixture
def scene(tmp_path: Path) -> Path:
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    return path


def test_render_writes_a_picture_of_the_window(scene: Path, tmp_path: Path) -> None:
    out = tmp_path / "out" / "pic.png"
    done = sandpic("render", scene, "-o", out, "--debug-dir", tmp_path / "dbg", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    picture = np.asarray(Image.open(out))
    assert picture.shape == (120, 160, 3)
    assert len(np.unique(picture.reshape(-1, 3), axis=0)) >= 4  # sand colours and background
    assert sorted(p.name for p in (tmp_path / "dbg").iterdir()) == ["cells.png", "initial.png"]


def test_same_seed_same_bytes_other_seed_other_picture(scene: Path, tmp_path: Path) -> None:
    for name, seed in (("a", "5"), ("b", "5"), ("c", "6")):
        assert (
            sandpic("render", scene, "-o", f"{name}.png", "--seed", seed, cwd=tmp_path).returncode
            == 0
        )
    a, b, c = ((tmp_path / f"{n}.png").read_bytes() for n in "abc")
    assert a == b
    assert a != c


def test_set_overrides_change_the_picture(scene: Path, tmp_path: Path) -> None:
    assert sandpic("render", scene, "-o", "a.png", cwd=tmp_path).returncode == 0
    done = sandpic("render", scene, "-o", "b.png", "--set", "colours=desert", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "a.png").read_bytes() != (tmp_path / "b.png").read_bytes()


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--set", "physics.friction=-1"], "physics.friction: must be >= 0"),
        (
            ["--set", "segmentation.eccentricity=[0.5, 1.0]"],
            "segmentation.eccentricity: must be < 1",
        ),
        (["--set", "physics.friction=nan"], "physics.friction: must be a finite number"),
        (["--set", "physics.fiction=1"], "physics.fiction: unknown key"),
        (["--set", "initialization.image=missing.png"], "initialization.image: file not found"),
        (["--set", "segmentation.method=sketch"], "segmentation.sketch: required"),
        (["--model", "nonsense"], "physics.model: unknown model"),
        (["--set", "noequals"], "expected dotted.key=value"),
    ],
)
def test_bad_input_is_one_line_exit_2_nothing_written(
    scene: Path, tmp_path: Path, extra: list[str], message: str
) -> None:
    done = sandpic("render", scene, "-o", "never.png", "--debug-dir", "dbg", *extra, cwd=tmp_path)
    assert done.returncode == 2
    assert message in done.stderr
    assert "Traceback" not in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1
    assert str(scene) in done.stderr or "--set" in done.stderr
    assert not (tmp_path / "never.png").exists()
    assert not (tmp_path / "dbg").exists()


def test_missing_scene_and_unreadable_image(tmp_path: Path) -> None:
    done = sandpic("render", "nope.toml", "-o", "x.png", cwd=tmp_path)
    assert done.returncode == 2 and "nope.toml: file not found" in done.stderr
    (tmp_path / "junk.png").write_bytes(b"\x89PNG but not really")
    (tmp_path / "s.toml").write_text('[initialization]\nmethod = "halftone"\nimage = "junk.png"\n')
    done = sandpic("render", "s.toml", "-o", "x.png", cwd=tmp_path)
    assert done.returncode == 2
    assert "s.toml: regions.0.initialization.image: cannot read image" in done.stderr
    assert "Traceback" not in done.stderr and not (tmp_path / "x.png").exists()


def test_cannot_write_output_is_one_line_exit_2(scene: Path, tmp_path: Path) -> None:
    """A picture or a debug folder where nothing can be created (under a regular file: the
    tests run as root, for whom no permission bit makes a folder read-only) exits 2 with
    "cannot write output", one line, and leaves the file as it was."""
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder\n")
    for args in (["-o", blocker / "pic.png"], ["-o", "pic.png", "--debug-dir", blocker / "dbg"]):
        done = sandpic("render", scene, "-q", *args, cwd=tmp_path)
        assert_bad_input(done, "cannot write output: ")
    assert blocker.read_text() == "not a folder\n"
