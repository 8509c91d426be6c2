"""Pattern catalogs of a sweep: a contact sheet, an offline HTML catalog, seamless tiles,
formation animations and a printable pattern book.

:func:`layout` puts the chosen runs on a grid: one column per value of the column axis,
one row per combination of the other axes that vary (the row axis first). The contact
sheet (:func:`contact_sheet`) draws the pictures on that grid with labelled rows and
columns, like scikit-image's ``montage`` (equal cells, a padding, a fill colour for
missing cells). The HTML catalog (:mod:`sandpic.sweep.catalog_html`) lays its cards out on
the same grid; it is plain files with its CSS and script inline: it works offline, from
``file://``, with no network, no external script and no font to fetch. Runs of regular
patterns (the paper's Fig. 18) also get a tile that repeats seamlessly along x
(:func:`seamless_tile`) and its preview repeated 3 x 2 (:func:`tile_preview`); runs that
recorded frames get their formation as an animation. The pattern book
(:mod:`sandpic.sweep.catalog_pdf`) is one PDF: the contact sheets, then a page per run.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import NDArray
from PIL import Image, ImageDraw, ImageFont

from sandpic.render import save_png
from sandpic.scene import SceneError
from sandpic.sweep.compare import formations, summary
from sandpic.sweep.spec import palette_hex, rgb_colours
from sandpic.sweep.store import VARIABLES, Store, metric_text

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

#: Width of a contact-sheet cell and of an HTML thumbnail, px.
THUMB_WIDTH = 240
#: Cells of one contact sheet at most (a larger grid is cut into several sheets).
SHEET_ROWS = 20
SHEET_COLUMNS = 20
#: Run cards on one page of the HTML catalog; axes with more values than
#: ``SELECT_LIMIT`` are filtered by a range (numbers) or by text, not by a list.
PAGE = 100
SELECT_LIMIT = 50
#: Padding between contact-sheet cells, px, and the colours of the sheet.
PADDING = 8
SHEET_FILL = (255, 255, 255)
MISSING_FILL = (200, 200, 200)
TEXT = (30, 30, 30)


@dataclass(frozen=True)
class Grid:
    """Runs on a grid: ``cells[r][c]`` is a record (see :mod:`sandpic.sweep.browse`) or
    None; rows and columns carry their labels."""

    row_labels: list[str]
    col_labels: list[str]
    cells: list[list[dict[str, Any] | None]]
    col_axis: str | None
    row_axes: list[str]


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
    return ", ".join(f"{k}={_show(record.get(k))}" for k in keys)


def _show(v: Any) -> str:
    """A value as the catalog shows it: a string as it is, a palette as its ``#rrggbb``
    codes (the pages draw them as swatches), anything else as JSON."""
    if isinstance(v, str):
        return v
    palette = _palette(v)
    return " ".join(palette) if palette else json.dumps(v)


def contact_sheet(
    grid: Grid,
    thumbnail: Callable[[str], NDArray[np.uint8] | None],
    aspect: float,
    *,
    cell_width: int = THUMB_WIDTH,
    font_size: int | None = None,
) -> NDArray[np.uint8]:
    """The grid's runs in equal cells (``cell_width`` wide, ``aspect`` times as high),
    rows and columns labelled (palettes drawn as swatches; Pillow's default font, at
    ``font_size`` px if given); ``thumbnail(run_id)`` is a run's picture (scaled to fit a
    cell), or None for a grey cell with its status."""
    cell_w, cell_h = cell_width, max(1, round(cell_width * aspect))
    font = ImageFont.load_default() if font_size is None else ImageFont.load_default(font_size)
    line = 14 if font_size is None else round(font_size * 1.25)
    left = max((_label_width(font, t, line) for t in grid.row_labels), default=0) + 2 * PADDING
    top = (line + PADDING) if any(grid.col_labels) else PADDING
    width = left + len(grid.col_labels) * (cell_w + PADDING)
    height = top + len(grid.row_labels) * (cell_h + PADDING)
    sheet = Image.new("RGB", (width, height), SHEET_FILL)
    draw = ImageDraw.Draw(sheet)
    for j, label in enumerate(grid.col_labels):
        _draw_label(draw, (left + j * (cell_w + PADDING), PADDING // 2), label, font, line, cell_w)
    for i, label in enumerate(grid.row_labels):
        y = top + i * (cell_h + PADDING)
        _draw_label(draw, (PADDING, y + cell_h // 2 - line // 2), label, font, line, left)
        for j, record in enumerate(grid.cells[i]):
            x = left + j * (cell_w + PADDING)
            picture = thumbnail(record["id"]) if record else None
            if picture is None:
                draw.rectangle([x, y, x + cell_w - 1, y + cell_h - 1], fill=MISSING_FILL)
                status = record["status"] if record else "no run"
                draw.text((x + PADDING, y + PADDING), status, fill=TEXT, font=font)
                continue
            sheet.paste(_thumbnail(picture, cell_w, cell_h), (x, y))
    return np.asarray(sheet)


#: A run of ``#rrggbb`` codes in a label: a palette, drawn as swatches.
_HEXES = re.compile(r"(#[0-9a-f]{6}(?: #[0-9a-f]{6})*)")


def _label_parts(text: str) -> list[str | list[str]]:
    """A label as text pieces and palettes (lists of ``#rrggbb`` codes)."""
    return [part.split(" ") if i % 2 else part for i, part in enumerate(_HEXES.split(text)) if part]


def _label_width(font: Any, text: str, line: int) -> int:
    return sum(
        _text_width(font, p) if isinstance(p, str) else len(p) * line for p in _label_parts(text)
    )


def _draw_label(
    draw: ImageDraw.ImageDraw,
    at: tuple[int, int],
    text: str,
    font: Any,
    line: int,
    width: int,
) -> None:
    """Draw a label at ``at``: its text, and each palette in it as squares of its colours
    (``line - 2`` px); cut short with an ellipsis to fit ``width`` px (labels of zip axes
    are long; the HTML catalog shows them whole)."""
    x, y = at
    end = x + width
    for part in _label_parts(text):
        if isinstance(part, str):
            room = end - x
            shown = _fitted(font, part, room) if room > 0 else ""
            draw.text((x, y), shown, fill=TEXT, font=font)
            x += _text_width(font, shown)
            if shown != part:
                return
            continue
        for colour in part:
            if x + line > end:
                return
            draw.rectangle([x, y, x + line - 3, y + line - 3], fill=colour, outline=TEXT)
            x += line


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


def _fitted(font: Any, text: str, width: int) -> str:
    """``text``, cut short with an ellipsis to fit ``width`` px (labels of zip axes are long;
    the HTML catalog shows them whole)."""
    if _text_width(font, text) <= width:
        return text
    while text and _text_width(font, text + "...") > width:
        text = text[:-1]
    return text + "..."


def _text_width(font: Any, text: str) -> int:
    box = font.getbbox(text)
    return int(box[2] - box[0])


def _thumbnail(picture: NDArray[np.uint8], width: int, height: int) -> Image.Image:
    """The picture scaled to fit ``width x height``, top-left aligned on the sheet fill."""
    image = Image.fromarray(picture)
    scale = min(width / image.width, height / image.height)
    size = (max(1, round(image.width * scale)), max(1, round(image.height * scale)))
    cell = Image.new("RGB", (width, height), SHEET_FILL)
    cell.paste(image.resize(size, Image.Resampling.LANCZOS), (0, 0))
    return cell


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


#: Copies of a pattern's tile across and down in its preview (:func:`tile_preview`).
PREVIEW = (3, 2)


def tile_preview(tile: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """The tile repeated :data:`PREVIEW` times (3 across, 2 down), edge to edge, so that
    the seams between copies can be judged."""
    across, down = PREVIEW
    return np.tile(tile, (down, across, 1))


def _palette(v: Any) -> list[str] | None:
    """A value that is a palette (a list of [r, g, b] lists) as ``#rrggbb`` codes."""
    colours = rgb_colours(v)
    return palette_hex(colours) if colours else None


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


#: Milliseconds a frame of the catalog's formation animations.
FRAME_MS = 100
#: The pattern book's file in the catalog folder (``catalog --pdf``).
BOOK = "pattern-book.pdf"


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
    from sandpic.sweep import catalog_html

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
        thumb = _thumbnail(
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
        from sandpic.sweep import catalog_pdf

        pages = catalog_pdf.write_book(out / BOOK, doc, axes, grid, entries, out)
    return {
        "pages": pages,
        "runs": len(rows),
        "pictures": len(shown),
        "tiles": sum(e.tile is not None for e in entries),
        "animations": sum(e.animated for e in entries),
        "sheets": len(sheets),
    }
