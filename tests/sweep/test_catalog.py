"""The catalog: grid layout, contact sheet, seamless tiles, and the HTML pages in a real
headless browser (Debian's chromium through its chromedriver)."""

from __future__ import annotations

import json
import re
import shutil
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
from sandpic.sweep.catalog import layout, seamless_tile
from sandpic.sweep.plan import plan_sweep
from sandpic.sweep.spec import load_sweep
from sandpic.sweep.store import Store
from sandpic.sweep.task import compute
from tests.helpers import sandpic
from tests.sweep.conftest import HEX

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


def test_catalog_in_a_real_browser(browser: Any, results: Store, catalog: Path) -> None:
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import Select

    driver = browser
    driver.get((catalog / "index.html").as_uri())
    assert severe(driver) == []
    cards = driver.find_elements(By.CSS_SELECTOR, ".run")
    assert len(cards) == 4
    thumbs = driver.find_elements(By.CSS_SELECTOR, ".run img")
    assert len(thumbs) == 3  # one per stored run, the failed one shows its status
    assert all(driver.execute_script("return arguments[0].naturalWidth", t) > 0 for t in thumbs)
    assert driver.find_element(By.ID, "page").text == "page 1 of 1"
    select = Select(driver.find_element(By.CSS_SELECTOR, 'select[data-key="physics.friction"]'))
    select.select_by_visible_text("0.9")
    shown = driver.find_elements(By.CSS_SELECTOR, ".run")
    assert len(shown) == 2 and all(c.is_displayed() for c in shown)
    assert all('"physics.friction":"0.9"' in c.get_attribute("data-values") for c in shown)
    assert "2 runs shown" in driver.find_element(By.ID, "count").text
    select.select_by_visible_text("all")
    assert len(driver.find_elements(By.CSS_SELECTOR, ".run")) == 4

    run_id = records(results)[0]["id"]
    driver.get((catalog / "runs" / f"{run_id}.html").as_uri())
    assert severe(driver) == []
    picture = driver.find_element(By.CSS_SELECTOR, "img")
    assert driver.execute_script("return arguments[0].naturalWidth", picture) == 60
    assert "physics.friction" in driver.page_source and "git_commit" in driver.page_source


#: A small Fig. 18 (pattern rows over strips, mirrored; heightfield): 240 x 160, 14,400 grains.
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
"""


@pytest.fixture(scope="module")
def patterns(tmp_path_factory: pytest.TempPathFactory) -> tuple[Store, Path]:
    """Real runs of the pattern scene and of the same scene cut into random ellipses
    (two seeds each), stored, and ``sandpic catalog`` of them (read only by the tests)."""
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
    done = sandpic("catalog", store.root, "-o", out, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "4 of 4 runs pictured, 2 pattern tiles" in done.stderr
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
    assert sorted(p.stem for p in (out / "tiles").glob("*.png")) == sorted(pattern_ids)
    for r in rows:
        page = (out / "runs" / f"{r['id']}.html").read_text()
        assert (f'src="../tiles/{r["id"]}.png"' in page) == (r["id"] in pattern_ids)
    for run_id in pattern_ids:
        with xr.open_dataset(store.run_path(run_id), engine="h5netcdf") as ds:
            picture = ds.image.values
        tile = np.asarray(Image.open(out / "tiles" / f"{run_id}.png"))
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


def test_a_pattern_runs_page_shows_its_tile(browser: Any, patterns: tuple[Store, Path]) -> None:
    """In a real browser, a pattern run's page loads its tile (offline, relative path)."""
    from selenium.webdriver.common.by import By

    store, out = patterns
    run_id = next(r["id"] for r in records(store) if r["segmentation.method"] == "pattern")
    browser.get((out / "runs" / f"{run_id}.html").as_uri())
    assert severe(browser) == []
    tile = browser.find_element(By.CSS_SELECTOR, 'img[alt="tile"]')
    width = np.asarray(Image.open(out / "tiles" / f"{run_id}.png")).shape[1]
    assert browser.execute_script("return arguments[0].naturalWidth", tile) == width > 0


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
    """10,000 runs: the page holds 100 cards at a time, pages on, and filters the whole
    sweep (by a range: friction and seed have more values than a list would show)."""
    from selenium.webdriver.common.by import By

    ids, out = large
    driver = browser
    driver.get((out / "index.html").as_uri())
    assert severe(driver) == []
    cards = driver.find_elements(By.CSS_SELECTOR, ".run")
    assert [c.get_attribute("data-id") for c in cards] == ids[:100]
    assert driver.find_element(By.ID, "count").text == "10000 runs shown"
    assert driver.find_element(By.ID, "page").text == "page 1 of 100"
    assert driver.execute_script("return document.getElementsByTagName('*').length") < 1500
    first = driver.find_element(By.CSS_SELECTOR, ".run img")
    assert driver.execute_script("return arguments[0].complete && arguments[0].naturalWidth", first)
    driver.find_element(By.ID, "next").click()
    cards = driver.find_elements(By.CSS_SELECTOR, ".run")
    assert [c.get_attribute("data-id") for c in cards] == ids[100:200]
    assert len(driver.find_elements(By.CSS_SELECTOR, ".run img")) == 20  # runs 100-119
    assert driver.find_element(By.ID, "page").text == "page 2 of 100"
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
    assert severe(driver) == []
    sheet = Image.open(out / "contact-sheet-1-5.png")  # seeds 0-19, the last 20 frictions
    assert sheet.width > 20 * 240 and not (out / "contact-sheet-2-1.png").exists()


def test_palettes_are_swatches_on_the_index_cards(
    browser: Any, palettes: Store, tmp_path: Path
) -> None:
    """Each card shows its palette as four swatches of its colours beside its short name,
    a named palette's and one of RGB lists alike."""
    from selenium.webdriver.common.by import By

    out = tmp_path / "catalog"
    done = sandpic("catalog", palettes.root, "-o", out, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    browser.get((out / "index.html").as_uri())
    assert severe(browser) == []
    cards = browser.find_elements(By.CSS_SELECTOR, ".run")
    assert len(cards) == 4
    expected = {
        "sunset": [f"rgb({r}, {g}, {b})" for r, g, b in PALETTES["sunset"]],
        HEX: ["rgb(255, 0, 0)", "rgb(0, 128, 0)", "rgb(0, 0, 255)", "rgb(250, 250, 250)"],
    }
    for card in cards:
        name = json.loads(card.get_attribute("data-values"))["colours"]
        swatches = card.find_elements(By.CSS_SELECTOR, ".swatch")
        colours = [
            browser.execute_script("return getComputedStyle(arguments[0]).backgroundColor", s)
            for s in swatches
        ]
        assert colours == expected[name], (name, colours)
        assert all(s.size["width"] > 5 for s in swatches) and name in card.text
