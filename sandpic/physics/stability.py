"""The hard cases of the physics and what a deposit must satisfy on them.

The cases (:data:`CASES`) are small scenes that stress the solver: no friction and a lot
of it, bouncy grains, one grain size, an ellipse wider than the window, a mixed pile more
than 100 grains deep, the largest step. :func:`failures` names what a deposit got wrong:
a NaN, a grain outside the window, a grain lost, grains overlapping by ``MAX_OVERLAP`` of
a diameter or more, grains not at rest. The hard-case tests require none; the stability
table (``benchmarks/bench_stability.py``) records them against the time step and the
solver iterations.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from sandpic.grains import Deposit, GrainField, Layer
from sandpic.physics import MODELS
from sandpic.physics.units import stepping
from sandpic.scene import Scene

__all__ = ["CASES", "MAX_OVERLAP", "failures", "overlaps", "small_scene"]

#: Largest final overlap between two grains, as a fraction of the smaller diameter.
MAX_OVERLAP = 0.3


def small_scene(**physics: object) -> dict[str, Any]:
    """A 60 x 70 px window with a 16 px region (960 grains) and the given physics keys."""
    return {
        "seed": 2,
        "window": {"width": 60, "height": 70, "init_height": 16},
        "initialization": {"cell_width": [6, 14], "cell_height": [3, 6]},
        "segmentation": {"semi_major": [12, 24]},
        "physics": physics,
    }


def _deep_pile() -> dict[str, Any]:
    """A column 12 px wide and 140 mean diameters deep (it needs 20 solver iterations to
    come to rest within the settle limit in ``full``)."""
    raw = small_scene(iterations=20)
    raw["window"] = {"width": 12, "height": 200, "init_height": 140}
    raw["segmentation"] = {"semi_major": [8, 12]}
    return raw


#: The hard cases as raw scenes (``parse_scene`` input), by name.
CASES: dict[str, dict[str, Any]] = {
    "friction 0": small_scene(friction=0.0),
    "friction 1.5": small_scene(friction=1.5),
    "restitution 0.9": small_scene(restitution=0.9),
    "only small grains": {**small_scene(), "grains": {"fraction": [0, 0, 0.5, 0.5]}},
    "only large grains": {**small_scene(), "grains": {"fraction": [0.5, 0.5, 0, 0]}},
    "ellipse wider than the window": {
        **small_scene(),
        "segmentation": {"semi_major": [80, 120], "eccentricity": [0.9, 0.95]},
    },
    "largest time step": small_scene(step_fraction=0.45, terminal_fall_mm=1.0),
    "pile more than 100 grains deep": _deep_pile(),
}


def failures(scene: Scene, grains: GrainField, deposit: Deposit) -> list[str]:
    """What ``deposit`` got wrong, one short phrase each; empty when it is sound."""
    n, (w, h) = len(grains), (scene.window.width, scene.window.height)
    if len(deposit) != n or sorted(deposit.release_index.tolist()) != list(range(n)):
        return [f"{n - len(deposit)} grains lost"]
    if not (np.isfinite(deposit.x).all() and np.isfinite(deposit.y).all()):
        return ["NaN positions"]
    found = []
    outside = (deposit.x < 0) | (deposit.x > w) | (deposit.y < 0) | (deposit.y > h)
    if outside.any():
        found.append(f"{int(outside.sum())} grains outside the window")
    if not set(np.unique(deposit.layer).tolist()) <= {int(layer) for layer in Layer}:
        found.append("unknown layers")
    if deposit.model in MODELS and not MODELS[deposit.model].engine:
        return found  # a height-field model places grains by area, not as discs at rest
    overlap = overlaps(scene, grains, deposit)
    if overlap.size and overlap.max() >= MAX_OVERLAP:
        found.append(f"overlap {overlap.max():.2f} diameter")
    threshold = stepping(scene).static_speed
    if deposit.max_speed >= threshold:
        found.append(f"not at rest ({deposit.max_speed / threshold:.1f} x the static speed)")
    return found


def overlaps(scene: Scene, grains: GrainField, deposit: Deposit) -> NDArray[np.float64]:
    """The overlap of every pair of grains within a large diameter of each other in
    ``deposit``, as a fraction of the smaller diameter (negative: a gap)."""
    d = np.asarray(scene.diameter_px())[grains.cls]
    tree = cKDTree(np.column_stack([deposit.x, deposit.y]))
    i, j = tree.query_pairs(float(d.max()), output_type="ndarray").T
    gap = np.hypot(deposit.x[i] - deposit.x[j], deposit.y[i] - deposit.y[j])
    return np.asarray(((d[i] + d[j]) / 2 - gap) / np.minimum(d[i], d[j]), dtype=np.float64)
