"""The whole chain on small scenes: conservation, bounds and determinism."""

from __future__ import annotations

import numpy as np
import pytest

from sandpic import Result, parse_scene, run_scene

SMALL = {
    "window": {"width": 200, "height": 140, "init_height": 60},
    "initialization": {"cell_width": [10, 30], "cell_height": [4, 12]},
    "segmentation": {"semi_major": [15, 35]},
}


@pytest.fixture(scope="module")
def result() -> Result:
    return run_scene(parse_scene({**SMALL, "seed": 7}))


def test_every_grain_of_the_region_is_deposited_per_class(result: Result) -> None:
    """One grain per pixel of the region, every one released once and deposited inside
    the window; all four classes present, and the pile holds each at its own size: its
    area under the surface is the grains' disc areas, class by class, over the packing
    fraction (the heightfield model pours each batch's area exactly)."""
    grains, deposit, scene = result.grains, result.deposit, result.scene
    assert len(grains) == 200 * 60 == len(deposit)
    assert np.isfinite(deposit.x).all() and np.isfinite(deposit.y).all()
    assert (deposit.x >= 0).all() and (deposit.x < 200).all()
    assert (deposit.y >= 0).all() and (deposit.y < 140).all()
    assert sorted(deposit.release_index) == list(range(len(grains)))
    counts = np.bincount(grains.cls)
    assert counts.shape == (4,) and (counts > 0).all()
    discs = counts * np.pi * np.asarray(scene.diameter_px()) ** 2 / 4
    assert deposit.surface.sum() == pytest.approx(discs.sum() / scene.physics.packing, rel=1e-9)


def test_picture_shows_the_sand(result: Result) -> None:
    picture, scene = result.picture, result.scene
    assert picture.shape == (140, 200, 3) and picture.dtype == np.uint8
    colours = {tuple(c) for c in picture.reshape(-1, 3)}
    for k in np.unique(result.grains.colour):
        assert scene.colours[k] in colours
    # every grain's final pixel shows a sand colour, not the background
    px = picture[result.deposit.y.astype(int), result.deposit.x.astype(int)]
    assert not (px == scene.rendering.background).all(axis=1).any()


def test_same_seed_same_picture_other_seed_other_picture(result: Result) -> None:
    again = run_scene(parse_scene({**SMALL, "seed": 7}))
    assert again.picture.tobytes() == result.picture.tobytes()
    other = run_scene(parse_scene({**SMALL, "seed": 8}))
    assert other.picture.tobytes() != result.picture.tobytes()
