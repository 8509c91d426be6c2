"""The scene-file reference (docs/scene-files.md) against the schema: every key of every
table is listed, with its default, and nothing else is (the schema is
:data:`sandpic.scene.SECTIONS`)."""

from __future__ import annotations

import re
import tomllib
from dataclasses import MISSING, fields
from pathlib import Path
from typing import Any

import pytest

from sandpic.scene import MODEL_DEFAULT, PAPER_DEFAULTS, SECTIONS, Scene

REFERENCE = Path(__file__).parents[1] / "docs" / "scene-files.md"


def reference() -> str:
    """The first TOML block of docs/scene-files.md."""
    text = REFERENCE.read_text(encoding="utf-8")
    start = text.index("```toml\n") + len("```toml\n")
    return text[start : text.index("\n```", start)]


def listed(table: str) -> tuple[dict[str, Any], set[str]]:
    """The keys the reference gives for ``table``, with their values, and those it only names
    in a comment (``# key = ...``: no default)."""
    block = reference()
    tree = tomllib.loads(block)
    node: Any = tree
    for part in table.split("."):
        node = node[part]
        node = node[0] if isinstance(node, list) else node
    header = re.escape(f"[{table}]")
    start = re.search(rf"^\[?{header}\]?", block, re.M)
    assert start is not None, table
    rest = block[start.end() :]
    end = re.search(r"^\[", rest, re.M)
    body = rest[: end.start()] if end else rest
    commented = set(re.findall(r"^# ([a-z_]+) = ", body, re.M))
    values = {k: v for k, v in node.items() if not isinstance(v, dict | list) or k != "rows"}
    return values, commented


def plain(v: Any) -> Any:
    return [plain(x) for x in v] if isinstance(v, tuple) else v


@pytest.mark.parametrize("table", sorted(SECTIONS))
def test_the_reference_lists_every_key_of_the_schema(table: str) -> None:
    cls, keys = SECTIONS[table]
    values, commented = listed(table)
    assert set(values) | commented == set(keys), table
    assert set(keys) <= {f.name for f in fields(cls)}, table


@pytest.mark.parametrize("table", sorted(SECTIONS))
def test_the_reference_gives_every_default(table: str) -> None:
    """Keys given a value in the reference have that default (file paths are examples)."""
    cls, keys = SECTIONS[table]
    values, _ = listed(table)
    defaults = {f.name: f.default for f in fields(cls) if f.default is not MISSING}
    for key, value in values.items():
        if keys[key].kind == "path":
            continue
        default = defaults.get(key, MISSING)
        if default is MODEL_DEFAULT:
            default = PAPER_DEFAULTS[key]
        assert plain(default) == value, f"{table}.{key}"


def test_the_reference_gives_the_top_level_defaults() -> None:
    tree = tomllib.loads(reference())
    assert tree["seed"] == Scene().seed
    assert tree["colours"] == "mountains"
