"""The HTML pages of a catalog: the index of run cards and a page per pictured run.

The index lays its cards out on the contact sheet's grid (:func:`~sandpic.sweep.catalog.layout`:
columns along the column axis, rows along the others, each labelled with its values), or,
sorted by an axis or a metric, as one wall of cards. It shows :data:`PAGE` cards at a
time (blocks of at most :data:`~sandpic.sweep.catalog_entries.SHEET_COLUMNS` columns of the
grid), filters by every axis, and keeps filters, sort and page in the URL's fragment
(``index.html#physics.friction=0.2..0.5&colours=sunset&sort=-wall_time&page=2``), so a view
can be bookmarked and sent, and the run pages lead back to it. Each card shows the run's
thumbnail, palette and metrics with their units.

A run page shows the picture scaled to the window (a click shows it at 1:1, one image pixel
a screen pixel, where it was clicked; another click fits it again), links to the runs
before and after it in grid order (also the left and right arrow keys), its palette, its
metrics, the seamless tile of a pattern repeated 3 x 2, a run of several flips its flips'
pictures in a row, the formation animation of a run that recorded frames (through every
flip), and every value, parameter and provenance entry.

Everything is inline or relative: the pages work from ``file://`` with no network.
"""

from __future__ import annotations

import html
import json
from pathlib import Path
from typing import Any

from sandpic.sweep.catalog_entries import (
    METRIC_UNITS,
    PAGE,
    PREVIEW,
    SELECT_LIMIT,
    SHEET_COLUMNS,
    Entry,
    Grid,
    value_text,
)
from sandpic.sweep.compare import flatten
from sandpic.sweep.store import METRICS, metric_text

__all__ = ["CARD_METRICS", "write_index", "write_run_page"]

#: The metrics on each card of the index (the run pages and the sort menu have them all).
CARD_METRICS = ("wall_time", "grains", "peak_memory_mib")

_STYLE = """
body { font-family: sans-serif; margin: 1.5em; color: #222; background: #fafafa; }
h1 { font-size: 1.4em; margin: 0.3em 0; } h2 { font-size: 1.1em; margin-top: 1.4em; }
table { border-collapse: collapse; }
td, th { border: 1px solid #ccc; padding: 2px 6px; text-align: left; font-size: 0.9em; }
#controls { display: flex; flex-wrap: wrap; gap: 0.5em 2em; align-items: baseline; }
#filters label, #order label { margin-right: 1em; white-space: nowrap; }
#filters input[type=number], #filters input[type=text] { width: 6em; }
#pager { margin-top: 0.8em; }
#runs { margin-top: 1em; }
#runs.wall { display: flex; flex-wrap: wrap; gap: 12px; }
#runs.wall .run { width: 240px; }
#runs.grid { display: grid; gap: 10px; align-items: start; overflow-x: auto; }
.head, .rowhead { font-size: 0.8em; color: #444; overflow-wrap: anywhere; }
.head { align-self: end; } .rowhead { align-self: center; }
.run { background: #fff; border: 1px solid #ddd; padding: 6px; font-size: 0.8em; }
.run img { display: block; width: 100%; height: auto; }
.run .palette { display: block; height: 6px; margin-top: 3px; }
.run .metrics { color: #555; margin-top: 3px; }
.missing { height: 120px; background: #ccc; padding: 4px; box-sizing: border-box; }
.swatch { display: inline-block; width: 4.5em; height: 0.9em; vertical-align: middle;
  border: 1px solid #888; }
.view { overflow: auto; max-width: 100%; }
.view img { display: block; height: auto; cursor: zoom-in;
  width: min(100%, calc((100vh - 2em) * var(--aspect))); }
.view.up img { image-rendering: pixelated; }
.view.zoomed { max-height: 100vh; }
.view.zoomed img { width: auto; max-width: none; cursor: zoom-out; }
nav { margin-bottom: 0.5em; } nav a, nav span { margin-right: 1em; }
.hint { color: #666; font-size: 0.85em; }
.colours { display: flex; flex-wrap: wrap; gap: 1em; font-size: 0.85em; }
.flips { display: flex; gap: 0.6em; overflow-x: auto; padding-bottom: 0.4em; }
.flips figure { margin: 0; flex: none; text-align: center; font-size: 0.85em; }
.flips img { height: 9em; width: auto; image-rendering: pixelated; border: 1px solid #ccc; }
.colour span { display: block; width: 7em; height: 3.5em; border: 1px solid #888; }
"""

