"""Fig. 9's flank angles from a finished ``sweeps/fig9-reference.toml`` sweep: per friction
(and per any other axis but the seed), the mean, range and standard deviation over seeds of
the flank angle (:func:`benchmarks.bench_physics.slope_angles`: the median slope between 20 %
and 80 % of the pile's height), and whether the flanks rise with friction beyond the seed
spread (each step up larger than the larger of the two seed deviations). Writes
``benchmarks/results/<name>.json`` and ``.md``::

    PYTHONPATH=. python benchmarks/bench_fig9.py results/fig9-reference [--name fig9-reference]
"""

from __future__ import annotations

import argparse
import itertools
import json
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from benchmarks.bench_physics import slope_angles
from sandpic.sweep.store import Store

RESULTS = Path(__file__).parent / "results"


def read(store: Store) -> dict[str, Any]:
    """Each run's flank angle, grouped by its values other than seed and friction."""
    doc = store.read_plan()
    groups: dict[str, dict[float, list[float]]] = defaultdict(lambda: defaultdict(list))
    times: dict[str, list[float]] = defaultdict(list)
    for run in doc["runs"]:
        if store.read_run(run["id"]) is None:
            continue
        values = run["values"]
        other = {k: v for k, v in values.items() if k not in ("seed", "physics.friction")}
        key = json.dumps(other, sort_keys=True)
        with xr.open_dataset(store.run_path(run["id"]), engine="h5netcdf") as ds:
            groups[key][float(values["physics.friction"])].append(
                slope_angles(list(ds.surface.values))
            )
            times[key].append(float(ds.deposit_time))
    rows = []
    for key, by_friction in sorted(groups.items()):
        stats = {}
        for f in sorted(by_friction):
            a = np.asarray(by_friction[f])
            stats[f] = {
                "mean": float(a.mean()),
                "min": float(a.min()),
                "max": float(a.max()),
                "sd": float(a.std(ddof=1)) if a.size > 1 else float("nan"),
                "seeds": int(a.size),
                "values": a.tolist(),
            }
        fs = sorted(stats)
        rises = [
            stats[b]["mean"] - stats[a]["mean"] > max(stats[a]["sd"], stats[b]["sd"])
            for a, b in itertools.pairwise(fs)
        ]
        rows.append(
            {
                "values": json.loads(key),
                "by_friction": stats,
                "rises": rises,
                "deposit_s": float(np.mean(times[key])),
            }
        )
    return {"sweep": doc["sweep"], "rows": rows}


def table(report: dict[str, Any]) -> str:
    fs = sorted({f for r in report["rows"] for f in r["by_friction"]})
    lines = [
        f"# Fig. 9 on `{report['sweep']}`: flank angle (deg), mean (range; seed sd)",
        "",
        "| setting | "
        + " | ".join(f"friction {f:g}" for f in fs)
        + " | rises beyond the spread | deposit s |",
        "| --- |" + " --- |" * len(fs) + " --- | --- |",
    ]
    for r in report["rows"]:
        name = ", ".join(f"{k.removeprefix('physics.')}={v}" for k, v in r["values"].items())
        cells = [
            f"{s['mean']:.1f} ({s['min']:.1f}-{s['max']:.1f}; {s['sd']:.1f})"
            for f in fs
            for s in [r["by_friction"][f]]
        ]
        rises = " / ".join("yes" if x else "no" for x in r["rises"])
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {rises} | {r['deposit_s']:.1f} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path)
    parser.add_argument("--name")
    args = parser.parse_args()
    report = read(Store(args.results))
    name = args.name or args.results.name
    (RESULTS / f"{name}.json").write_text(json.dumps(report, indent=1, default=str) + "\n")
    (RESULTS / f"{name}.md").write_text(table(report))
    print(table(report))


if __name__ == "__main__":
    main()
