"""Pattern catalogs of a sweep: a contact sheet, an offline HTML catalog, seamless tiles.

:func:`layout` puts the chosen runs on a grid: one column per value of the column axis,
one row per combination of the other axes that vary (the row axis first). The contact
sheet (:func:`contact_sheet`) draws the pictures on that grid with labelled rows and
columns, like scikit-image's ``montage`` (equal cells, a padding, a fill colour for
missing cells). The HTML catalog is plain files with its CSS and script inline: it works
offline, from ``file://``, with no network, no external script and no font to fetch.
Runs of regular patterns (the paper's Fig. 18) also get a tile that repeats seamlessly
along x (:func:`seamless_tile`).
"""

from __future__ import annotations

import html
import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import NDArray
from PIL import Image, ImageDraw, ImageFont

from sandpic.render import save_png
from sandpic.scene import PALETTES, SceneError
from sandpic.sweep.compare import flatten, summary
from sandpic.sweep.spec import palette_name, value_text
from sandpic.sweep.store import Store

__all__ = ["Grid", "contact_sheet", "layout", "seamless_tile", "sheet_blocks", "write_catalog"]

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
    return value_text(v)


#: The named palettes' colours in hex, for the index page's swatches.
_PALETTES_JSON = json.dumps(
    {
        name: ["#{:02x}{:02x}{:02x}".format(*c) for c in colours]
        for name, colours in PALETTES.items()
    }
)


def _swatches(v: Any) -> str:
    """A palette of RGB lists as four colour swatches and its short name (HTML); any
    other value as its text."""
    name = palette_name(v)
    if name is None:
        return html.escape(_show(v))
    boxes = "".join(
        f'<span class="swatch" title="C{i + 1} {r},{g},{b}" '
        f'style="background:rgb({r},{g},{b})"></span>'
        for i, (r, g, b) in enumerate(v)
    )
    return f'<span class="palette">{boxes}</span> {html.escape(name)}'


