"""The public API: every name in ``sandpic.__all__`` and every public attribute of its
classes has a docstring, ``docs/python.md`` documents each of them, and importing sandpic
loads none of what the names load on first use."""

from __future__ import annotations

import ast
import inspect
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

import sandpic

DOCS = Path(__file__).parents[2] / "docs" / "python.md"
#: The classes whose public methods and properties are the API too.
CLASSES = ("Comparison", "SandpicAccessor", "SweepPlan")


def public_members() -> list[tuple[str, object]]:
    members: list[tuple[str, object]] = []
    for name in sandpic.__all__:
        if name == "__version__":
            continue
        obj = getattr(sandpic, name)
        members.append((name, obj))
        if name in CLASSES:
            for attr, value in vars(obj).items():
                if attr.startswith("_") or attr in getattr(obj, "__dataclass_fields__", {}):
                    continue
                members.append((f"{name}.{attr}", value))
    return members


@pytest.mark.parametrize(("name", "obj"), public_members(), ids=[n for n, _ in public_members()])
def test_every_public_name_has_a_docstring(name: str, obj: object) -> None:
    doc = inspect.getdoc(obj.fget if isinstance(obj, property) else obj)  # type: ignore[attr-defined]
    assert doc and len(doc.split()) >= 3, f"{name} has no docstring"


def test_functions_have_numpy_style_sections_and_keyword_only_options() -> None:
    for name in ("plan_sweep", "run_sweep", "open_results"):
        fn = getattr(sandpic, name)
        doc = inspect.getdoc(fn) or ""
        for section in ("Parameters\n----------", "Returns\n-------", "Raises\n------"):
            assert section in doc, (name, section)
        kinds = [p.kind for p in inspect.signature(fn).parameters.values()]
        assert kinds[0] is inspect.Parameter.POSITIONAL_ONLY, name  # the one thing it takes
        assert inspect.Parameter.POSITIONAL_OR_KEYWORD not in kinds, name  # options by name


def test_docs_python_md_documents_every_public_name() -> None:
    text = DOCS.read_text()
    headings = set(re.findall(r"^#+ `?([\w.]+)", text, flags=re.MULTILINE))
    for name, _ in public_members():
        if "." not in name:  # a heading of its own
            assert name in headings, name
        else:  # shown in use: `plan.ids`, `ds.sandpic.runs(...)`
            attr = name.split(".")[-1]
            assert re.search(rf"\.{attr}[`(]", text), name


def test_importing_sandpic_loads_no_xarray_dask_or_physics() -> None:
    script = "import json, sys, sandpic; print(json.dumps(sorted(sys.modules)))"
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    loaded = set(json.loads(done.stdout))
    assert not loaded & {"xarray", "dask", "distributed", "pandas", "numba", "pymunk"}
    assert "sandpic.api" not in loaded


def test_type_checkers_see_every_public_name() -> None:
    """``sandpic`` is marked typed (PEP 561), and each name it loads on first use is also
    imported under ``TYPE_CHECKING``, so that a user's type checker knows its type."""
    assert (Path(sandpic.__file__).parent / "py.typed").is_file()
    tree = ast.parse(Path(sandpic.__file__).read_text())
    checked = {
        alias.asname or alias.name
        for node in ast.walk(tree)
        if isinstance(node, ast.If) and ast.unparse(node.test) == "TYPE_CHECKING"
        for stmt in node.body
        if isinstance(stmt, ast.ImportFrom)
        for alias in stmt.names
    }
    assert set(sandpic._LAZY) == checked
