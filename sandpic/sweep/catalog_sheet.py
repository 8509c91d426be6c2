"""Contact sheets: the pictures of a :class:`~sandpic.sweep.catalog_entries.Grid` drawn in
equal cells with labelled rows and columns, like scikit-image's ``montage`` (equal cells,
a padding, a fill colour for missing cells).

:mod:`sandpic.sweep.catalog` writes them as PNG files, the pattern book
(:mod:`sandpic.sweep.catalog_pdf`) draws them on its first pages. Palettes in the labels
are drawn as swatches; labels too long for their room are cut short with an ellipsis
(those of zip axes are long; the HTML catalog shows them whole).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw, ImageFont

from sandpic.sweep.catalog_entries import Grid

__all__ = ["THUMB_WIDTH", "contact_sheet", "fit_to_cell"]

#: Width of a contact-sheet cell and of an HTML thumbnail, px.
THUMB_WIDTH = 240
#: Padding between contact-sheet cells, px, and the colours of the sheet.
PADDING = 8
SHEET_FILL = (255, 255, 255)
MISSING_FILL = (200, 200, 200)
TEXT = (30, 30, 30)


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
            sheet.paste(fit_to_cell(picture, cell_w, cell_h), (x, y))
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


def fit_to_cell(picture: NDArray[np.uint8], width: int, height: int) -> Image.Image:
    """The picture scaled to fit ``width x height``, top-left aligned on the sheet fill."""
    image = Image.fromarray(picture)
    scale = min(width / image.width, height / image.height)
    size = (max(1, round(image.width * scale)), max(1, round(image.height * scale)))
    cell = Image.new("RGB", (width, height), SHEET_FILL)
    cell.paste(image.resize(size, Image.Resampling.LANCZOS), (0, 0))
    return cell
