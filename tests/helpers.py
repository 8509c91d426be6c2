"""Helpers shared by the test modules (importable: pytest puts the repository on the path)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path


def sandpic(
    *args: str | Path, cwd: Path, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess[str]:
    """The ``sandpic`` command in a real subprocess (in ``env``, else this one's)."""
    return subprocess.run(
        [sys.executable, "-m", "sandpic", *map(str, args)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
    )


def assert_bad_input(done: subprocess.CompletedProcess[str], *fragments: str) -> None:
    """The command refused its input: exit status 2 and one line ``sandpic: error: ...``
    on standard error holding every fragment, no traceback, nothing on standard output."""
    assert done.returncode == 2, (done.returncode, done.stderr)
    assert done.stderr.startswith("sandpic: error: ") and done.stderr.count("\n") == 1, done.stderr
    assert "Traceback" not in done.stderr and done.stdout == ""
    for fragment in fragments:
        assert fragment in done.stderr, (fragment, done.stderr)
