"""The README's test command is the one CI runs, and it installs what the tests use."""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_readme_and_ci_run_the_same_test_command() -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    block = re.search(r"Run the test suite.*?```sh\n(.*?)\n```", readme, re.S)
    assert block is not None and block.group(1) == "./test"
    lines = [
        line
        for line in (ROOT / ".ci" / "run").read_text().splitlines()
        if line and not line.startswith("#")
    ]
    assert lines[-1] == "exec ./test"
    assert os.access(ROOT / "test", os.X_OK)
    assert subprocess.run(["bash", "-n", ROOT / "test"], check=False).returncode == 0


def test_the_script_installs_every_tool_the_tests_call() -> None:
    """Each program a test looks up (``shutil.which``) is checked by ``./test`` and its
    Debian package installed when it is missing."""
    script = (ROOT / "test").read_text()
    checked = dict(re.findall(r"command -v (\S+) >/dev/null \|\| need\+=\((\S+)\)", script))
    used = set()
    for path in (ROOT / "tests").rglob("*.py"):
        used |= set(re.findall(r"shutil\.which\(\"([^\"]+)\"\)", path.read_text()))
    assert used and used <= set(checked), used - set(checked)
    assert {"chromium", "chromium-driver", "hdf5-tools", "netcdf-bin"} <= set(checked.values())
    assert re.search(r"apt-get install -y -q --no-upgrade \"\$\{need\[@\]\}\"", script)
    assert script.rstrip().endswith('exec .venv/bin/pytest -q -n 2 "$@"')  # both cores
