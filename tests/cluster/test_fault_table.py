"""cluster/README.md's fault table names tests that exist, and every fault it promised."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).parents[2]
FAULTS = [
    "worker killed",
    "process killed",
    "corrupt",
    "raises",
    "two sweeps",
    "scheduler lost",
    "disk full",
    "URL gone",
    "two machines",
    "TLS",
]


def test_every_row_of_the_fault_table_names_tests_that_exist() -> None:
    text = (ROOT / "cluster" / "README.md").read_text(encoding="utf-8")
    section = text.split("## Faults: what happens, what is kept, how to go on", 1)[1]
    rows = [line for line in section.split("\n## ", 1)[0].splitlines() if line.startswith("| ")]
    rows = rows[2:]  # the header and its rule
    assert all(any(fault in row for row in rows) for fault in FAULTS), rows
    for row in rows:
        cells = row.strip("|").split(" | ")
        assert len(cells) == 5, row
        file = None
        for name in re.findall(r"`([^`]+)`", cells[4]):
            if name.endswith(".py"):
                found = [p for p in (ROOT / "tests").rglob(Path(name).name) if p.match(name)]
                assert len(found) == 1, name
                file = found[0]
            else:
                assert file is not None, (name, row)
                assert re.search(rf"^def {name}\(", file.read_text(), re.M), (name, file)
        assert file is not None, row
