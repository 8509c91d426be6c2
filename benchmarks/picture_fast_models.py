"""Side by side: one scene of a finished ``sweeps/speed-vs-error-surface-flow.toml`` sweep
under each of its models (``full``, ``heightfield``, ``surface_flow``), as one PNG.

Picks the runs of one kind (index on the sweep's ``kind`` axis) and one seed, in the
order of the ``variant`` axis, and stacks their pictures left to right (2x, nearest
neighbour), each with its model's name above it::

    PYTHONPATH=. python benchmarks/picture_fast_models.py results/speed-vs-error-surface-flow \
        --kind 2 --seed 3 --out benchmarks/results/surface_flow_pattern.png
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import xarray as xr
from PIL import Image, ImageDraw

from sandpic.sweep.store import Store

SCALE = 2
LABEL = 14  # px above each picture for its name
GAP = 6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("results", type=Path)
    parser.add_argument("--kind", type=int, default=2)
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    store = Store(args.results)
    doc = store.read_plan()
    names = [a["name"] for a in doc["axes"]]
    at = {n: names.index(n) for n in ("variant", "kind", "seed")}
    seeds = next(a for a in doc["axes"] if a["name"] == "seed")["values"]
    seed_index = [int(v[0]) if isinstance(v, list) else int(v) for v in seeds].index(args.seed)
    variants = next(a for a in doc["axes"] if a["name"] == "variant")
    model_key = variants["keys"].index("physics.model")
    pictures = []
    for run in doc["runs"]:
        i = run["index"]
        if i[at["kind"]] != args.kind or i[at["seed"]] != seed_index:
            continue
        with xr.open_dataset(store.run_path(run["id"]), engine="h5netcdf") as ds:
            image = ds.image.values
        model = variants["values"][i[at["variant"]]][model_key]
        pictures.append((i[at["variant"]], str(model), image))
    pictures.sort(key=lambda p: p[0])
    h, w = pictures[0][2].shape[:2]
    canvas = Image.new("RGB", (len(pictures) * (w * SCALE + GAP) - GAP, h * SCALE + LABEL), "white")
    draw = ImageDraw.Draw(canvas)
    for n, (_, model, image) in enumerate(pictures):
        x = n * (w * SCALE + GAP)
        big = Image.fromarray(np.asarray(image, np.uint8)).resize(
            (w * SCALE, h * SCALE), Image.Resampling.NEAREST
        )
        canvas.paste(big, (x, LABEL))
        draw.text((x + 2, 1), model, fill="black")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    canvas.save(args.out)
    print(f"wrote {args.out}: {', '.join(m for _, m, _ in pictures)}")


if __name__ == "__main__":
    main()