#: The index page's script: filters and sorts the runs (the JSON in ``#data``), keeps that
#: view in the URL's fragment, and builds one page of cards at a time, on the sweep's grid
#: or as a wall.
_INDEX_SCRIPT = r"""
const data = JSON.parse(document.getElementById('data').textContent);
const runs = data.runs, METRICS = data.metrics;
const inputs = Array.from(document.querySelectorAll('#filters select, #filters input'));
const order = document.getElementById('sort'), descending = document.getElementById('descending');
const box = document.getElementById('runs');
const PALETTE = /^#[0-9a-f]{6}( #[0-9a-f]{6})*$/;
let kept = runs, page = 0;
function swatch(text, className) {
  const colours = text.split(' '), n = colours.length;
  const span = document.createElement('span');
  span.className = className;
  span.title = text;
  span.style.background = 'linear-gradient(to right, ' + colours.map(
    (c, i) => c + ' ' + (100 * i / n) + '% ' + (100 * (i + 1) / n) + '%').join(', ') + ')';
  return span;
}
function lines(parent, pairs) {
  pairs.forEach(([key, v], i) => {
    if (i) parent.appendChild(document.createElement('br'));
    parent.appendChild(document.createTextNode(key + ' = '));
    parent.appendChild(PALETTE.test(v) ? swatch(v, 'swatch') : document.createTextNode(v));
  });
}
function number(v, unit) {
  if (v === null || v === undefined) return '-';
  if (unit === 's') {
    return (v < 10 ? v.toFixed(2) : v < 100 ? v.toFixed(1) : Math.round(v).toLocaleString('en'))
      + '\u00a0s';
  }
  if (unit === 'MiB') return Math.round(v).toLocaleString('en') + '\u00a0MiB';
  return Number.isInteger(v) ? v.toLocaleString('en') : v.toPrecision(3);
}
function card(run, withValues) {
  const div = document.createElement('div');
  div.className = 'run';
  div.dataset.id = run.id;
  div.dataset.values = JSON.stringify(run.values);
  if (run.pictured) {
    const a = document.createElement('a');
    a.href = 'runs/' + run.id + '.html' + location.hash;
    const img = document.createElement('img');
    img.src = 'thumbs/' + run.id + '.png';
    img.alt = 'run ' + run.id;
    img.loading = 'lazy';
    a.appendChild(img);
    div.appendChild(a);
    if (run.palette) div.appendChild(swatch(run.palette.join(' '), 'palette'));
  } else {
    const missing = document.createElement('div');
    missing.className = 'missing';
    missing.textContent = run.status;
    div.appendChild(missing);
  }
  if (withValues) {
    const caption = document.createElement('div');
    lines(caption, data.axes.map(key => [key, run.values[key]]));
    div.appendChild(caption);
  }
  if (run.metrics.some(v => v !== null)) {
    const metrics = document.createElement('div');
    metrics.className = 'metrics';
    metrics.textContent = data.card.map(i => number(run.metrics[i], METRICS[i][2]) + '\u00a0'
      + METRICS[i][1].replace(' ', '\u00a0')).join(' \u00b7 ');
    div.appendChild(metrics);
  }
  const id = document.createElement('div');
  id.textContent = run.id + ' \u00b7 ' + run.status;
  div.appendChild(id);
  return div;
}
function keeps(run, input) {
  const v = run.values[input.dataset.key];
  if (input.tagName === 'SELECT') return input.value === '*' || v === input.value;
  if (input.value === '') return true;
  if (input.dataset.bound === 'text') return v.includes(input.value);
  const x = Number(v), bound = Number(input.value);
  return input.dataset.bound === 'min' ? x >= bound : x <= bound;
}
function sortKey(run, name) {
  const m = METRICS.findIndex(([metric]) => metric === name);
  if (m >= 0) return run.metrics[m];
  const v = run.values[name], x = Number(v);
  if (v === undefined) return null;
  return v !== '' && Number.isFinite(x) ? x : v;
}
function sorted(list) {
  if (!order.value) return list;
  const sign = descending.checked ? -1 : 1;
  const keyed = list.map(run => [sortKey(run, order.value), run]);
  keyed.sort(([a], [b]) => {
    if (a === null || b === null) return (a === null) - (b === null);
    if (typeof a !== typeof b) return typeof a === 'number' ? -1 : 1;
    return sign * (a < b ? -1 : a > b ? 1 : 0);
  });
  return keyed.map(([, run]) => run);
}
function chunks(list, n) {
  const out = [];
  for (let i = 0; i < list.length; i += n) out.push(list.slice(i, i + n));
  return out.length ? out : [[]];
}
function onGrid() {
  return !order.value && data.rows.length > 1 && data.cols.length > 1;
}
function gridPages() {
  const rows = [...new Set(kept.map(run => run.r))].sort((a, b) => a - b);
  const cols = [...new Set(kept.map(run => run.c))].sort((a, b) => a - b);
  const colBlocks = chunks(cols, data.columns);
  const perPage = Math.max(1, Math.floor(data.page / Math.max(1, colBlocks[0].length)));
  const rowBlocks = chunks(rows, perPage);
  const rowBlock = new Map(rows.map((r, i) => [r, Math.floor(i / perPage)]));
  const colBlock = new Map(cols.map((c, i) => [c, Math.floor(i / data.columns)]));
  const blockOf = run => rowBlock.get(run.r) * colBlocks.length + colBlock.get(run.c);
  const used = new Set(kept.map(blockOf));
  const pages = [];
  rowBlocks.forEach((rb, i) => colBlocks.forEach((cb, j) => {
    if (used.has(i * colBlocks.length + j)) pages.push([rb, cb]);
  }));
  return pages.length ? pages : [[[], []]];
}
function showGrid([rows, cols]) {
  const at = new Map(kept.map(run => [run.r + ',' + run.c, run]));
  box.className = 'grid';
  box.style.gridTemplateColumns =
    'minmax(6em, max-content) repeat(' + cols.length + ', minmax(80px, 240px))';
  const cells = [document.createElement('div')];
  cols.forEach(c => {
    const head = document.createElement('div');
    head.className = 'head';
    lines(head, data.cols[c] || []);
    cells.push(head);
  });
  rows.forEach(r => {
    const head = document.createElement('div');
    head.className = 'rowhead';
    lines(head, data.rows[r] || []);
    cells.push(head);
    cols.forEach(c => {
      const run = at.get(r + ',' + c);
      cells.push(run ? card(run, false) : document.createElement('div'));
    });
  });
  box.replaceChildren(...cells);
}
function showWall(list) {
  box.className = 'wall';
  box.style.gridTemplateColumns = '';
  box.replaceChildren(...list.map(run => card(run, true)));
}
function state() {
  const p = new URLSearchParams();
  inputs.forEach(input => {
    const key = input.dataset.key, bound = input.dataset.bound;
    if (input.tagName === 'SELECT') {
      if (input.value !== '*') p.set(key, input.value);
    } else if (bound === 'text') {
      if (input.value) p.set(key, input.value);
    } else if (bound === 'min') {
      const high = inputs.find(i => i.dataset.key === key && i.dataset.bound === 'max').value;
      if (input.value || high) p.set(key, input.value + '..' + high);
    }
  });
  if (order.value) p.set('sort', (descending.checked ? '-' : '') + order.value);
  if (page) p.set('page', String(page + 1));
  return p.toString();
}
function restore() {
  const p = new URLSearchParams(location.hash.slice(1));
  inputs.forEach(input => {
    const v = p.get(input.dataset.key), bound = input.dataset.bound;
    if (input.tagName === 'SELECT') {
      input.value = v !== null && Array.from(input.options).some(o => o.value === v) ? v : '*';
    } else if (bound === 'text') {
      input.value = v || '';
    } else {
      const [low, high] = v === null ? ['', ''] : v.includes('..') ? v.split('..') : [v, v];
      input.value = (bound === 'min' ? low : high) || '';
    }
  });
  const sort = p.get('sort') || '';
  descending.checked = sort.startsWith('-');
  order.value = sort.replace(/^-/, '');
  if (order.selectedIndex < 0) order.value = '';
  page = Math.max(0, (parseInt(p.get('page'), 10) || 1) - 1);
}
function filter() {
  kept = sorted(runs.filter(run => inputs.every(input => keeps(run, input))));
}
function show() {
  const grid = onGrid();
  const pages = grid ? gridPages() : chunks(kept, data.page);
  page = Math.min(Math.max(page, 0), pages.length - 1);
  const s = state();
  if (s !== location.hash.slice(1)) {
    history.replaceState(null, '', location.href.split('#')[0] + (s ? '#' + s : ''));
  }
  if (grid) showGrid(pages[page]); else showWall(pages[page]);
  document.getElementById('count').textContent = kept.length + ' runs shown';
  document.getElementById('page').textContent = 'page ' + (page + 1) + ' of ' + pages.length;
  document.getElementById('prev').disabled = page === 0;
  document.getElementById('next').disabled = page >= pages.length - 1;
}
function apply() {
  page = 0;
  filter();
  show();
}
inputs.forEach(input => {
  input.addEventListener(input.tagName === 'SELECT' ? 'change' : 'input', apply);
});
order.addEventListener('change', apply);
descending.addEventListener('change', apply);
document.getElementById('prev').addEventListener('click', () => { page -= 1; show(); });
document.getElementById('next').addEventListener('click', () => { page += 1; show(); });
window.addEventListener('hashchange', () => { restore(); filter(); show(); });
restore();
filter();
show();
"""

