"""The pattern book: one printable PDF of a catalog (``sandpic catalog --pdf``).

Pages are A4 landscape, drawn at :data:`DPI` dots per inch. First the contact sheets (one
page each, the grid of :func:`~sandpic.sweep.catalog.layout`, drawn from the full pictures
at the page's resolution), then a page per pictured run in grid order: its picture as
large as the page allows (whole multiples of its pixels when it is enlarged, so grains stay
sharp; a pattern's without the blank background above it, as on the sheets), the seamless
tile of a pattern repeated 3 x 2 under it, and beside it the run's values, its palette as
swatches with their ``#rrggbb`` and RGB codes, and its metrics with their units.

Pillow writes the PDF (each page an image, JPEG at quality :data:`QUALITY`, no chroma
subsampling). The pages are drawn one at a time as the writer asks for them
(:class:`_Pages`), so a book of many runs never holds more than one page in memory.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw, ImageFont

from sandpic.files import write_atomic
from sandpic.sweep.catalog_entries import (
    METRIC_UNITS,
    PREVIEW,
    Entry,
    Grid,
    is_pattern,
    palette_codes,
    sheet_blocks,
    without_background,
)
from sandpic.sweep.catalog_sheet import contact_sheet
from sandpic.sweep.store import metric_text

__all__ = ["DPI", "PAGE_SIZE", "Layout", "run_page", "sheet_page", "write_book"]

#: Dots per inch of the pages, and their size in pixels: A4 landscape (297 x 210 mm).
DPI = 150
PAGE_SIZE = (round(297 / 25.4 * DPI), round(210 / 25.4 * DPI))
#: JPEG quality of the pages in the PDF.
QUALITY = 92
MARGIN = round(12 / 25.4 * DPI)
SIDEBAR = 470
GAP = 36
INK = (30, 30, 30)
GREY = (110, 110, 110)
PAPER = (255, 255, 255)


def _font(size: int) -> Any:
    return ImageFont.load_default(size)


@dataclass
class Layout:
    """Where a page put things, in page pixels ``(left, top, right, bottom)``: the
    picture, the tile preview (pattern runs), the swatches (with their colours)."""

    picture: tuple[int, int, int, int] | None = None
    tile: tuple[int, int, int, int] | None = None
    swatches: list[tuple[tuple[int, int, int, int], str]] = field(default_factory=list)


def _fit(picture: Image.Image, width: int, height: int) -> Image.Image:
    """The picture as large as fits ``width x height``: enlarged by a whole factor
    (nearest neighbour: every grain a sharp square), or reduced (Lanczos)."""
    scale = min(width / picture.width, height / picture.height)
    if scale >= 1:
        k = math.floor(scale)
        return picture.resize((picture.width * k, picture.height * k), Image.Resampling.NEAREST)
    size = (max(1, round(picture.width * scale)), max(1, round(picture.height * scale)))
    return picture.resize(size, Image.Resampling.LANCZOS)


def _header(draw: ImageDraw.ImageDraw, title: str, note: str) -> int:
    """The page's title and a grey note above the content; returns where content starts."""
    draw.text((MARGIN, MARGIN), title, fill=INK, font=_font(40))
    draw.text((MARGIN, MARGIN + 54), note, fill=GREY, font=_font(22))
    return MARGIN + 100


def sheet_page(title: str, note: str, sheet: Image.Image) -> Image.Image:
    """A page holding a contact sheet under a title."""
    page = Image.new("RGB", PAGE_SIZE, PAPER)
    top = _header(ImageDraw.Draw(page), title, note)
    fitted = _fit(sheet, PAGE_SIZE[0] - 2 * MARGIN, PAGE_SIZE[1] - top - MARGIN)
    page.paste(fitted, (MARGIN, top))
    return page


