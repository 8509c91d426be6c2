"""Towers at the walls and chains inside, from a finished sweep with grain positions kept
(``keep = "grains"``): for each run, how far each wall's column stands above its neighbour
column (px; a large grain is 1 px wide), and, for a step over 2 px, how the tower's grains
lie: the spread of the x of the grains in its top 8 px (touching the wall is x = r), and
their vertical spacing; and the chains, the inner columns that stand over 2 px above both
neighbours. Per setting (every axis but the seed): the runs with a step over 2 px at
either wall, the largest step, the towers' spreads, and the chains a run. Writes
``benchmarks/results/<name>.json`` and ``.md``::

    PYTHONPATH=. python benchmarks/bench_walls.py results/fig9-outlet [--name walls-fig9]
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from sandpic.sweep.store import Store

RESULTS = Path(__file__).parent / "results"
TOWER = 2.0  # px above the neighbour column
TOP = 8.0  # px of the tower's top whose grains are read


def towers(store: Store) -> dict[str, Any]:
    doc = store.read_plan()
    groups: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for run in doc["runs"]:
        if store.read_run(run["id"]) is None:
            continue
        values = run["values"]
        key = json.dumps({k: v for k, v in values.items() if k != "seed"}, sort_keys=True)
        with xr.open_dataset(store.run_path(run["id"]), engine="h5netcdf") as ds:
            h = ds.surface.values
            x, y = ds.grain_x.values, ds.grain_y.values
            height = float(ds.sizes["y"]) if "y" in ds.sizes else float(ds.image.shape[0])
        width = h.shape[0]
        row: dict[str, Any] = {"seed": values.get("seed")}
        row["chains"] = int((h[1:-1] - np.maximum(h[:-2], h[2:]) > TOWER).sum())
        for side, wall, inner, column in (
            ("left", 0, 1, x < 1.0),
            ("right", -1, -2, x >= width - 1.0),
        ):
            step = float(h[wall] - h[inner])
            row[f"{side}_step"] = step
            if step > TOWER:
                top = (height - y[column]) > (height - y[column]).max() - TOP
                xs, ys = np.sort(x[column][top]), np.sort(height - y[column][top])
                row[f"{side}_x_spread"] = float(np.ptp(xs))
                row[f"{side}_spacing"] = float(np.median(np.diff(ys))) if ys.size > 1 else 0.0
        groups[key].append(row)
    out = []
    for key, rows in sorted(groups.items()):
        steps = [max(r["left_step"], r["right_step"]) for r in rows]
        spreads = [r[k] for r in rows for k in ("left_x_spread", "right_x_spread") if k in r]
        spacing = [r[k] for r in rows for k in ("left_spacing", "right_spacing") if k in r]
        out.append({
            "values": json.loads(key),
            "runs": len(rows),
            "runs_with_a_tower": sum(s > TOWER for s in steps),
            "largest_step_px": max(steps),
            "tower_x_spread_px": float(np.median(spreads)) if spreads else None,
            "tower_spacing_px": float(np.median(spacing)) if spacing else None,
            "chains_per_run": float(np.mean([r["chains"] for r in rows])),
            "rows": rows,
        })  # fmt: skip
    return {"sweep": doc["sweep"], "settings": out}


def table(doc: dict[str, Any]) -> str:
    lines = [
        f"# Towers at the walls of `{doc['sweep']}`: a wall column over {TOWER:g} px above "
        "its neighbour; chains inside",
        "",
        f"x spread: the range of x of the grains in a tower's top {TOP:g} px (median over "
        "towers); spacing: their median vertical spacing (1 px: large grains stacked one on "
        "another); chains: inner columns over "
        f"{TOWER:g} px above both neighbours, a run (mean).",
        "",
        "| setting | runs with a tower | largest step, px | x spread, px | spacing, px | chains |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for s in doc["settings"]:
        name = ", ".join(f"{k.removeprefix('physics.')}={v}" for k, v in s["values"].items())
        spread = "-" if s["tower_x_spread_px"] is None else f"{s['tower_x_spread_px']:.3f}"
        spacing = "-" if s["tower_spacing_px"] is None else f"{s['tower_spacing_px']:.2f}"
        lines.append(
            f"| {name} | {s['runs_with_a_tower']} of {s['runs']} | {s['largest_step_px']:.1f} "
            f"| {spread} | {spacing} | {s['chains_per_run']:.1f} |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path)
    parser.add_argument("--name")
    args = parser.parse_args()
    doc = towers(Store(args.results))
    name = args.name or f"walls-{args.results.name}"
    (RESULTS / f"{name}.json").write_text(json.dumps(doc, indent=1) + "\n")
    (RESULTS / f"{name}.md").write_text(table(doc))
    print(table(doc))


if __name__ == "__main__":
    main()
