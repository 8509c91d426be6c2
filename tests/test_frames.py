"""Frames of a run's formation: recorded in every model, and the picture left as it was."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from sandpic.physics import MODELS
from sandpic.pipeline import run_scene
from sandpic.scene import parse_scene

TINY = {
    "seed": 4,
    "window": {"width": 60, "height": 40, "init_height": 16},
    "initialization": {"cell_width": [8, 20], "cell_height": [3, 8]},
    "segmentation": {"semi_major": [8, 16]},
    "physics": {"release_rate": 16},
}


@pytest.mark.parametrize("model", sorted(MODELS))
def test_frames_show_the_start_the_fall_and_the_end(model: str) -> None:
    scene = parse_scene({**TINY, "physics": {**TINY["physics"], "model": model}})
    plain = run_scene(scene)
    recorded = run_scene(replace(scene, rendering=replace(scene.rendering, frame_cycles=1)))
    # recording draws nothing at random: the same picture, bit for bit
    assert np.array_equal(plain.picture, recorded.picture)
    assert plain.deposit.frames is None
    frames = recorded.deposit.frames
    assert frames is not None and frames.shape[1:] == (40, 60, 3) and frames.shape[0] >= 3
    g, d = recorded.grains, recorded.deposit
    palette = np.asarray(scene.colours, np.uint8)
    first_row, first_col = g.y.astype(int), g.x.astype(int)
    last_row = np.clip(d.y, 0, 39).astype(int)
    last_col = np.clip(d.x, 0, 59).astype(int)
    # every grain's colour shows where it started in the first frame and where it
    # stopped in the last (or a later release covers it)
    assert (frames[0][first_row, first_col] == palette[g.colour]).all(axis=1).mean() == 1.0
    assert (frames[-1][last_row, last_col] == palette[g.colour]).all(axis=1).mean() > 0.5
    # in between, the sand has left the top and reached the floor
    assert frames[0][-1].tolist() != frames[-1][-1].tolist()
    assert any(
        not np.array_equal(f, frames[0]) and not np.array_equal(f, frames[-1]) for f in frames[1:-1]
    )