#: A run page's script: click-to-zoom on its pictures, the index's view (the URL's
#: fragment) carried along its links, the arrow keys to the runs before and after.
_RUN_SCRIPT = r"""
document.querySelectorAll('.view').forEach(view => {
  const img = view.querySelector('img');
  const fit = () => view.classList.toggle(
    'up', !view.classList.contains('zoomed') && img.clientWidth > img.naturalWidth);
  img.addEventListener('load', fit);
  window.addEventListener('resize', fit);
  if (img.complete) fit();
  img.addEventListener('click', event => {
    const fx = event.offsetX / img.clientWidth, fy = event.offsetY / img.clientHeight;
    view.classList.toggle('zoomed');
    fit();
    if (view.classList.contains('zoomed')) {
      view.scrollLeft = fx * img.naturalWidth - event.offsetX;
      view.scrollTop = fy * img.naturalHeight - event.offsetY;
    }
  });
});
document.querySelectorAll('a[data-keep]').forEach(a => {
  a.href = a.getAttribute('href') + location.hash;
});
document.addEventListener('keydown', event => {
  if (event.altKey || event.ctrlKey || event.metaKey || event.shiftKey) return;
  const link = document.getElementById({ArrowLeft: 'prev', ArrowRight: 'next'}[event.key]);
  if (link && link.tagName === 'A') link.click();
});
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


def _sort_menu(axes: list[str]) -> str:
    """Sort by the sweep's grid (the default), by an axis or by a metric (with its unit)."""
    options = ['<option value="">sweep grid</option>']
    options += [f'<option value="{html.escape(k)}">{html.escape(k)}</option>' for k in axes]
    for name in METRICS:
        label, unit = METRIC_UNITS[name]
        shown = f"{label} ({unit})" if unit else label
        options.append(f'<option value="{name}">{html.escape(shown)}</option>')
    return (
        f'<div id="order"><label>sort by <select id="sort">{"".join(options)}</select></label>'
        f'<label><input type="checkbox" id="descending"> descending</label></div>'
    )


