"""What the writers of a catalog share: the grid of runs, the pictured runs, and how their
values and metrics are shown.

A :class:`Grid` holds runs in rows and columns (:func:`~sandpic.sweep.catalog.layout`
makes it; :func:`sheet_blocks` cuts it into the blocks of a contact sheet each). An
:class:`Entry` is a pictured run as the pages show it. :func:`value_text` is a value as
the pages write it, :data:`METRIC_UNITS` the label and unit of each metric. A pattern
scene's run (:func:`is_pattern`) is shown without the blank background above its sand
(:func:`without_background`), with its seamless tile repeated :data:`PREVIEW` times
(:func:`tile_preview`). The HTML catalog (:mod:`sandpic.sweep.catalog_html`), the pattern
book (:mod:`sandpic.sweep.catalog_pdf`) and :mod:`sandpic.sweep.catalog`, which writes
both, import them from here.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sandpic.sweep.spec import palette_hex, rgb_colours
from sandpic.sweep.store import VARIABLES

__all__ = [
    "METRIC_UNITS",
    "PAGE",
    "PREVIEW",
    "SELECT_LIMIT",
    "SHEET_COLUMNS",
    "SHEET_ROWS",
    "Entry",
    "Grid",
    "is_pattern",
    "palette_codes",
    "sheet_blocks",
    "tile_preview",
    "value_text",
    "without_background",
]

#: Cells of one contact sheet at most (a larger grid is cut into several sheets).
SHEET_ROWS = 20
SHEET_COLUMNS = 20
#: Run cards on one page of the HTML catalog; axes with more values than
#: ``SELECT_LIMIT`` are filtered by a range (numbers) or by text, not by a list.
PAGE = 100
SELECT_LIMIT = 50
#: Copies of a pattern's tile across and down in its preview (:func:`tile_preview`).
PREVIEW = (3, 2)


@dataclass(frozen=True)
class Grid:
    """Runs on a grid: ``cells[r][c]`` is a record (see :mod:`sandpic.sweep.browse`) or
    None; rows and columns carry their labels."""

    row_labels: list[str]
    col_labels: list[str]
    cells: list[list[dict[str, Any] | None]]
    col_axis: str | None
    row_axes: list[str]


@dataclass(frozen=True)
class Entry:
    """A pictured run as the catalog's pages show it: its record, summary
    (:func:`~sandpic.sweep.compare.summary`), palette (``#rrggbb``), picture size, and
    which of tile and animation it has."""

    record: dict[str, Any]
    info: dict[str, Any]
    palette: list[str]
    shape: tuple[int, int]
    tile: tuple[int, int] | None
    animated: bool
    flips: int = 0  # pictures of its flips (pictures/<id>-flip-<k>.png), 0 for one flip

    @property
    def id(self) -> str:
        return str(self.record["id"])


def sheet_blocks(grid: Grid) -> list[tuple[str, Grid]]:
    """The grid cut into contact sheets of at most :data:`SHEET_ROWS` x
    :data:`SHEET_COLUMNS` cells, with their file names: ``contact-sheet.png`` for the
    first, ``contact-sheet-<row block>-<column block>.png`` (from 1) for the others."""
    blocks: list[tuple[str, Grid]] = []
    for bi, r0 in enumerate(range(0, len(grid.row_labels), SHEET_ROWS)):
        for bj, c0 in enumerate(range(0, len(grid.col_labels), SHEET_COLUMNS)):
            rows, cols = slice(r0, r0 + SHEET_ROWS), slice(c0, c0 + SHEET_COLUMNS)
            part = Grid(
                grid.row_labels[rows],
                grid.col_labels[cols],
                [row[cols] for row in grid.cells[rows]],
                grid.col_axis,
                grid.row_axes,
            )
            name = "contact-sheet.png" if not blocks else f"contact-sheet-{bi + 1}-{bj + 1}.png"
            blocks.append((name, part))
    return blocks


def palette_codes(v: Any) -> list[str] | None:
    """A value that is a palette (a list of [r, g, b] lists) as ``#rrggbb`` codes; None
    for any other value."""
    colours = rgb_colours(v)
    return palette_hex(colours) if colours else None


def value_text(v: Any) -> str:
    """A value as the catalog shows it: a string as it is, a palette as its ``#rrggbb``
    codes (the pages draw them as swatches), anything else as JSON."""
    if isinstance(v, str):
        return v
    palette = palette_codes(v)
    return " ".join(palette) if palette else json.dumps(v)


#: Label and unit of each stored metric (:data:`sandpic.sweep.store.METRICS`; the units
#: are the run files' own, :data:`sandpic.sweep.store.VARIABLES`, a count's "1" shown as none).
METRIC_UNITS: dict[str, tuple[str, str]] = {
    name: (label, "" if VARIABLES[name]["units"] == "1" else VARIABLES[name]["units"])
    for name, label in {
        "wall_time": "wall time",
        "deposit_time": "deposit time",
        "steps": "steps",
        "body_steps": "body steps",
        "grains": "grains",
        "peak_memory_mib": "peak memory",
    }.items()
}


def is_pattern(params: dict[str, Any]) -> bool:
    """Whether a run's scene is a regular pattern (pattern segmentation, Sec. 10)."""
    regions = params.get("regions", [])
    return any(r.get("segmentation", {}).get("method") == "pattern" for r in regions)


def without_background(picture: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """The picture less the rows above the sand that are all of the top-left pixel's
    colour (the blank background of a pattern scene); the whole picture if every row is.

    Examples
    --------
    >>> import numpy as np
    >>> picture = np.zeros((4, 2, 3), np.uint8)
    >>> picture[2:, 1] = 9
    >>> without_background(picture).shape
    (2, 2, 3)
    """
    blank = (picture == picture[0, 0]).all(axis=(1, 2))
    first = int(np.argmin(blank)) if not blank.all() else 0
    return picture[first:]


def tile_preview(tile: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """The tile repeated :data:`PREVIEW` times (3 across, 2 down), edge to edge, so that
    the seams between copies can be judged."""
    across, down = PREVIEW
    return np.tile(tile, (down, across, 1))
