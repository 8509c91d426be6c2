"""Helpers shared by the test modules (importable: pytest puts the repository on the path)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path


def sandpic(*args: str | Path, cwd: Path) -> subprocess.CompletedProcess[str]:
    """The ``sandpic`` command in a real subprocess."""
    return subprocess.run(
        [sys.executable, "-m", "sandpic", *map(str, args)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
    )