def _value_line(draw: ImageDraw.ImageDraw, x: int, y: int, key: str, value: Any) -> int:
    """``key = value`` at (x, y), a palette as swatches; returns the next line's y."""
    font = _font(22)
    draw.text((x, y), f"{key} =", fill=INK, font=font)
    x += int(font.getlength(f"{key} = "))
    colours = palette_codes(value)
    if colours:
        for c in colours:
            box = (x, y + 2, x + 34, y + 26)
            draw.rectangle(box, fill=c, outline=INK)
            x += 40
        return y + 34
    text = value if isinstance(value, str) else str(value)
    room = PAGE_SIZE[0] - MARGIN - x
    while text and font.getlength(text) > room:
        text = text[:-2] + "…"
    draw.text((x, y), text, fill=INK, font=font)
    return y + 32


def run_page(
    entry: Entry,
    axes: Sequence[str],
    picture: Image.Image,
    preview: Image.Image | None,
    note: str,
) -> tuple[Image.Image, Layout]:
    """A run's page (module docstring) and where its parts are."""
    page = Image.new("RGB", PAGE_SIZE, PAPER)
    draw = ImageDraw.Draw(page)
    top = _header(draw, f"run {entry.id}", note)
    layout = Layout()
    width = PAGE_SIZE[0] - 2 * MARGIN - SIDEBAR - GAP
    height = PAGE_SIZE[1] - top - MARGIN
    picture_height = height if preview is None else round(height * 0.58)
    fitted = _fit(picture, width, picture_height)
    page.paste(fitted, (MARGIN, top))
    layout.picture = (MARGIN, top, MARGIN + fitted.width, top + fitted.height)
    if preview is not None:
        across, down = PREVIEW
        y = top + fitted.height + 24
        draw.text(
            (MARGIN, y),
            f"seamless tile, repeated {across} x {down}",
            fill=GREY,
            font=_font(20),
        )
        y += 30
        tile = _fit(preview, width, PAGE_SIZE[1] - MARGIN - y)
        page.paste(tile, (MARGIN, y))
        layout.tile = (MARGIN, y, MARGIN + tile.width, y + tile.height)

    x, y = PAGE_SIZE[0] - MARGIN - SIDEBAR, top
    heading = _font(26)
    draw.text((x, y), "Values", fill=INK, font=heading)
    y += 40
    for key in axes:
        if key in entry.record:
            y = _value_line(draw, x, y, key, entry.record[key])
    y += 18
    if entry.palette:
        draw.text((x, y), "Palette", fill=INK, font=heading)
        y += 40
        size, step = 96, (SIDEBAR - 96) // max(1, len(entry.palette) - 1)
        step = min(step, size + 24)
        small = _font(17)
        for i, colour in enumerate(entry.palette):
            box = (x + i * step, y, x + i * step + size, y + size)
            draw.rectangle(box, fill=colour, outline=INK)
            layout.swatches.append((box, colour))
            rgb = tuple(int(colour[k : k + 2], 16) for k in (1, 3, 5))
            draw.text((box[0], y + size + 6), f"C{i + 1} {colour}", fill=INK, font=small)
            draw.text((box[0], y + size + 28), "{} {} {}".format(*rgb), fill=GREY, font=small)
        y += size + 70
    draw.text((x, y), "Metrics", fill=INK, font=heading)
    y += 40
    font = _font(20)
    for name, value in entry.info["metrics"].items():
        label = METRIC_UNITS.get(name, (name, ""))[0]
        draw.text((x, y), f"{label}: {metric_text(name, value)}", fill=INK, font=font)
        y += 28
    h, w = entry.shape
    mm = 25.4 / DPI
    note = f"picture {w} x {h} px, printed {fitted.width * mm:.0f} x {fitted.height * mm:.0f} mm"
    if picture.height < h:
        note += f";\nthe blank {h - picture.height} px above the pattern left out"
    draw.multiline_text((x, y + 16), note, fill=GREY, font=font, spacing=8)
    return page, layout


