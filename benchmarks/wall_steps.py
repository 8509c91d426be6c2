"""How far each wall's column stands above its neighbour column after one render: a scene
with dotted keys set, its deposit's surface read at both walls (px; a grain of the largest
class is 1 px wide at the shipped scenes' scale), the inner columns over 2 px above both
neighbours counted (chains), and the deposit's seconds. Prints one JSON line::

    NUMBA_NUM_THREADS=1 PYTHONPATH=. python benchmarks/wall_steps.py \\
        sweeps/scenes/fig14-mountains.toml window.width=400 physics.model=three_layer
"""

from __future__ import annotations

import json
import sys

import numpy as np

from sandpic.pipeline import run_scene
from sandpic.scene_file import load_scene

#: px above both neighbours that make an inner column a chain.
CHAIN = 2.0


def main(argv: list[str]) -> int:
    scene_path, sets = argv[0], argv[1:]
    result = run_scene(load_scene(scene_path, sets))
    h = result.deposit.surface
    row = {
        "scene": scene_path,
        "sets": sets,
        "left_px": round(float(h[0] - h[1]), 2),
        "right_px": round(float(h[-1] - h[-2]), 2),
        "chains": int((h[1:-1] - np.maximum(h[:-2], h[2:]) > CHAIN).sum()),
        "deposit_s": round(result.deposit.wall_time, 1),
    }
    print(json.dumps(row))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
