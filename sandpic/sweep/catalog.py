"""Pattern catalogs of a sweep: a contact sheet, an offline HTML catalog, seamless tiles,
formation animations and a printable pattern book.

:func:`layout` puts the chosen runs on a grid: one column per value of the column axis,
one row per combination of the other axes that vary (the row axis first). The contact
sheet (:func:`~sandpic.sweep.catalog_sheet.contact_sheet`) draws the pictures on that grid
with labelled rows and columns, like scikit-image's ``montage`` (equal cells, a padding, a
fill colour for missing cells). The HTML catalog (:mod:`sandpic.sweep.catalog_html`) lays
its cards out on the same grid; it is plain files with its CSS and script inline: it works
offline, from ``file://``, with no network, no external script and no font to fetch. Runs
of regular patterns (the paper's Fig. 18) also get a tile that repeats seamlessly along x
(:func:`seamless_tile`) and its preview repeated 3 x 2
(:func:`~sandpic.sweep.catalog_entries.tile_preview`); runs that recorded frames get their
formation as an animation. The pattern book (:mod:`sandpic.sweep.catalog_pdf`) is one PDF:
the contact sheets, then a page per run. :func:`write_catalog` writes them all; the grid,
the pictured runs and what the writers share are in :mod:`sandpic.sweep.catalog_entries`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import NDArray
from PIL import Image

from sandpic.render import save_png
from sandpic.scene import SceneError
from sandpic.sweep import catalog_html, catalog_pdf
from sandpic.sweep.catalog_entries import (
    Entry,
    Grid,
    is_pattern,
    sheet_blocks,
    tile_preview,
    value_text,
    without_background,
)
from sandpic.sweep.catalog_sheet import THUMB_WIDTH, contact_sheet, fit_to_cell
from sandpic.sweep.compare import formations, summary
from sandpic.sweep.spec import palette_hex
from sandpic.sweep.store import Store, metric_text

__all__ = [
    "Entry",
    "Grid",
    "contact_sheet",
    "grid_order",
    "layout",
    "metric_text",
    "palette_hex",
    "seamless_tile",
    "sheet_blocks",
    "tile_preview",
    "without_background",
    "write_catalog",
]


def layout(
    rows: list[dict[str, Any]],
    axes: dict[str, tuple[str, ...]],
    *,
    row: str | None,
    col: str | None,
) -> Grid:
    """The grid of ``rows`` (records of one sweep, filtered) on the sweep's ``axes`` (name:
    keys; a zip axis moves several keys): column axis ``col`` (default: the last axis
    that varies), row axis ``row`` and then the other axes that vary."""
    varying = [name for name, keys in axes.items() if len({_label(r, keys) for r in rows}) > 1]
    for given, flag in ((row, "--rows"), (col, "--cols")):
        if given is not None and given not in axes:
            known = ", ".join(axes)
            raise SceneError(f"{flag} {given}: not an axis of this sweep (axes: {known})")
    col_axis = col if col is not None else (varying[-1] if varying else None)
    row_axes = list(dict.fromkeys(a for a in ([row] if row else []) + varying if a != col_axis))
    col_keys = list(axes[col_axis]) if col_axis else []
    row_keys = [k for a in row_axes for k in axes[a]]

    def values(keys: list[str]) -> list[str]:
        return list(dict.fromkeys(_label(r, keys) for r in rows)) if keys else [""]

    col_labels, row_labels = values(col_keys), values(row_keys)
    cells: list[list[dict[str, Any] | None]] = [[None] * len(col_labels) for _ in row_labels]
    for r in rows:
        cells[row_labels.index(_label(r, row_keys))][col_labels.index(_label(r, col_keys))] = r
    return Grid(row_labels, col_labels, cells, col_axis, row_axes)


def _label(record: dict[str, Any], keys: Sequence[str]) -> str:
    return ", ".join(f"{k}={value_text(record.get(k))}" for k in keys)


def seamless_tile(picture: NDArray[np.uint8], overlap: int | None = None) -> NDArray[np.uint8]:
    """A tile of the picture that repeats along x without a visible seam.

    The tile is the picture, less a fiftieth of its width at each wall and ``overlap``
    columns; its first ``overlap`` columns are
    quilted (Efros and Freeman's minimum-error boundary cut): each row switches, at the
    column where the two differ least (moving at most one column from row to row), from
    the picture's columns just past the tile's end, which continue the tile's last
    column, to its own first columns, which lead into the rest of the tile. Placed side
    by side, the tiles continue each other along every row.
    """
    margin = picture.shape[1] // 50  # the walls shape the pile's ends: leave them out
    picture = picture[:, margin : picture.shape[1] - margin]
    width = picture.shape[1]
    overlap = overlap if overlap is not None else max(2, min(64, width // 8))
    if width < 2 * overlap:
        raise ValueError(f"a picture {width} px wide is too narrow to tile")
    period = width - overlap
    after = picture[:, period:].astype(np.float64)  # continues column period - 1
    start = picture[:, :overlap].astype(np.float64)  # leads into column overlap
    cut = _min_cut(((after - start) ** 2).sum(axis=2))
    columns = np.arange(overlap)
    seam = np.where((columns[None, :] < cut[:, None])[..., None], after, start)
    tile = picture[:, :period].copy()
    tile[:, :overlap] = seam.astype(np.uint8)
    return tile


def _min_cut(error: NDArray[np.float64]) -> NDArray[np.int64]:
    """Per row, the column where a path from top to bottom, moving at most one column a
    row, crosses ``error`` at least total cost (dynamic programming)."""
    rows, cols = error.shape
    cost = error.copy()
    for y in range(1, rows):
        prev = cost[y - 1]
        best = np.minimum(prev, np.minimum(np.r_[np.inf, prev[:-1]], np.r_[prev[1:], np.inf]))
        cost[y] += best
    cut = np.empty(rows, np.int64)
    cut[-1] = int(np.argmin(cost[-1]))
    for y in range(rows - 2, -1, -1):
        c = cut[y + 1]
        lo, hi = max(c - 1, 0), min(c + 2, cols)
        cut[y] = lo + int(np.argmin(cost[y, lo:hi]))
    return cut


#: Milliseconds a frame of the catalog's formation animations.
FRAME_MS = 100
#: The pattern book's file in the catalog folder (``catalog --pdf``).
BOOK = "pattern-book.pdf"


def grid_order(grid: Grid, rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The records as the grid reads, row by row (then any the grid has no cell for)."""
    ordered = [c for row in grid.cells for c in row if c is not None]
    placed = {r["id"] for r in ordered}
    return ordered + [r for r in rows if r["id"] not in placed]


def write_catalog(
    store: Store, rows: list[dict[str, Any]], grid: Grid, out: Path, *, pdf: bool = False
) -> dict[str, Any]:
    """Write the contact sheets, the HTML catalog, the pattern tiles and the formation
    animations into ``out``, and with ``pdf`` the pattern book :data:`BOOK`.

    Runs are read one at a time, in grid order (rows of the grid, then its columns);
    each run page links the pictured runs before and after it in that order. The
    thumbnails of pattern scenes leave out the blank background above the sand; the
    sheets are drawn from the thumbnails written (a sheet other than the first with no
    stored run in it is left out).
    """
    from sandpic.frames import write_animation

    doc = store.read_plan()
    axes = [key for axis in doc["axes"] for key in axis["keys"]]
    ordered = grid_order(grid, rows)
    done = [r["id"] for r in ordered if r["status"] == "done"]
    around = {
        run_id: (done[i - 1] if i else None, done[i + 1] if i + 1 < len(done) else None)
        for i, run_id in enumerate(done)
    }
    shown: dict[str, tuple[int, int]] = {}
    entries: list[Entry] = []
    for record in ordered:
        if record["status"] != "done":
            continue
        run_id = record["id"]
        with xr.open_dataset(store.run_path(run_id), engine="h5netcdf") as ds:
            ds.load()
        picture = ds.image.values
        info = summary(ds)
        params = info["provenance"]["params"]
        pattern = is_pattern(params)
        save_png(picture, out / "pictures" / f"{run_id}.png")
        face = without_background(picture) if pattern else picture
        shown[run_id] = face.shape[:2]
        thumb = fit_to_cell(
            face, THUMB_WIDTH, max(1, round(THUMB_WIDTH * face.shape[0] / face.shape[1]))
        )
        save_png(np.asarray(thumb), out / "thumbs" / f"{run_id}.png")
        tile_shape = None
        if pattern and picture.shape[1] >= 16:
            tile = without_background(seamless_tile(picture))
            save_png(tile, out / "tiles" / f"{run_id}.png")
            save_png(tile_preview(tile), out / "tiles" / f"{run_id}-3x2.png")
            tile_shape = (tile.shape[0], tile.shape[1])
        flips = ds.sizes.get("flip", 0)
        for k in range(flips):
            save_png(ds.flip_image.values[k], out / "pictures" / f"{run_id}-flip-{k + 1}.png")
        animated = "frames" in ds
        if animated:
            write_animation(formations(ds), out / "animations" / f"{run_id}.gif", frame_ms=FRAME_MS)
        entry = Entry(
            record,
            info,
            palette_hex(params.get("colours", [])),
            (picture.shape[0], picture.shape[1]),
            tile_shape,
            animated,
            flips,
        )
        catalog_html.write_run_page(
            out / "runs" / f"{run_id}.html",
            entry,
            axes,
            around[run_id],
            len(done),
            done.index(run_id),
        )
        entries.append(entry)
    aspect = max((h / w for h, w in shown.values()), default=1.0)

    def thumbnail(run_id: str) -> NDArray[np.uint8] | None:
        if run_id not in shown:
            return None
        with Image.open(out / "thumbs" / f"{run_id}.png") as image:
            return np.asarray(image.convert("RGB"))

    sheets: list[str] = []
    for name, part in sheet_blocks(grid):
        if sheets and not any(c and c["id"] in shown for row in part.cells for c in row):
            continue  # no picture in it: the index and the first sheet show the statuses
        save_png(contact_sheet(part, thumbnail, aspect), out / name)
        sheets.append(name)
    catalog_html.write_index(
        out / "index.html", doc, axes, grid, ordered, entries, sheets, BOOK if pdf else None
    )
    pages = 0
    if pdf:
        pages = catalog_pdf.write_book(out / BOOK, doc, axes, grid, entries, out)
    return {
        "pages": pages,
        "runs": len(rows),
        "pictures": len(shown),
        "tiles": sum(e.tile is not None for e in entries),
        "animations": sum(e.animated for e in entries),
        "sheets": len(sheets),
    }