class _Pages(Image.Image):
    """The pages as one multi-frame image whose frames are drawn when Pillow seeks to
    them (an image plugin's way of being lazy), for Pillow's PDF writer: one page in
    memory at a time."""

    def __init__(self, pages: Sequence[Callable[[], Image.Image]]) -> None:
        super().__init__()
        self._pages = pages
        self.n_frames = len(pages)
        self._frame = -1
        self.seek(0)

    def seek(self, frame: int) -> None:
        if not 0 <= frame < self.n_frames:
            raise EOFError("no such page")
        if frame != self._frame:
            page = self._pages[frame]()
            self.im, self._mode, self._size = page.im, page.mode, page.size
            self._frame = frame

    def tell(self) -> int:
        return self._frame


def _picture(out: Path, entry: Entry, crop: bool) -> Image.Image:
    with Image.open(out / "pictures" / f"{entry.id}.png") as image:
        picture = np.asarray(image.convert("RGB"))
    return Image.fromarray(without_background(picture) if crop else picture)


def write_book(
    path: Path,
    doc: dict[str, Any],
    axes: Sequence[str],
    grid: Grid,
    entries: Sequence[Entry],
    out: Path,
) -> int:
    """Write the pattern book of the catalog in ``out`` (its ``pictures/`` and
    ``tiles/``) to ``path``, atomically; returns its number of pages."""
    name = Path(doc["sweep"]).stem
    by_id = {e.id: e for e in entries}
    crop = {e.id: is_pattern(e.info["provenance"]["params"]) for e in entries}
    shapes = []  # the thumbnails have the shape of what the sheets show
    for e in entries:
        with Image.open(out / "thumbs" / f"{e.id}.png") as image:
            shapes.append(image.size)
    aspect = max((h / w for w, h in shapes), default=1.0)
    blocks = [
        (i, part)
        for i, (_, part) in enumerate(sheet_blocks(grid))
        if i == 0 or any(c and c["id"] in by_id for row in part.cells for c in row)
    ]

    def thumbnail(run_id: str) -> NDArray[np.uint8] | None:
        entry = by_id.get(run_id)
        return np.asarray(_picture(out, entry, crop[run_id])) if entry else None

    def sheet(k: int, part: Grid) -> Callable[[], Image.Image]:
        def draw() -> Image.Image:
            columns = max(1, len(part.col_labels))
            cell = max(60, min(600, (PAGE_SIZE[0] - 2 * MARGIN) // columns - 40))
            drawn = contact_sheet(part, thumbnail, aspect, cell_width=cell, font_size=18)
            rows = ", ".join(part.row_axes) or "-"
            note = (
                f"{doc.get('description', '')}  ·  {len(entries)} runs pictured  ·  "
                f"rows: {rows}  ·  columns: {part.col_axis or '-'}"
            )
            if len(blocks) > 1:
                note += f"  ·  sheet {k + 1} of {len(blocks)}"
            return sheet_page(f"{name}: pattern book", note, Image.fromarray(drawn))

        return draw

    def run(i: int, entry: Entry) -> Callable[[], Image.Image]:
        def draw() -> Image.Image:
            preview = None
            if entry.tile is not None:
                with Image.open(out / "tiles" / f"{entry.id}-3x2.png") as image:
                    preview = image.convert("RGB")
            picture = _picture(out, entry, crop[entry.id])
            note = f"{name}  ·  run {i + 1} of {len(entries)}  ·  page {len(blocks) + i + 1}"
            return run_page(entry, axes, picture, preview, note)[0]

        return draw

    pages = [sheet(k, part) for k, (_, part) in enumerate(blocks)]
    pages += [run(i, e) for i, e in enumerate(entries)]
    book = _Pages(pages)
    write_atomic(
        path,
        lambda tmp: book.save(
            tmp,
            format="PDF",
            save_all=True,
            resolution=float(DPI),
            quality=QUALITY,
            subsampling=0,
            title=f"{name}: pattern book",
        ),
    )
    return len(pages)