def _keys(doc: dict[str, Any], names: list[str]) -> list[str]:
    """The keys the axes ``names`` move."""
    by_name = {axis["name"]: axis["keys"] for axis in doc["axes"]}
    return [k for name in names for k in by_name.get(name, [])]


def _heads(cells: list[list[dict[str, Any] | None]], keys: list[str]) -> list[list[list[str]]]:
    """Per line of the grid (a row, or a column of the transposed cells), its values of
    ``keys`` as [key, value] pairs, read from a run in it."""
    heads = []
    for line in cells:
        record = next(c for c in line if c is not None) if any(line) else {}
        heads.append([[k, value_text(record.get(k))] for k in keys])
    return heads


def write_index(
    path: Path,
    doc: dict[str, Any],
    axes: list[str],
    grid: Grid,
    ordered: list[dict[str, Any]],
    entries: list[Entry],
    sheets: list[str],
    book: str | None,
) -> None:
    """Write ``index.html`` (module docstring): the runs ``ordered`` as the grid reads,
    ``entries`` the pictured ones, with links to the contact ``sheets`` and the ``book``."""
    pictured = {e.id: e for e in entries}
    where: dict[str, tuple[int, int]] = {}
    for i, line in enumerate(grid.cells):
        for j, c in enumerate(line):
            if c is not None:
                where[c["id"]] = (i, j)
    columns = [list(col) for col in zip(*grid.cells, strict=True)] if grid.cells else []
    data = {
        "page": PAGE,
        "columns": SHEET_COLUMNS,
        "axes": axes,
        "metrics": [[name, *METRIC_UNITS[name]] for name in METRICS],
        "card": [METRICS.index(name) for name in CARD_METRICS],
        "rows": _heads(grid.cells, _keys(doc, grid.row_axes)),
        "cols": _heads(columns, _keys(doc, [grid.col_axis] if grid.col_axis else [])),
        "runs": [
            {
                "id": record["id"],
                "values": {k: value_text(record.get(k)) for k in axes},
                "status": record["status"],
                "pictured": record["id"] in pictured,
                "r": where.get(record["id"], (len(grid.cells), 0))[0],
                "c": where.get(record["id"], (0, 0))[1],
                "metrics": [record.get(name) for name in METRICS],
                **({"palette": pictured[record["id"]].palette} if record["id"] in pictured else {}),
            }
            for record in ordered
        ],
    }
    text = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    filters = [
        _filter(key, list(dict.fromkeys(value_text(r.get(key)) for r in ordered))) for key in axes
    ]
    links = [
        f'<a href="{name}">{"contact sheet" if i == 0 else name[len("contact-sheet-") : -4]}</a>'
        for i, name in enumerate(sheets)
    ]
    if book:
        links.append(f'<a href="{book}">pattern book (PDF)</a>')
    title = html.escape(Path(doc["sweep"]).stem)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(
        f'<!doctype html>\n<html lang="en"><head><meta charset="utf-8">'
        f'<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>{title}: sandpic catalog</title><style>{_STYLE}</style></head><body>"
        f"<h1>{title}</h1><p>{html.escape(doc.get('description', ''))}</p>"
        f'<p>{" ".join(links)} · <span id="count"></span></p>'
        f'<div id="controls"><div id="filters">{"".join(filters)}</div>{_sort_menu(axes)}</div>'
        f'<div id="pager"><button id="prev">previous</button> <span id="page"></span> '
        f'<button id="next">next</button></div><div id="runs"></div>'
        f"<noscript>The run cards need JavaScript; the contact sheets do not.</noscript>"
        f'<script type="application/json" id="data">{text}</script>'
        f"<script>{_INDEX_SCRIPT}</script></body></html>\n",
        encoding="utf-8",
    )


