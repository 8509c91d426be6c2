"""Fig. 9's claims from a finished sweep: the pile's flanks against friction
(``sweeps/fig9-reference.toml``) or against the grains' size (``sweeps/grain-size.toml``).

For each value of ``--axis`` (``physics.friction`` unless told; the keys zipped with it go
with it), and each setting of the sweep's other axes but the seed, five measures of the
final surface (the top of the pile in each 1 px column), each as the mean, range and
standard deviation over seeds:

- ``band``: the median slope between 20 % and 80 % of the pile's height
  (:func:`benchmarks.bench_physics.slope_angles`);
- ``mean``: the mean slope over 8 px (:func:`sandpic.metrics.slope_angle`, the studies'
  ``slope``);
- ``steep75``, ``steep90``, ``steep95``: the 75th, 90th and 95th percentile of that 8 px
  slope over the columns: the angle of the steepest flanks, however little of the width
  they take.

A pile that rises with the axis "beyond the spread" does so at each step up of the axis by
more than the larger of the two seed deviations. Writes ``benchmarks/results/<name>.json``
and ``.md``::

    PYTHONPATH=. python benchmarks/bench_fig9.py results/fig9-reference [--name NAME]
        [--axis physics.friction]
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
from numpy.typing import NDArray

from benchmarks.bench_physics import slope_angles
from sandpic.metrics import SLOPE_SPAN, slope_angle
from sandpic.sweep.store import Store

RESULTS = Path(__file__).parent / "results"
STEEP = {"steep75": 75.0, "steep90": 90.0, "steep95": 95.0}
MEASURES = ["band", "mean", *STEEP]


def measures(surface: NDArray[np.float64]) -> dict[str, float]:
    """Every measure of one final surface, degrees.

    Examples
    --------
    >>> m = measures(np.r_[np.zeros(80), np.arange(20.0), np.full(100, 19.0)])
    >>> round(m["mean"], 1), round(m["steep95"], 1)  # a 45-degree cliff in a flat plain
    (4.7, 45.0)
    """
    rise = np.abs(surface[SLOPE_SPAN:] - surface[:-SLOPE_SPAN]) / SLOPE_SPAN
    angles = np.degrees(np.arctan(rise))
    return {
        "band": slope_angles(list(surface)),
        "mean": slope_angle(surface),
        **{name: float(np.percentile(angles, q)) for name, q in STEEP.items()},
    }


def _stats(values: list[float]) -> dict[str, Any]:
    a = np.asarray(values)
    return {
        "mean": float(a.mean()),
        "min": float(a.min()),
        "max": float(a.max()),
        "sd": float(a.std(ddof=1)) if a.size > 1 else float("nan"),
        "seeds": int(a.size),
        "values": a.tolist(),
    }


def _label(value: Any) -> str:
    return json.dumps(value) if isinstance(value, list) else f"{value:g}"


def zipped_with(runs: list[dict[str, Any]], axis: str) -> set[str]:
    """The keys that change with ``axis`` and with it alone (a sweep's ``zip`` table): one
    value of each for each of the axis'."""
    by_axis: dict[str, dict[str, set[str]]] = defaultdict(lambda: defaultdict(set))
    for run in runs:
        values = run["values"]
        for k, v in values.items():
            by_axis[k][json.dumps(values[axis])].add(json.dumps(v))
    axis_values = len(by_axis[axis])
    return {
        k
        for k, seen in by_axis.items()
        if k != axis
        and all(len(v) == 1 for v in seen.values())
        and len(set().union(*seen.values())) == axis_values > 1
    }


def read(store: Store, axis: str) -> dict[str, Any]:
    """Each setting's measures by the axis' value (and the keys zipped with it), over the
    seeds."""
    doc = store.read_plan()
    along = {axis, "seed", *zipped_with(doc["runs"], axis)}
    groups: dict[str, dict[str, list[dict[str, float]]]] = defaultdict(lambda: defaultdict(list))
    times: dict[str, list[float]] = defaultdict(list)
    for run in doc["runs"]:
        if store.read_run(run["id"]) is None:
            continue
        values = run["values"]
        other = {k: v for k, v in values.items() if k not in along}
        key = json.dumps(other, sort_keys=True)
        with xr.open_dataset(store.run_path(run["id"]), engine="h5netcdf") as ds:
            groups[key][json.dumps(values[axis])].append(measures(ds.surface.values))
            times[key].append(float(ds.deposit_time))
    rows = []
    for key, by_value in sorted(groups.items()):
        order = sorted(by_value, key=lambda v: np.mean(json.loads(v)))
        stats = {
            m: {_label(json.loads(v)): _stats([r[m] for r in by_value[v]]) for v in order}
            for m in MEASURES
        }
        rises = {
            m: [
                s[b]["mean"] - s[a]["mean"] > max(s[a]["sd"], s[b]["sd"])
                for a, b in itertools.pairwise(s)
            ]
            for m, s in stats.items()
        }
        rows.append(
            {
                "values": json.loads(key),
                "by_value": stats,
                "rises": rises,
                "deposit_s": float(np.mean(times[key])),
            }
        )
    zipped = sorted(along - {axis, "seed"})
    return {
        "sweep": doc["sweep"],
        "axis": axis,
        "zipped": zipped,
        "measures": MEASURES,
        "rows": rows,
    }


def table(report: dict[str, Any]) -> str:
    axis = report["axis"]
    lines = [
        f"# `{report['sweep']}`: the surface's slope (deg) against `{axis}`, mean (range; seed sd)",
        "",
        "band: median slope between 20 and 80 % of the height; mean: mean 8 px slope; "
        "steepN: its Nth percentile over the columns. Rises: each step up of the axis "
        "beyond the larger seed deviation.",
    ]
    for r in report["rows"]:
        name = ", ".join(f"{k.removeprefix('physics.')}={v}" for k, v in r["values"].items())
        labels = list(next(iter(r["by_value"].values())))
        lines += [
            "",
            f"## {name or 'as swept'} (deposit {r['deposit_s']:.1f} s a run)",
            "",
            f"| measure | {' | '.join(f'{axis} {v}' for v in labels)} | rises |",
            "| --- |" + " --- |" * len(labels) + " --- |",
        ]
        for m in report["measures"]:
            cells = [
                f"{s['mean']:.1f} ({s['min']:.1f}-{s['max']:.1f}; {s['sd']:.1f})"
                for s in r["by_value"][m].values()
            ]
            rises = " / ".join("yes" if x else "no" for x in r["rises"][m])
            lines.append(f"| {m} | " + " | ".join(cells) + f" | {rises} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path)
    parser.add_argument("--name")
    parser.add_argument("--axis", default="physics.friction")
    args = parser.parse_args()
    report = read(Store(args.results), args.axis)
    name = args.name or args.results.name
    (RESULTS / f"{name}.json").write_text(json.dumps(report, indent=1, default=str) + "\n")
    (RESULTS / f"{name}.md").write_text(table(report))
    print(table(report))


if __name__ == "__main__":
    main()