def contact_sheet(
    grid: Grid,
    thumbnail: Callable[[str], NDArray[np.uint8] | None],
    aspect: float,
) -> NDArray[np.uint8]:
    """The grid's runs in equal cells (``THUMB_WIDTH`` wide, ``aspect`` times as high),
    rows and columns labelled; ``thumbnail(run_id)`` is a run's picture (scaled to fit a
    cell), or None for a grey cell with its status."""
    cell_w, cell_h = THUMB_WIDTH, max(1, round(THUMB_WIDTH * aspect))
    font = ImageFont.load_default()
    line = 14
    left = max((_text_width(font, t) for t in grid.row_labels), default=0) + 2 * PADDING
    top = (line + PADDING) if any(grid.col_labels) else PADDING
    width = left + len(grid.col_labels) * (cell_w + PADDING)
    height = top + len(grid.row_labels) * (cell_h + PADDING)
    sheet = Image.new("RGB", (width, height), SHEET_FILL)
    draw = ImageDraw.Draw(sheet)
    for j, label in enumerate(grid.col_labels):
        text = _fitted(font, label, cell_w)
        draw.text((left + j * (cell_w + PADDING), PADDING // 2), text, fill=TEXT, font=font)
    for i, label in enumerate(grid.row_labels):
        y = top + i * (cell_h + PADDING)
        draw.text((PADDING, y + cell_h // 2 - line // 2), label, fill=TEXT, font=font)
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


def _without_sky(tile: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """The tile less the rows above the sand, all of the top-left pixel's colour."""
    sky = (tile == tile[0, 0]).all(axis=(1, 2))
    first = int(np.argmin(sky)) if not sky.all() else 0
    return tile[first:]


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


def write_catalog(
    store: Store, rows: list[dict[str, Any]], grid: Grid, out: Path
) -> dict[str, Any]:
    """Write the contact sheets, the HTML catalog and the pattern tiles into ``out``.
    Runs are read one at a time; the sheets are drawn from the thumbnails written (a
    sheet other than the first with no stored run in it is left out)."""
    pictured: dict[str, tuple[int, int]] = {}
    tiles = 0
    for record in rows:
        if record["status"] != "done":
            continue
        with xr.open_dataset(store.run_path(record["id"]), engine="h5netcdf") as ds:
            ds.load()
        picture = ds.image.values
        pictured[record["id"]] = picture.shape[:2]
        info = summary(ds)
        params = info["provenance"]["params"]
        save_png(picture, out / "pictures" / f"{record['id']}.png")
        thumb = _thumbnail(
            picture, THUMB_WIDTH, max(1, round(THUMB_WIDTH * picture.shape[0] / picture.shape[1]))
        )
        save_png(np.asarray(thumb), out / "thumbs" / f"{record['id']}.png")
        tile = None
        if is_pattern(params) and picture.shape[1] >= 16:
            tile = f"tiles/{record['id']}.png"
            save_png(_without_sky(seamless_tile(picture)), out / tile)
            tiles += 1
        _write_run_page(out / "runs" / f"{record['id']}.html", record, info, tile)
    aspect = max((h / w for h, w in pictured.values()), default=1.0)

    def thumbnail(run_id: str) -> NDArray[np.uint8] | None:
        if run_id not in pictured:
            return None
        with Image.open(out / "thumbs" / f"{run_id}.png") as image:
            return np.asarray(image.convert("RGB"))

    sheets: list[str] = []
    for name, part in sheet_blocks(grid):
        if sheets and not any(c and c["id"] in pictured for row in part.cells for c in row):
            continue  # no picture in it: the index and the first sheet show the statuses
        save_png(contact_sheet(part, thumbnail, aspect), out / name)
        sheets.append(name)
    axes = [key for axis in store.read_plan()["axes"] for key in axis["keys"]]
    _write_index(out / "index.html", store, axes, rows, set(pictured), sheets)
    return {"runs": len(rows), "pictures": len(pictured), "tiles": tiles, "sheets": len(sheets)}


_STYLE = """
body { font-family: sans-serif; margin: 1.5em; color: #222; background: #fafafa; }
h1 { font-size: 1.4em; } table { border-collapse: collapse; }
td, th { border: 1px solid #ccc; padding: 2px 6px; text-align: left; font-size: 0.9em; }
#filters label { margin-right: 1em; } #filters input { width: 6em; }
#pager { margin-top: 0.8em; }
#runs { display: flex; flex-wrap: wrap; gap: 12px; margin-top: 1em; }
.run { background: #fff; border: 1px solid #ddd; padding: 6px; width: 240px; font-size: 0.8em; }
.run img { display: block; width: 240px; }
.missing { width: 240px; height: 120px; background: #ccc; }
.swatch { display: inline-block; width: 1em; height: 1em; border: 1px solid #888;
  vertical-align: middle; margin-right: 1px; }
"""

#: The index page's script: filters the runs (the JSON in ``#data``) and shows one page
#: of cards at a time, so the page holds ``PAGE`` cards however many runs there are.
_SCRIPT = """
const runs = JSON.parse(document.getElementById('data').textContent);
const PALETTES = JSON.parse(document.getElementById('palettes').textContent);
const HEX_PALETTE = new RegExp('^#[0-9a-f]{6}(/#[0-9a-f]{6}){3}$');
const PAGE = Number(document.getElementById('runs').dataset.page);
const inputs = document.querySelectorAll('#filters select, #filters input');
let kept = runs, page = 0;
function card(run) {
  const div = document.createElement('div');
  div.className = 'run';
  div.dataset.id = run.id;
  div.dataset.values = JSON.stringify(run.values);
  if (run.pictured) {
    const a = document.createElement('a');
    a.href = 'runs/' + run.id + '.html';
    const img = document.createElement('img');
    img.src = 'thumbs/' + run.id + '.png';
    img.alt = 'run ' + run.id;
    img.loading = 'lazy';
    a.appendChild(img);
    div.appendChild(a);
  } else {
    const missing = document.createElement('div');
    missing.className = 'missing';
    missing.textContent = run.status;
    div.appendChild(missing);
  }
  const caption = document.createElement('div');
  Object.entries(run.values).forEach(([k, v], i) => {
    if (i) caption.appendChild(document.createElement('br'));
    caption.appendChild(document.createTextNode(k + ' = '));
    const colours = PALETTES[v] || (HEX_PALETTE.test(v) ? v.split('/') : null);
    (colours || []).forEach((c) => {
      const box = document.createElement('span');
      box.className = 'swatch';
      box.style.background = c;
      caption.appendChild(box);
    });
    caption.appendChild(document.createTextNode((colours ? ' ' : '') + v));
  });
  div.appendChild(caption);
  const id = document.createElement('div');
  id.textContent = run.id + ' \u00b7 ' + run.status;
  div.appendChild(id);
  return div;
}
function show() {
  const pages = Math.max(1, Math.ceil(kept.length / PAGE));
  page = Math.min(Math.max(page, 0), pages - 1);
  const cards = kept.slice(page * PAGE, (page + 1) * PAGE).map(card);
  document.getElementById('runs').replaceChildren(...cards);
  document.getElementById('count').textContent = kept.length + ' runs shown';
  document.getElementById('page').textContent = 'page ' + (page + 1) + ' of ' + pages;
  document.getElementById('prev').disabled = page === 0;
  document.getElementById('next').disabled = page >= pages - 1;
}
function keeps(run, input) {
  const v = run.values[input.dataset.key];
  if (input.tagName === 'SELECT') return input.value === '*' || v === input.value;
  if (input.value === '') return true;
  if (input.dataset.bound === 'text') return v.includes(input.value);
  const x = Number(v), bound = Number(input.value);
  return input.dataset.bound === 'min' ? x >= bound : x <= bound;
}
function apply() {
  kept = runs.filter(run => Array.from(inputs).every(input => keeps(run, input)));
  page = 0;
  show();
}
inputs.forEach(input => {
  input.addEventListener(input.tagName === 'SELECT' ? 'change' : 'input', apply);
});
document.getElementById('prev').addEventListener('click', () => { page -= 1; show(); });
document.getElementById('next').addEventListener('click', () => { page += 1; show(); });
apply();
"""


def _filter(key: str, options: list[str]) -> str:
    """The filter of one axis key: a list of its values, or for a key with more than
    :data:`SELECT_LIMIT` of them a range (numbers) or a text to look for."""
    name = html.escape(key)
    if len(options) <= SELECT_LIMIT:
        choices = "".join(f"<option>{html.escape(o)}</option>" for o in options)
        return (
            f'<label>{name} <select data-key="{name}">'
            f'<option value="*">all</option>{choices}</select></label>'
        )
    try:
        [float(o) for o in options]
    except ValueError:
        return f'<label>{name} <input type="text" data-key="{name}" data-bound="text"></label>'
    return (
        f'<label>{name} <input type="number" step="any" data-key="{name}" data-bound="min" '
        f'placeholder="from"> .. <input type="number" step="any" data-key="{name}" '
        f'data-bound="max" placeholder="to"></label>'
    )


def _write_index(
    path: Path,
    store: Store,
    axes: list[str],
    rows: list[dict[str, Any]],
    pictured: set[str],
    sheets: list[str],
) -> None:
    doc = store.read_plan()
    filters = [_filter(key, list(dict.fromkeys(_show(r.get(key)) for r in rows))) for key in axes]
    data = [
        {
            "id": record["id"],
            "values": {k: _show(record.get(k)) for k in axes},
            "status": record["status"],
            "pictured": record["id"] in pictured,
        }
        for record in rows
    ]
    text = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    links = " ".join(
        f'<a href="{name}">{"contact sheet" if i == 0 else name[len("contact-sheet-") : -4]}</a>'
        for i, name in enumerate(sheets)
    )
    title = html.escape(Path(doc["sweep"]).stem)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(
        f'<!doctype html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{title}: sandpic catalog</title><style>{_STYLE}</style></head><body>"
        f"<h1>{title}</h1><p>{html.escape(doc.get('description', ''))}</p>"
        f'<p>{links} · <span id="count"></span></p>'
        f'<div id="filters">{"".join(filters)}</div>'
        f'<div id="pager"><button id="prev">previous</button> <span id="page"></span> '
        f'<button id="next">next</button></div><div id="runs" data-page="{PAGE}"></div>'
        f"<noscript>The run cards need JavaScript; the contact sheets do not.</noscript>"
        f'<script type="application/json" id="data">{text}</script>'
        f'<script type="application/json" id="palettes">{_PALETTES_JSON}</script>'
        f"<script>{_SCRIPT}</script></body></html>\n",
        encoding="utf-8",
    )


def _write_run_page(
    path: Path, record: dict[str, Any], info: dict[str, Any], tile: str | None
) -> None:
    def table(items: dict[str, Any]) -> str:
        rows = "".join(
            f"<tr><th>{html.escape(str(k))}</th><td>{_swatches(v)}</td></tr>"
            for k, v in items.items()
        )
        return f"<table>{rows}</table>"

    provenance = {k: v for k, v in info["provenance"].items() if k != "params"}
    tile_html = (
        f'<h2>Seamless tile</h2><p>Repeats along x.</p><img src="../{tile}" alt="tile">'
        if tile
        else ""
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(
        f'<!doctype html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>run {record['id']}</title><style>{_STYLE}</style></head><body>"
        f'<p><a href="../index.html">catalog</a></p><h1>run {record["id"]}</h1>'
        f'<img src="../pictures/{record["id"]}.png" alt="picture of run {record["id"]}">'
        f"{tile_html}<h2>Values</h2>{table(info['values'])}"
        f"<h2>Metrics</h2>{table(info['metrics'])}<h2>Grains</h2>{table(info['grains'])}"
        f"<h2>Parameters</h2>{table(flatten(info['provenance']['params']))}"
        f"<h2>Provenance</h2>{table(provenance)}</body></html>\n",
        encoding="utf-8",
    )