def _swatch(colours: list[str], cls: str = "swatch") -> str:
    """Colours side by side in one span (a CSS gradient with hard stops)."""
    n = len(colours)
    stops = ", ".join(f"{c} {100 * i / n:g}% {100 * (i + 1) / n:g}%" for i, c in enumerate(colours))
    return (
        f'<span class="{cls}" title="{" ".join(colours)}" '
        f'style="background: linear-gradient(to right, {stops})"></span>'
    )


def _value(v: Any) -> str:
    """A value as HTML: a palette as swatches, anything else as text."""
    text = value_text(v)
    parts = text.split(" ")
    if parts and all(len(p) == 7 and p.startswith("#") for p in parts):
        try:
            [int(p[1:], 16) for p in parts]
        except ValueError:
            return html.escape(text)
        return _swatch(parts) + f" {html.escape(text)}"
    return html.escape(text)


def _table(items: dict[str, Any]) -> str:
    rows = "".join(
        f"<tr><th>{html.escape(str(k))}</th><td>{_value(v)}</td></tr>" for k, v in items.items()
    )
    return f"<table>{rows}</table>"


def _view(src: str, alt: str, shape: tuple[int, int], name: str) -> str:
    """A picture scaled to the window, zoomed to 1:1 by a click (``_RUN_SCRIPT``)."""
    h, w = shape
    return (
        f'<div class="view" id="{name}" style="--aspect: {w / h:.6f}">'
        f'<img src="{src}" alt="{html.escape(alt)}" width="{w}" height="{h}"></div>'
    )


