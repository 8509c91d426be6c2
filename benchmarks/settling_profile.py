"""Sand in water against one terminal speed: where the fine grains end up, and the cost.

One segmentation cell of all four classes mixed (``CELL``: 3 x 2 px tessellation cells of
two classes each, the coarse classes drawn dark and the fine ones light) is poured once
under ``physics.settling = "uniform"`` and once under ``"water"``, in each model named.
Per run: the share of fine grains (S3, S4) in each fifth of the pile's height, bottom up,
the solver's steps and the deposit's seconds. Writes ``benchmarks/results/settling_profile.md``
and ``settling_cell.png`` (the pictures, uniform above water, one column per model)::

    PYTHONPATH=. python benchmarks/settling_profile.py \\
        --models heightfield surface_flow full three_layer
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image, ImageDraw

from sandpic.pipeline import run_scene
from sandpic.scene import parse_scene

RESULTS = Path(__file__).parent / "results"
#: The cell: 120 x 40 px of grains (4,800) in a 120 x 100 window.
CELL: dict[str, Any] = {
    "seed": 1,
    "window": {"width": 120, "height": 100, "init_height": 40},
    "colours": [[70, 60, 55], [110, 95, 80], [235, 205, 120], [250, 240, 205]],
    "initialization": {
        "tessellation": "uniform",
        "cell_width": [3, 3],
        "cell_height": [2, 2],
        "dominant": 0.5,
    },
    "segmentation": {"semi_major": [400, 400]},
}
SCALE = 3


def fine_profile(height: np.ndarray, fine: np.ndarray) -> list[float]:
    """Share of ``fine`` grains in each fifth of ``height`` (by rank), bottom up."""
    edges = np.quantile(height, np.linspace(0, 1, 6))
    fifth = np.clip(np.searchsorted(edges, height, side="right") - 1, 0, 4)
    return [float(fine[fifth == k].mean()) for k in range(5)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--models", nargs="+", default=["heightfield", "full"])
    parser.add_argument("--engine", default="numba")
    args = parser.parse_args()
    lines = [
        "# Sand in water: fine grains on top",
        "",
        "Command: `PYTHONPATH=. python benchmarks/settling_profile.py "
        + shlex.join(sys.argv[1:])
        + "`",
        "",
        "One cell of 4,800 grains, all four classes mixed, poured once. Fine share (S3, S4) "
        "of each fifth of the pile's height, bottom to top; solver steps; deposit seconds.",
        "",
        "| model | settling | fine share by fifth, bottom to top | steps | seconds |",
        "| --- | --- | --- | --- | --- |",
    ]
    pictures: dict[tuple[str, str], np.ndarray] = {}
    for model in args.models:
        for law in ("uniform", "water"):
            scene = parse_scene(
                {**CELL, "physics": {"model": model, "engine": args.engine, "settling": law}}
            )
            result = run_scene(scene)
            d = result.deposit
            profile = fine_profile(scene.window.height - d.y, result.grains.cls >= 2)
            shares = " / ".join(f"{p:.2f}" for p in profile)
            lines.append(f"| {model} | {law} | {shares} | {d.steps:,} | {d.wall_time:.2f} |")
            pictures[(model, law)] = result.picture
            print(lines[-1], flush=True)
    h, w = next(iter(pictures.values())).shape[:2]
    gap, label = 8, 16
    sheet = Image.new(
        "RGB",
        (len(args.models) * (w * SCALE + gap) - gap, 2 * (h * SCALE + label)),
        "white",
    )
    draw = ImageDraw.Draw(sheet)
    for i, model in enumerate(args.models):
        for j, law in enumerate(("uniform", "water")):
            x, y = i * (w * SCALE + gap), j * (h * SCALE + label)
            draw.text((x + 2, y + 2), f"{model}, {law}", fill="black")
            big = Image.fromarray(pictures[(model, law)]).resize(
                (w * SCALE, h * SCALE), Image.NEAREST
            )
            sheet.paste(big, (x, y + label))
    sheet.save(RESULTS / "settling_cell.png")
    (RESULTS / "settling_profile.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
