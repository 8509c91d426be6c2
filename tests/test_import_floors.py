"""The floors of the package (``[tool.importlinter]`` in pyproject.toml): ``lint-imports``
passes on the code as it is, and fails on a copy with one upward import added."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
LINT = Path(sys.executable).with_name("lint-imports")


def lint(code: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(code)}
    return subprocess.run(
        [str(LINT), "--no-cache", "--config", str(ROOT / "pyproject.toml")],
        cwd=code, env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip


@pytest.fixture(scope="module")
def copy(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("code")
    shutil.copytree(
        ROOT / "sandpic", root / "sandpic", ignore=shutil.ignore_patterns("__pycache__")
    )
    return root


def test_the_code_keeps_its_floors(copy: Path) -> None:
    done = lint(copy)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "broken" in done.stdout and "0 broken" in done.stdout


@pytest.mark.parametrize(
    ("module", "upward"),
    [
        ("grains.py", "from sandpic.scene import Scene"),  # the lowest floor on the scene's
        ("scene/schema.py", "from sandpic.physics import simulate"),  # the old circle
        ("physics/units.py", "from sandpic import pipeline"),
    ],
)
def test_an_upward_import_breaks_them(copy: Path, module: str, upward: str) -> None:
    path = copy / "sandpic" / module
    before = path.read_text()
    try:
        path.write_text(before + f"\nif False:\n    {upward}\n")
        done = lint(copy)
    finally:
        path.write_text(before)
    assert done.returncode != 0
    assert "BROKEN" in done.stdout, done.stdout
