"""Where the fast models' surfaces part from the reference's in slope: the mean absolute
slope angle (``sandpic.metrics.slope_angle``, the study's ``slope`` measure) of every run
of a speed-against-error study, over the whole width and over its middle (a tenth and a
fifth of the width left out at each wall), by model and kind, mean over seeds.

A model whose slope error came from the walls (grains piling against them) would come
closer to the reference in the middle; one whose surface is too smooth or too rough
throughout would not. Run from the repository root on a study's results folder::

    PYTHONPATH=. python benchmarks/surface_slopes.py S > benchmarks/results/surface_slopes.md
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np
import xarray as xr

from sandpic.metrics import slope_angle
from sandpic.sweep.store import Store

#: Share of the width left out at each wall, by column of the table.
CUTS = (0.0, 0.1, 0.2)


def slopes(store: Store) -> dict[tuple[str, str], list[list[float]]]:
    """By (model, kind): for each stored run, its slope angle at each of :data:`CUTS`."""
    doc = store.read_plan()
    names = [a["name"] for a in doc["axes"]]
    kinds = doc["axes"][names.index("kind")]
    out: dict[tuple[str, str], list[list[float]]] = defaultdict(list)
    for run in doc["runs"]:
        if store.read_run(run["id"]) is None:
            continue
        point = kinds["values"][run["index"][names.index("kind")]]
        label = " / ".join(map(str, point)) if isinstance(point, list) else str(point)
        with xr.open_dataset(store.run_path(run["id"]), engine="h5netcdf") as ds:
            h = ds.surface.values.astype(np.float64)
        n = h.shape[0]
        cut = [h[round(c * n) : n - round(c * n)] for c in CUTS]
        out[(run["values"]["physics.model"], label)].append([slope_angle(s) for s in cut])
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("results", type=Path, help="a speed-against-error study's results")
    args = parser.parse_args()
    found = slopes(Store(args.results))
    heads = " | ".join(f"{c:.0%} cut" if c else "whole width" for c in CUTS)
    print(f"| model | kind | runs | {heads} |")
    print("| --- | --- | --- |" + " --- |" * len(CUTS))
    for (model, kind), rows in found.items():
        means = " | ".join(f"{v:.1f}" for v in np.mean(rows, axis=0))
        print(f"| {model} | {kind} | {len(rows)} | {means} |")


if __name__ == "__main__":
    main()
