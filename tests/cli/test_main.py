"""``sandpic.cli.main``: which exceptions are bad input (exit 2, one line) and which are bugs.

The decision (module docstring of ``sandpic.cli.main``): bad input is a ``SceneError`` and
nothing else. A subcommand that knows an error to be the user's turns it into one; any
other exception, a bare ``ValueError`` from deep in the code included, is a bug, and keeps
its traceback rather than being reported as the user's mistake.
"""

from __future__ import annotations

import argparse

import pytest

from sandpic.cli import browse, main
from sandpic.scene import SceneError


def test_a_scene_error_is_one_line_and_exit_2(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """What a subcommand raises as ``SceneError`` is printed as one line and exits 2."""

    def refuses(args: argparse.Namespace) -> int:
        raise SceneError("x.toml: physics.friction: must be >= 0.0, got -1")

    monkeypatch.setattr(browse, "run", refuses)
    assert main.main(["browse", "anywhere"]) == 2
    out, err = capsys.readouterr()
    assert err == "sandpic: error: x.toml: physics.friction: must be >= 0.0, got -1\n"
    assert out == ""


def test_a_bare_value_error_is_a_bug_not_bad_input(monkeypatch: pytest.MonkeyPatch) -> None:
    """A ``ValueError`` that no subcommand turned into a ``SceneError`` propagates out of
    ``main`` (Python prints its traceback and exits 1), instead of exiting 2 as if the
    user's input were wrong."""

    def breaks(args: argparse.Namespace) -> int:
        raise ValueError("operands could not be broadcast together")

    monkeypatch.setattr(browse, "run", breaks)
    with pytest.raises(ValueError, match="operands could not be broadcast"):
        main.main(["browse", "anywhere"])


def test_ctrl_c_exits_130(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Ctrl-C in a subcommand exits 130 with one line (a real one during ``sweep run`` is
    in tests/cluster/test_faults.py)."""

    def interrupted(args: argparse.Namespace) -> int:
        raise KeyboardInterrupt

    monkeypatch.setattr(browse, "run", interrupted)
    try:
        status = main.main(["browse", "anywhere"])
    except KeyboardInterrupt:  # escaping here would stop pytest itself, not fail a test
        pytest.fail("Ctrl-C escaped main")
    assert status == 130
    assert capsys.readouterr().err == "sandpic: interrupted\n"
