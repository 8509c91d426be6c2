"""The catalog: grid layout, contact sheet, seamless tiles, and the HTML pages in a real
headless browser (Debian's chromium through its chromedriver)."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import xarray as xr
from PIL import Image

from benchmarks import bench_plan
from sandpic.scene import PALETTES
from sandpic.sweep.browse import records
from sandpic.sweep.catalog import contact_sheet, layout, seamless_tile
from sandpic.sweep.plan import plan_sweep
from sandpic.sweep.spec import load_sweep
from sandpic.sweep.store import Store
from sandpic.sweep.task import compute
from tests.helpers import sandpic

CHROMIUM, CHROMEDRIVER = shutil.which("chromium"), shutil.which("chromedriver")


@pytest.fixture
def catalog(results: Store, tmp_path: Path) -> Path:
    out = tmp_path / "catalog"
    done = sandpic("catalog", results.root, "-o", out, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    return out


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    if CHROMIUM is None or CHROMEDRIVER is None:
        pytest.fail("needs Debian's chromium and chromium-driver (./test installs them)")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    yield driver
    driver.quit()


def severe(driver: Any) -> list[dict[str, Any]]:
    return [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]


def test_layout_puts_the_last_axis_on_columns(results: Store) -> None:
    rows = records(results)
    axes = {"physics.friction": ("physics.friction",), "seed": ("seed",)}
    grid = layout(rows, axes, row=None, col=None)
    assert grid.col_labels == ["seed=1", "seed=2"]
    assert grid.row_labels == ["physics.friction=0.2", "physics.friction=0.9"]
    assert [[c["id"] for c in row] for row in grid.cells] == [
        [r["id"] for r in rows[:2]],
        [r["id"] for r in rows[2:]],
    ]
    flipped = layout(rows, axes, row="seed", col="physics.friction")
    assert flipped.row_labels == ["seed=1", "seed=2"] and flipped.cells[0][1] is rows[2]
    zipped = layout(rows, {"both": ("physics.friction", "seed")}, row=None, col="both")
    assert zipped.row_labels == [""] and len(zipped.col_labels) == 4
    assert zipped.col_labels[0] == "physics.friction=0.2, seed=1"


def test_contact_sheet_holds_every_picture(results: Store, catalog: Path) -> None:
    sheet = np.asarray(Image.open(catalog / "contact-sheet.png"))
    thumbs = sorted((catalog / "thumbs").glob("*.png"))
    assert len(thumbs) == 3  # the failed run has none
    assert sheet.shape[1] > 2 * 240 and sheet.shape[0] > 2 * 160
    for thumb in thumbs:  # each thumbnail is in the sheet, pixel for pixel
        t = np.asarray(Image.open(thumb))
        ys, xs = np.nonzero((sheet == t[0, 0]).all(axis=2))
        assert any(
            sheet[y : y + t.shape[0], x : x + t.shape[1]].shape == t.shape
            and (sheet[y : y + t.shape[0], x : x + t.shape[1]] == t).all()
            for y, x in zip(ys.tolist(), xs.tolist(), strict=True)
        ), thumb.name


def test_palettes_are_swatches_on_the_contact_sheet() -> None:
    """A palette given as RGB lists labels its row or column as ``#rrggbb`` codes, drawn
    on the contact sheet as squares of its colours, not as lists of numbers."""
    palettes = [[[28, 40, 80], [200, 60, 50], [240, 200, 90], [245, 240, 225]], "sunset"]
    rows = [
        {"id": f"{k:016x}", "colours": c, "seed": s, "status": "failed"}
        for k, (c, s) in enumerate((c, s) for s in (1, 2) for c in palettes)
    ]
    grid = layout(rows, {"seed": ("seed",), "colours": ("colours",)}, row=None, col=None)
    assert grid.col_labels == ["colours=#1c2850 #c83c32 #f0c85a #f5f0e1", "colours=sunset"]
    sheet = contact_sheet(grid, lambda run_id: None, 0.5)
    head = sheet[:20, :240]  # the first column's label
    for colour in ([28, 40, 80], [200, 60, 50], [240, 200, 90], [245, 240, 225]):
        assert (head == colour).all(axis=2).sum() >= 60, colour  # a square of it
    assert not (sheet[:20, 248:] == [28, 40, 80]).all(axis=2).any()  # "sunset": text


def test_seamless_tile_continues_itself() -> None:
    rng = np.random.default_rng(0)
    # slanted strata 37 px wide: the tile's period (896 px) is not a multiple of 37
    x = np.arange(1000)
    stripes = (x[None, :] + 2 * np.arange(200)[:, None]) // 37 % 3 * 100
    noise = rng.integers(0, 5, (200, 1000))
    picture = np.repeat((stripes + noise)[..., None], 3, axis=2).astype(np.uint8)
    tile = seamless_tile(picture)
    assert tile.shape == (200, 896, 3)

    def jump(left: np.ndarray, right: np.ndarray) -> float:
        return float(np.abs(left.astype(int) - right.astype(int)).mean())

    inner = np.mean([jump(tile[:, j], tile[:, j + 1]) for j in range(tile.shape[1] - 1)])
    naive = picture[:, 20:916]  # the same columns, cut straight
    assert jump(naive[:, -1], naive[:, 0]) > 5 * inner  # a straight cut shows a seam
    assert jump(tile[:, -1], tile[:, 0]) < 2 * inner  # the quilted one does not


def test_catalog_is_offline(catalog: Path) -> None:
    for page in [catalog / "index.html", *sorted((catalog / "runs").glob("*.html"))]:
        text = page.read_text()
        assert not re.search(r"""(src|href)=["']?(https?:)?//""", text), page
        assert "<script src" not in text and "@import" not in text and "url(" not in text


