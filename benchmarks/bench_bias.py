"""The signed biases that the error ratios of ``bench_speed_error.py`` do not show: from a
finished speed-against-error sweep, each variant's mean slope (:func:`sandpic.metrics.slope_angle`)
and mean pile height (the surface's mean, px) per kind of scene, mean and seed deviation over
the seeds, and each one's difference from the reference variant (the first unless told) in
units of the reference's seed deviation. Writes ``benchmarks/results/<name>.json`` and
``.md``::

    PYTHONPATH=. python benchmarks/bench_bias.py results/speed-vs-error-converged \
        [--reference 0] [--name speed_error_bias]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from sandpic.metrics import slope_angle

RESULTS = Path(__file__).parent / "results"
SETTINGS = ["physics.substeps", "physics.iterations", "physics.static_speed",
            "physics.static_thickness_mm", "physics.release_rate"]  # fmt: skip


def _name(ds: xr.Dataset, v: int) -> str:
    parts = [str(ds["physics.model"].values[v])]
    parts += [f"{k.removeprefix('physics.')}={ds[k].values[v]:g}" for k in SETTINGS if k in ds]
    return " ".join(parts)


def biases(ds: xr.Dataset, reference: int) -> dict[str, Any]:
    """Every variant's slope and height per kind, and their bias against ``reference``."""
    axes = ("initialization.method", "initialization.tessellation", "segmentation.method")
    kinds = [" ".join(str(ds[c].values[k]) for c in axes) for k in range(ds.sizes["kind"])]
    surface = ds.surface.transpose("variant", "kind", "seed", "column").values
    slope = np.apply_along_axis(slope_angle, -1, surface)
    height = surface.mean(axis=-1)
    rows = []
    for v in range(ds.sizes["variant"]):
        row: dict[str, Any] = {"variant": _name(ds, v), "by_kind": {}}
        for k, kind in enumerate(kinds):
            cell = {}
            for name, a in (("slope_deg", slope), ("height_px", height)):
                ref = a[reference, k]
                cell[name] = {
                    "mean": float(a[v, k].mean()),
                    "sd": float(a[v, k].std(ddof=1)),
                    "bias": float(a[v, k].mean() - ref.mean()),
                    "bias_in_sd": float((a[v, k].mean() - ref.mean()) / ref.std(ddof=1)),
                }
            row["by_kind"][kind] = cell
        rows.append(row)
    return {"reference": _name(ds, reference), "kinds": kinds, "rows": rows}


def table(doc: dict[str, Any]) -> str:
    lines = [
        f"# Slope and height by variant and kind against `{doc['reference']}`",
        "",
        f"`{doc['command']}`",
        "",
        "Each cell: mean over seeds (bias against the reference, in the reference's seed "
        "deviations).",
        "",
        "| variant | " + " | ".join(f"{k}: slope deg | height px" for k in doc["kinds"]) + " |",
        "| --- |" + " --- | --- |" * len(doc["kinds"]),
    ]
    for r in doc["rows"]:
        cells = []
        for k in doc["kinds"]:
            for name in ("slope_deg", "height_px"):
                c = r["by_kind"][k][name]
                cells.append(f"{c['mean']:.1f} ({c['bias_in_sd']:+.1f})")
        lines.append(f"| {r['variant']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path)
    parser.add_argument("--reference", type=int, default=0)
    parser.add_argument("--name", default="speed_error_bias")
    args = parser.parse_args()
    with xr.open_dataset(args.results / "sweep.h5", engine="h5netcdf") as ds:
        doc = biases(ds.load(), args.reference)
    extra = "" if args.reference == 0 else f" --reference {args.reference}"
    doc["command"] = f"PYTHONPATH=. python benchmarks/bench_bias.py {args.results}{extra}"
    (RESULTS / f"{args.name}.json").write_text(json.dumps(doc, indent=1) + "\n")
    (RESULTS / f"{args.name}.md").write_text(table(doc))
    print(table(doc))


if __name__ == "__main__":
    main()
