"""The package's import graph: each module of ``sandpic`` and the modules of ``sandpic`` it
imports (``TYPE_CHECKING`` imports included), read by grimp, and any circle in it (there
should be none). Written to standard output::

    PYTHONPATH=. .venv/bin/python docs/import_graph.py > docs/import-graph.txt
"""

from __future__ import annotations

import sys

import grimp


def circles(graph: grimp.ImportGraph) -> list[list[str]]:
    """The strongly connected groups of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph.find_modules_directly_imported_by(v)):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                found.append(sorted(group))

    sys.setrecursionlimit(10_000)
    for module in sorted(graph.modules):
        if module not in index:
            visit(module)
    return found


def main() -> None:
    graph = grimp.build_graph("sandpic")
    print("# sandpic's import graph (docs/import_graph.py): module -> what it imports\n")
    for module in sorted(graph.modules):
        imported = sorted(graph.find_modules_directly_imported_by(module))
        print(f"{module} -> {', '.join(imported) if imported else '(nothing of sandpic)'}")
    found = circles(graph)
    print(f"\ncircles: {len(found)}")
    for group in found:
        print("  " + " <-> ".join(group))


if __name__ == "__main__":
    main()