def write_run_page(
    path: Path,
    entry: Entry,
    axes: list[str],
    around: tuple[str | None, str | None],
    count: int,
    index: int,
) -> None:
    """Write a pictured run's page (module docstring); ``around`` are the ids of the
    pictured runs before and after it in grid order, ``index`` its place among ``count``."""
    run_id, info = entry.id, entry.info
    before, after = around
    nav = ['<a id="up" data-keep href="../index.html">catalog</a>']
    nav.append(
        f'<a id="prev" data-keep href="{before}.html">&lsaquo; previous</a>'
        if before
        else '<span id="prev">&lsaquo; previous</span>'
    )
    nav.append(f"<span>run {index + 1} of {count}</span>")
    nav.append(
        f'<a id="next" data-keep href="{after}.html">next &rsaquo;</a>'
        if after
        else '<span id="next">next &rsaquo;</span>'
    )
    values = " · ".join(
        f"{html.escape(k)} = {_value(entry.record.get(k))}" for k in axes if k in entry.record
    )
    colours = "".join(
        f'<div class="colour"><span style="background: {c}"></span>C{i + 1} {c}<br>'
        f"rgb({int(c[1:3], 16)}, {int(c[3:5], 16)}, {int(c[5:7], 16)})</div>"
        for i, c in enumerate(entry.palette)
    )
    metrics = "".join(
        f"<tr><th>{html.escape(METRIC_UNITS.get(k, (k, ''))[0])}</th>"
        f"<td>{html.escape(metric_text(k, v))}</td></tr>"
        for k, v in info["metrics"].items()
    )
    parts = [
        f"<nav>{''.join(nav)}</nav><h1>run {run_id}</h1><p>{values}</p>",
        _view(f"../pictures/{run_id}.png", f"picture of run {run_id}", entry.shape, "picture"),
        '<p class="hint">Click the picture to see it at 1:1 (one pixel of the picture a '
        "pixel of the screen), again to fit it to the window; the arrow keys go to the runs "
        "before and after.</p>",
        f'<h2>Palette</h2><div class="colours">{colours}</div>' if colours else "",
        f"<h2>Metrics</h2><table>{metrics}</table>",
    ]
    if entry.tile is not None:
        th, tw = entry.tile
        across, down = PREVIEW
        parts += [
            f"<h2>Seamless tile, repeated {across} x {down}</h2>"
            f'<p>The tile (<a href="../tiles/{run_id}.png">tile alone, {tw} x {th} px</a>) '
            f"repeats along x without a seam: here {across} copies side by side and {down} "
            "stacked, so the joins can be judged.</p>",
            _view(
                f"../tiles/{run_id}-3x2.png",
                f"tile repeated {across} x {down}",
                (down * th, across * tw),
                "tile",
            ),
        ]
    if entry.flips:
        pictures = "".join(
            f'<figure><a href="../pictures/{run_id}-flip-{k}.png"><img '
            f'src="../pictures/{run_id}-flip-{k}.png" alt="flip {k} of run {run_id}" '
            f'width="{entry.shape[1]}" height="{entry.shape[0]}"></a>'
            f"<figcaption>flip {k}</figcaption></figure>"
            for k in range(1, entry.flips + 1)
        )
        parts += [
            f"<h2>Flips</h2><p>The frame turned over {entry.flips} times: each picture poured "
            "from the pile of the one before it, the last of them the picture above.</p>",
            f'<div class="flips">{pictures}</div>',
        ]
    if entry.animated:
        parts += [
            "<h2>Formation</h2><p>The grains falling and piling, recorded every "
            f"{html.escape(value_text(flatten(info['provenance']['params']).get('rendering.frame_cycles')))}"
            " cycles of release; the animation ends on the picture above.</p>",
            _view(
                f"../animations/{run_id}.gif",
                f"formation of run {run_id}",
                entry.shape,
                "animation",
            ),
        ]
    provenance = {k: v for k, v in info["provenance"].items() if k != "params"}
    parts += [
        f"<h2>Values</h2>{_table(info['values'])}",
        f"<h2>Grains</h2>{_table(info['grains'])}",
        f"<h2>Parameters</h2>{_table(flatten(info['provenance']['params']))}",
        f"<h2>Provenance</h2>{_table(provenance)}",
    ]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(
        f'<!doctype html>\n<html lang="en"><head><meta charset="utf-8">'
        f'<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>run {run_id}</title><style>{_STYLE}</style></head><body>"
        f"{''.join(parts)}<script>{_RUN_SCRIPT}</script></body></html>\n",
        encoding="utf-8",
    )