def card_metrics(text: str) -> tuple[float, int, float]:
    """A card's metrics line: wall time (s), grains, peak memory (MiB)."""
    found = re.fullmatch(r"([\d.]+) s wall time · ([\d,]+) grains · ([\d,]+) MiB peak memory", text)
    assert found, text
    return float(found[1]), int(found[2].replace(",", "")), float(found[3].replace(",", ""))


def test_catalog_in_a_real_browser(browser: Any, results: Store, catalog: Path) -> None:
    """The index lays the cards on the sweep's grid (friction down, seed across, as the
    contact sheet), each with its metrics and their units; filters and sort live in the
    URL, so a link opens the same view."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import Select

    driver = browser
    rows = records(results)
    index = (catalog / "index.html").as_uri()
    driver.get(index)
    assert severe(driver) == []
    assert driver.find_element(By.ID, "runs").get_attribute("class") == "grid"
    heads = [e.text for e in driver.find_elements(By.CSS_SELECTOR, "#runs .head")]
    assert heads == ["seed = 1", "seed = 2"]
    side = [e.text for e in driver.find_elements(By.CSS_SELECTOR, "#runs .rowhead")]
    assert side == ["physics.friction = 0.2", "physics.friction = 0.9"]
    cards = driver.find_elements(By.CSS_SELECTOR, ".run")
    assert [c.get_attribute("data-id") for c in cards] == [r["id"] for r in rows]
    # the grid's cells: each card sits under its column's head and beside its row's
    for card, record in zip(cards, rows, strict=True):
        x, y = card.rect["x"], card.rect["y"]
        head = heads.index(f"seed = {record['seed']}")
        row = side.index(f"physics.friction = {record['physics.friction']}")
        column_x = driver.find_elements(By.CSS_SELECTOR, "#runs .head")[head].rect["x"]
        row_y = driver.find_elements(By.CSS_SELECTOR, "#runs .rowhead")[row].rect
        assert abs(x - column_x) < 2 and y <= row_y["y"] <= y + card.rect["height"]
    thumbs = driver.find_elements(By.CSS_SELECTOR, ".run img")
    assert len(thumbs) == 3  # one per stored run, the failed one shows its status
    assert all(driver.execute_script("return arguments[0].naturalWidth", t) > 0 for t in thumbs)
    for card, record in zip(cards, rows, strict=True):
        shown = card.find_elements(By.CSS_SELECTOR, ".metrics")
        if record["status"] != "done":
            assert shown == [] and "failed" in card.text
            continue
        wall, grains, peak = card_metrics(shown[0].text)
        assert abs(wall - record["wall_time"]) <= 0.005 and grains == record["grains"] == 1200
        assert abs(peak - record["peak_memory_mib"]) <= 0.5
    assert driver.find_element(By.ID, "page").text == "page 1 of 1"

    select = Select(driver.find_element(By.CSS_SELECTOR, 'select[data-key="physics.friction"]'))
    select.select_by_visible_text("0.9")
    shown = driver.find_elements(By.CSS_SELECTOR, ".run")
    assert len(shown) == 2 and all(c.is_displayed() for c in shown)
    assert all('"physics.friction":"0.9"' in c.get_attribute("data-values") for c in shown)
    assert "2 runs shown" in driver.find_element(By.ID, "count").text
    assert driver.current_url == index + "#physics.friction=0.9"
    select.select_by_visible_text("all")
    assert len(driver.find_elements(By.CSS_SELECTOR, ".run")) == 4
    assert driver.current_url == index

    # a view sent as a link: filters and sort read from the URL
    driver.get(index + "#seed=2&sort=-wall_time")
    assert severe(driver) == []
    assert (
        Select(
            driver.find_element(By.CSS_SELECTOR, 'select[data-key="seed"]')
        ).first_selected_option.text
        == "2"
    )
    assert driver.find_element(By.ID, "sort").get_attribute("value") == "wall_time"
    assert driver.find_element(By.ID, "descending").is_selected()
    assert driver.find_element(By.ID, "runs").get_attribute("class") == "wall"
    seed2 = [r for r in rows if r["seed"] == 2]
    slow_first = sorted(
        seed2, key=lambda r: (r["wall_time"] is None, -(r["wall_time"] or 0.0))
    )  # the failed run has no time: last
    cards = driver.find_elements(By.CSS_SELECTOR, ".run")
    assert [c.get_attribute("data-id") for c in cards] == [r["id"] for r in slow_first]
    assert "seed = 2" in cards[0].text and "physics.friction = " in cards[0].text
    # sorting by hand shows in the URL; the run pages keep the view for the way back
    Select(driver.find_element(By.ID, "sort")).select_by_visible_text("grains")
    driver.find_element(By.ID, "descending").click()
    assert driver.current_url == index + "#seed=2&sort=grains"
    link = driver.find_element(By.CSS_SELECTOR, ".run a")
    assert link.get_attribute("href").endswith(".html#seed=2&sort=grains")
    link.click()
    assert driver.find_element(By.ID, "up").get_attribute("href") == index + "#seed=2&sort=grains"


def test_run_page_zooms_and_links_its_neighbours(
    browser: Any, results: Store, catalog: Path
) -> None:
    """A run page: the picture fills the window (enlarged pixel for pixel: the tiny
    60 x 40 scene) and a click shows it at 1:1; previous and next follow the grid's
    order among the pictured runs, also by the arrow keys; a run without frames has
    no animation."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    driver = browser
    driver.set_window_size(1000, 800)
    done = [r["id"] for r in records(results) if r["status"] == "done"]
    driver.get((catalog / "runs" / f"{done[0]}.html").as_uri())
    assert severe(driver) == []
    view = driver.find_element(By.ID, "picture")
    picture = view.find_element(By.TAG_NAME, "img")
    assert picture == driver.find_element(By.CSS_SELECTOR, "img")  # the page's first image

    def size() -> list[int]:
        return driver.execute_script(
            "const i = arguments[0]; return [i.clientWidth, i.clientHeight, i.naturalWidth, "
            "window.innerWidth, window.innerHeight]",
            picture,
        )

    width, height, natural, window_w, window_h = size()
    assert natural == 60 and width > 10 * natural  # fitted to the window...
    assert width <= window_w and height <= window_h  # ...and wholly inside it
    assert "up" in view.get_attribute("class")  # enlarged pixels stay sharp
    assert picture.value_of_css_property("cursor") == "zoom-in"
    picture.click()
    assert size()[:2] == [60, 40] and "zoomed" in view.get_attribute("class")
    picture.click()
    assert size()[0] == width

    assert driver.find_element(By.ID, "prev").tag_name == "span"  # the first has none
    assert driver.find_element(By.ID, "next").get_attribute("href").endswith(f"{done[1]}.html")
    assert "run 1 of 3" in driver.page_source
    driver.find_element(By.TAG_NAME, "body").send_keys(Keys.ARROW_RIGHT)
    assert driver.current_url.endswith(f"runs/{done[1]}.html")
    driver.find_element(By.ID, "next").click()
    assert driver.current_url.endswith(f"runs/{done[2]}.html")
    assert driver.find_element(By.ID, "next").tag_name == "span"
    driver.find_element(By.TAG_NAME, "body").send_keys(Keys.ARROW_LEFT)
    assert driver.current_url.endswith(f"runs/{done[1]}.html")
    assert "physics.friction" in driver.page_source and "git_commit" in driver.page_source
    assert "Formation" not in driver.page_source and not (catalog / "animations").exists()
    metrics = driver.find_element(By.XPATH, "//h2[text()='Metrics']/following-sibling::table")
    assert re.search(r"wall time \d+\.\d\d s", metrics.text)
    assert re.search(r"peak memory [\d,]+ MiB", metrics.text)


#: A small Fig. 18 (pattern rows over strips, mirrored; heightfield): 240 x 160, 14,400 grains,
#: a frame every 2 cycles.
PATTERN = """
seed = 1
colours = [[28, 40, 80], [200, 60, 50], [240, 200, 90], [245, 240, 225]]
[window]
width = 240
height = 160
init_height = 60
[initialization]
tessellation = "strips"
cell_height = [3, 8]
[segmentation]
method = "pattern"
separator = 2
[[segmentation.rows]]
semi_major = [20, 12]
eccentricity = [0.5, 0.7]
[[segmentation.rows]]
semi_major = [14, 8]
eccentricity = [0.6, 0.8]
[physics]
model = "heightfield"
[rendering]
mirror = true
background = [245, 240, 225]
frame_cycles = 2
"""


@pytest.fixture(scope="module")
def patterns(tmp_path_factory: pytest.TempPathFactory) -> tuple[Store, Path]:
    """Real runs of the pattern scene and of the same scene cut into random ellipses
    (two seeds each), stored, and ``sandpic catalog --pdf`` of them (read only by the
    tests)."""
    tmp_path = tmp_path_factory.mktemp("patterns")
    (tmp_path / "pattern.toml").write_text(PATTERN)
    (tmp_path / "s.toml").write_text(
        'scene = "pattern.toml"\n[grid]\n"segmentation.method" = ["pattern", "ellipses"]\n'
        "seed = [1, 2]\n"
    )
    plan = plan_sweep(load_sweep(tmp_path / "s.toml"))
    store = Store(tmp_path / "results" / "s")
    store.write_plan(plan)
    for run in plan.runs:
        store.write_run(compute(str(run.scene.source), run.values, run.id))
    out = tmp_path / "catalog"
    done = sandpic("catalog", store.root, "-o", out, "--pdf", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "pattern-book.pdf (5 pages); 4 of 4 runs pictured, 2 pattern tiles, 4 animations" in (
        done.stderr
    )
    return store, out


def test_pattern_runs_get_tiles_that_repeat_along_x(patterns: tuple[Store, Path]) -> None:
    """Only the pattern runs get ``tiles/<id>.png``, linked from their page. Each tile is
    its run's picture less the sky rows, the wall margins (a fiftieth of the width) and
    ``overlap`` columns, with every row's first ``overlap`` columns quilted: the columns
    that follow the tile's end in the picture up to a cut, then the picture's own, the cut
    moving at most one column from row to row. So each row runs on from the tile's last
    column into its first as it does in the picture."""
    store, out = patterns
    rows = records(store)
    pattern_ids = {r["id"] for r in rows if r["segmentation.method"] == "pattern"}
    tiles = sorted(p.stem for p in (out / "tiles").glob("*.png"))
    assert tiles == sorted([*pattern_ids, *(f"{i}-3x2" for i in pattern_ids)])
    for r in rows:
        page = (out / "runs" / f"{r['id']}.html").read_text()
        assert (f'href="../tiles/{r["id"]}.png"' in page) == (r["id"] in pattern_ids)
        assert (f'src="../tiles/{r["id"]}-3x2.png"' in page) == (r["id"] in pattern_ids)
    for run_id in pattern_ids:
        with xr.open_dataset(store.run_path(run_id), engine="h5netcdf") as ds:
            picture = ds.image.values
        tile = np.asarray(Image.open(out / "tiles" / f"{run_id}.png"))
        # the preview: the tile 3 across and 2 down, edge to edge
        preview = np.asarray(Image.open(out / "tiles" / f"{run_id}-3x2.png"))
        assert np.array_equal(preview, np.tile(tile, (2, 3, 1)))
        margin, overlap = 240 // 50, (240 - 2 * (240 // 50)) // 8
        period = 240 - 2 * margin - overlap
        sky = int(np.argmin((picture == picture[0, 0]).all(axis=(1, 2))))
        assert 0 < sky < 160 and tile.shape == (160 - sky, period, 3)
        inner = picture[sky:, margin : 240 - margin]
        assert np.array_equal(tile[:, overlap:], inner[:, overlap:period])
        cuts = []
        for y in range(tile.shape[0]):
            fits = [
                c
                for c in range(overlap + 1)
                if np.array_equal(tile[y, :c], inner[y, period : period + c])
                and np.array_equal(tile[y, c:overlap], inner[y, c:overlap])
            ]
            assert fits, f"row {y} of tile {run_id} is not a cut between the two"
            cuts.append(fits)
        # some choice of cuts moves by at most one column a row (rows where the two agree
        # allow several): walk them top to bottom
        reachable = set(cuts[0])
        for fits in cuts[1:]:
            reachable = {c for c in fits if any(abs(c - p) <= 1 for p in reachable)}
            assert reachable, f"the cut of tile {run_id} jumps"
        # and the seam does not show: from the last column to the first the colours change
        # about as much as between neighbouring columns (grainy sand: ~40 levels), less than
        # across a straight cut of the same columns (1.6-2.2 times that on these runs)
        inner_jump = np.mean([jump(tile[:, j], tile[:, j + 1]) for j in range(period - 1)])
        seam, straight = jump(tile[:, -1], tile[:, 0]), jump(inner[:, period - 1], inner[:, 0])
        assert seam < 1.3 * inner_jump and seam < straight, (seam, inner_jump, straight)


def jump(left: np.ndarray, right: np.ndarray) -> float:
    """Mean absolute difference of two columns of pixels."""
    return float(np.abs(left.astype(int) - right.astype(int)).mean())


def test_pattern_thumbnails_leave_out_the_blank_background(
    patterns: tuple[Store, Path],
) -> None:
    """A pattern run's thumbnail (and contact-sheet cell) starts where the sand does;
    the other runs' keep their whole window."""
    store, out = patterns
    for r in records(store):
        with xr.open_dataset(store.run_path(r["id"]), engine="h5netcdf") as ds:
            picture = ds.image.values
        thumb = np.asarray(Image.open(out / "thumbs" / f"{r['id']}.png"))
        blank = int(np.argmin((picture == picture[0, 0]).all(axis=(1, 2))))
        if r["segmentation.method"] == "pattern":
            assert blank > 20 and np.array_equal(thumb, picture[blank:])  # 240 wide: 1:1
        else:
            assert np.array_equal(thumb, picture)


def test_animations_end_on_the_picture(patterns: tuple[Store, Path]) -> None:
    """Every run recorded frames: its animation plays them, then the picture itself
    (mirrored: the recorded frames are not), held longest."""
    store, out = patterns
    for r in records(store):
        with xr.open_dataset(store.run_path(r["id"]), engine="h5netcdf") as ds:
            picture, frames = ds.image.values, ds.frames.values
        assert not np.array_equal(frames[-1], picture)  # hole filling and mirroring
        with Image.open(out / "animations" / f"{r['id']}.gif") as gif:
            assert gif.n_frames == frames.shape[0] + 1 >= 4 and gif.info["loop"] == 0
            gif.seek(0)
            assert np.array_equal(np.asarray(gif.convert("RGB")), frames[0])
            durations = []
            for k in range(gif.n_frames):
                gif.seek(k)
                durations.append(gif.info["duration"])
            assert np.array_equal(np.asarray(gif.convert("RGB")), picture)
        assert durations[:-1] == [100] * frames.shape[0] and durations[-1] == 2000


def test_a_pattern_runs_page_shows_its_tile_and_formation(
    browser: Any, patterns: tuple[Store, Path]
) -> None:
    """In a real browser, a pattern run's page loads its tile repeated 3 x 2 (offline,
    relative path), zoomable to 1:1 like the picture, and its formation animation."""
    from selenium.webdriver.common.by import By

    store, out = patterns
    browser.set_window_size(1000, 800)
    run_id = next(r["id"] for r in records(store) if r["segmentation.method"] == "pattern")
    browser.get((out / "runs" / f"{run_id}.html").as_uri())
    assert severe(browser) == []
    tile = np.asarray(Image.open(out / "tiles" / f"{run_id}.png"))
    preview = browser.find_element(By.CSS_SELECTOR, "#tile img")
    assert preview.get_attribute("alt") == "tile repeated 3 x 2"

    def size(img: Any) -> list[int]:
        return browser.execute_script(
            "const i = arguments[0]; return [i.naturalWidth, i.naturalHeight, i.clientWidth]",
            img,
        )

    natural_w, natural_h, fitted = size(preview)
    assert (natural_w, natural_h) == (3 * tile.shape[1], 2 * tile.shape[0])
    assert fitted > natural_w  # 609 px wide, enlarged to fit a window 1000 px wide
    browser.execute_script("arguments[0].scrollIntoView()", preview)
    preview.click()
    assert size(preview)[2] == natural_w
    animation = browser.find_element(By.CSS_SELECTOR, "#animation img")
    assert animation.get_attribute("src").endswith(f"animations/{run_id}.gif")
    assert (
        browser.execute_script(
            "return arguments[0].complete && arguments[0].naturalWidth", animation
        )
        == 240
    )
    assert "recorded every 2 cycles of release" in browser.page_source
    # the scene's palette, as swatches: on the run page and on every card of the index
    hexes = "#1c2850 #c83c32 #f0c85a #f5f0e1"
    colours = browser.find_elements(By.CSS_SELECTOR, ".colours .colour")
    assert [c.text.split()[1] for c in colours] == hexes.split()
    assert "[[" not in browser.find_element(By.TAG_NAME, "h1").text
    browser.get((out / "index.html").as_uri())
    strips = browser.find_elements(By.CSS_SELECTOR, ".run .palette")
    assert len(strips) == 4 and {s.get_attribute("title") for s in strips} == {hexes}
    assert strips[0].size["height"] == 6 and strips[0].size["width"] > 50


def blocks(a: np.ndarray, n: int) -> np.ndarray:
    """The mean of each n x n block of an image (height and width multiples of n)."""
    return a.reshape(a.shape[0] // n, n, a.shape[1] // n, n, -1).mean(axis=(1, 3))


def test_pattern_book_pdf(patterns: tuple[Store, Path], tmp_path: Path) -> None:
    """``catalog --pdf``: one A4 landscape PDF, rendered here by poppler's ``pdftoppm``.
    Page 1 is the contact sheet (its 2 x 2 grid of pictures); then a page per run in grid
    order, holding its picture (a pattern's without the blank background), its palette
    as swatches and, for a pattern, the tile repeated 3 x 2."""
    from scipy import ndimage

    from sandpic.sweep.catalog import Entry, palette_hex, tile_preview, without_background
    from sandpic.sweep.catalog_pdf import DPI, MARGIN, PAGE_SIZE, SIDEBAR, run_page
    from sandpic.sweep.compare import summary

    if shutil.which("pdftoppm") is None:
        pytest.fail("needs Debian's poppler-utils for pdftoppm (.ci/run installs it)")
    store, out = patterns
    book = out / "pattern-book.pdf"
    subprocess.run(["pdftoppm", "-r", str(DPI), "-png", book, tmp_path / "p"], check=True)
    pages = sorted(tmp_path.glob("p-*.png"))
    assert len(pages) == 5
    rendered = [np.asarray(Image.open(p).convert("RGB")).astype(int) for p in pages]
    assert all(
        abs(r.shape[1] - PAGE_SIZE[0]) <= 1 and abs(r.shape[0] - PAGE_SIZE[1]) <= 1
        for r in rendered
    )

    # the contact sheet: four big blocks of picture in two rows and two columns
    ink = (np.abs(rendered[0] - 255).max(axis=2) > 12)[200:]  # below the title
    labelled, n = ndimage.label(ndimage.binary_closing(ink, iterations=2))
    sizes = ndimage.sum(ink, labelled, range(1, n + 1))
    big = [ndimage.find_objects(labelled)[k] for k in np.flatnonzero(sizes > 0.02 * ink.size)]
    assert len(big) == 4
    for axis in (0, 1):  # two distinct starts each way (within a few pixels)
        starts = sorted(b[axis].start for b in big)
        assert starts[1] - starts[0] < 6 and starts[3] - starts[2] < 6
        assert starts[2] - starts[1] > 100

    rows = records(store)
    grid = layout(
        rows,
        {"segmentation.method": ("segmentation.method",), "seed": ("seed",)},
        row=None,
        col=None,
    )
    ordered = [c for line in grid.cells for c in line if c]
    pictures = {}
    for r in ordered:
        with xr.open_dataset(store.run_path(r["id"]), engine="h5netcdf") as ds:
            ds.load()
        pictures[r["id"]] = ds.image.values
        pattern = r["segmentation.method"] == "pattern"
        face = without_background(ds.image.values) if pattern else ds.image.values
        tile = np.asarray(Image.open(out / "tiles" / f"{r['id']}.png")) if pattern else None
        info = summary(ds)
        entry = Entry(
            r,
            info,
            palette_hex(info["provenance"]["params"]["colours"]),
            (160, 240),
            None if tile is None else tile.shape[:2],
            True,
        )
        page, where = run_page(
            entry,
            ["segmentation.method", "seed"],
            Image.fromarray(face),
            None if tile is None else Image.fromarray(tile_preview(tile)),
            "",
        )
        r["face"], r["where"], r["page"] = face, where, np.asarray(page).astype(int)
    for k, r in enumerate(ordered):
        got = rendered[k + 1]
        left, top, right, bottom = r["where"].picture
        expected = np.asarray(
            Image.fromarray(r["face"]).resize(
                (right - left, bottom - top), Image.Resampling.NEAREST
            )
        ).astype(int)
        err = np.abs(got[top:bottom, left:right] - expected).mean()
        assert err < 12, (k, err)
        # and not another run's picture
        other = Image.fromarray(ordered[k ^ 1]["face"])
        wrong = np.asarray(other.resize((right - left, bottom - top), Image.Resampling.NEAREST))
        assert np.abs(got[top:bottom, left:right] - wrong.astype(int)).mean() > 2 * err
        # beside it, the values, palette and metrics as drawn (JPEG-compressed)
        side = (slice(top, PAGE_SIZE[1]), slice(PAGE_SIZE[0] - MARGIN - SIDEBAR, PAGE_SIZE[0]))
        drawn = r["page"][side]
        # (pdftoppm resamples the page: compared in blocks of 4 x 4 pixels)
        there = got[side][: drawn.shape[0] // 4 * 4, : drawn.shape[1] // 4 * 4]
        drawn = drawn[: there.shape[0], : there.shape[1]]
        assert np.abs(blocks(there, 4) - blocks(drawn, 4)).mean() < 2
        assert (drawn < 128).any()  # text
        assert len(r["where"].swatches) == 4
        for (x0, y0, x1, y1), colour in r["where"].swatches:
            patch = got[y0 + 10 : y1 - 10, x0 + 10 : x1 - 10].reshape(-1, 3).mean(axis=0)
            rgb = [int(colour[i : i + 2], 16) for i in (1, 3, 5)]
            assert np.abs(patch - rgb).max() < 4, (colour, patch)
        assert (r["where"].tile is not None) == (r["segmentation.method"] == "pattern")
        if r["where"].tile is not None:
            left, top, right, bottom = r["where"].tile
            h, w = (bottom - top) // 8 * 8, (right - left) // 8 * 8
            there = blocks(got[top : top + h, left : left + w], 8)

            size = (right - left, bottom - top)
            errors = []  # against its own tile, and the other pattern run's
            for run_id in (r["id"], ordered[k ^ 1]["id"]):
                tile = Image.open(out / "tiles" / f"{run_id}-3x2.png")
                drawn = np.asarray(tile.resize(size, Image.Resampling.LANCZOS))[:h, :w]
                errors.append(np.abs(there - blocks(drawn, 8)).mean())
            # pdftoppm smooths images drawn at 1:1 (pdftocairo does not): compared in
            # blocks of 8 x 8 pixels
            assert errors[0] < 10 and errors[1] > 1.5 * errors[0], errors


#: A 40 x 30 window, 600 grains (the scene of the planning benchmark).
SMALL = bench_plan.TINY


@pytest.fixture(scope="module")
def large(tmp_path_factory: pytest.TempPathFactory) -> tuple[list[str], Path]:
    """The catalog of a 10,000-run sweep of a 40 x 30 scene (100 seeds x 100 frictions)
    with its first 120 runs stored (one real run, its file copied under each of the
    others' ids with the id stamped in) and the rest missing."""
    import h5py

    tmp_path = tmp_path_factory.mktemp("large")
    (tmp_path / "small.toml").write_text(SMALL)
    frictions = [round(0.1 + 0.008 * k, 3) for k in range(100)]
    (tmp_path / "s.toml").write_text(
        f'scene = "small.toml"\n[grid]\nseed = {list(range(100))}\n'
        f'"physics.friction" = {frictions}\n'
    )
    plan = plan_sweep(load_sweep(tmp_path / "s.toml"))
    store = Store(tmp_path / "results" / "s")
    store.write_plan(plan)
    first = plan.runs[0]
    template = store.write_run(compute(str(first.scene.source), first.values, first.id))
    for run in plan.runs[1:120]:
        path = store.run_path(run.id)
        shutil.copyfile(template, path)
        with h5py.File(path, "r+") as f:
            f.attrs["run_id"] = run.id
    store.write_dataset()
    out = tmp_path / "catalog"
    done = sandpic("catalog", store.root, "-o", out, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    # 5 x 5 sheets of 20 x 20 cells; those of rows 20-99 have no stored run: left out
    assert "5 contact sheets (100 x 100); 120 of 10000 runs pictured" in done.stderr
    return [r.id for r in plan.runs], out


def test_a_catalog_of_10000_runs_shows_one_page_of_cards(
    browser: Any, large: tuple[list[str], Path]
) -> None:
    """10,000 runs: the page holds 100 cards at a time, a block of the grid of seeds
    (rows) and frictions (columns) of at most 20 columns, as the contact sheets are cut;
    it pages on, filters the whole sweep (by a range: friction and seed have more values
    than a list would show), and keeps the page and filters in the URL."""
    from selenium.webdriver.common.by import By

    ids, out = large
    driver = browser
    index = (out / "index.html").as_uri()

    def block(seeds: range, frictions: range) -> list[str]:
        return [ids[100 * s + f] for s in seeds for f in frictions]

    driver.get(index)
    assert severe(driver) == []
    cards = driver.find_elements(By.CSS_SELECTOR, ".run")
    assert [c.get_attribute("data-id") for c in cards] == block(range(5), range(20))
    assert driver.find_element(By.ID, "count").text == "10000 runs shown"
    assert driver.find_element(By.ID, "page").text == "page 1 of 100"
    assert driver.execute_script("return document.getElementsByTagName('*').length") < 1500
    first = driver.find_element(By.CSS_SELECTOR, ".run img")
    assert driver.execute_script("return arguments[0].complete && arguments[0].naturalWidth", first)
    assert len(driver.find_elements(By.CSS_SELECTOR, ".run img")) == 40  # runs 0-19, 100-119
    driver.find_element(By.ID, "next").click()
    cards = driver.find_elements(By.CSS_SELECTOR, ".run")
    assert [c.get_attribute("data-id") for c in cards] == block(range(5), range(20, 40))
    assert len(driver.find_elements(By.CSS_SELECTOR, ".run img")) == 20  # runs 20-39
    assert driver.find_element(By.ID, "page").text == "page 2 of 100"
    assert driver.current_url == index + "#page=2"
    driver.get(index + "#page=7")  # rows 5-9, the second block of columns
    cards = driver.find_elements(By.CSS_SELECTOR, ".run")
    assert [c.get_attribute("data-id") for c in cards] == block(range(5, 10), range(20, 40))
    low = driver.find_element(
        By.CSS_SELECTOR, 'input[data-key="physics.friction"][data-bound="min"]'
    )
    high = driver.find_element(
        By.CSS_SELECTOR, 'input[data-key="physics.friction"][data-bound="max"]'
    )
    low.send_keys("0.5")
    high.send_keys("0.5")
    cards = driver.find_elements(By.CSS_SELECTOR, ".run")
    assert [c.get_attribute("data-id") for c in cards] == ids[50::100]  # one a seed
    assert driver.find_element(By.ID, "page").text == "page 1 of 1"
    seed = driver.find_element(By.CSS_SELECTOR, 'input[data-key="seed"][data-bound="max"]')
    seed.send_keys("9")
    assert driver.find_element(By.ID, "count").text == "10 runs shown"
    assert driver.current_url == index + "#seed=..9&physics.friction=0.5..0.5"
    driver.get(index + "#physics.friction=0.5&seed=3..4")  # one value: from = to
    cards = driver.find_elements(By.CSS_SELECTOR, ".run")
    assert [c.get_attribute("data-id") for c in cards] == [ids[350], ids[450]]
    assert low.get_attribute("value") == high.get_attribute("value") == "0.5"
    assert severe(driver) == []
    sheet = Image.open(out / "contact-sheet-1-5.png")  # seeds 0-19, the last 20 frictions
    assert sheet.width > 20 * 240 and not (out / "contact-sheet-2-1.png").exists()


def test_palettes_are_swatches_on_the_index_cards(
    browser: Any, palettes: Store, tmp_path: Path
) -> None:
    """Each card shows its run's palette as a strip of its colours, a named palette's and
    one of RGB lists alike."""
    from selenium.webdriver.common.by import By

    out = tmp_path / "catalog"
    done = sandpic("catalog", palettes.root, "-o", out, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    browser.get((out / "index.html").as_uri())
    assert severe(browser) == []
    cards = browser.find_elements(By.CSS_SELECTOR, ".run")
    assert len(cards) == 4
    expected = {
        "sunset": " ".join("#{:02x}{:02x}{:02x}".format(*c) for c in PALETTES["sunset"]),
        "rgb": "#ff0000 #008000 #0000ff #fafafa",
    }
    seen = set()
    for card in cards:
        value = json.loads(card.get_attribute("data-values"))["colours"]
        kind = "sunset" if value == "sunset" else "rgb"
        strip = card.find_element(By.CSS_SELECTOR, ".palette")
        assert strip.get_attribute("title") == expected[kind], (value, strip.get_attribute("title"))
        assert strip.size["width"] > 20
        seen.add(kind)
    assert seen == {"sunset", "rgb"}
