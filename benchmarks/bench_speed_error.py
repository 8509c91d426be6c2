"""Speed against error from a finished ``sweeps/speed-vs-error.toml`` sweep: a table and a plot.

The sweep's ``variant`` axis lists models and settings, the reference (``full`` with its
defaults) first; ``kind`` the kinds of scene; ``seed`` the seeds. For each variant and
kind, every run is compared (:func:`sandpic.metrics.errors`) with the reference runs of
the *other* seeds, and the reference's own spread is the same comparison between its
runs of different seeds: so the reference itself sits exactly at its spread (ratio 1), and
a variant whose ratio is at most 1 is as close to the reference as the reference is to
itself. Writes ``speed_error.json``, ``speed_error.md`` and ``speed_error.png`` (deposit
time against the mean error ratio, Pareto front marked, the spread at 1 and twice it at 2)::

    PYTHONPATH=. python benchmarks/bench_speed_error.py results/speed-vs-error

``--seeds 3`` compares each variant's runs at seed 3 alone (a model fitted on the other
seeds: ``sweeps/speed-vs-error-surface-flow.toml``); ``--name`` names the files written;
``--add RESULTS`` reads the variants of another sweep on the same kinds and seeds beside
these, against this one's reference (``sweeps/speed-vs-error-sleep.toml``).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from sandpic.metrics import MEASURES, errors
from sandpic.sweep.store import Store

RESULTS = Path(__file__).parent / "results"


def analyse(
    store: Store,
    seeds: list[int] | None = None,
    reference: int = 0,
    added: list[Store] | None = None,
) -> dict[str, Any]:
    """The table of the module docstring, as data. With ``seeds``, each variant's runs at
    those seeds alone are compared (still against the reference's runs at the other
    seeds, and read against the spread of all the reference's runs). ``reference``: the
    index of the reference on the variant axis (the first by default); speed-ups are
    against its deposit time. ``added``: sweeps of more variants on the same kinds and
    seeds (in the same order), read against this one's reference; their variants follow
    this one's, numbered on."""
    doc = store.read_plan()
    variants, runs, seed_values = _variants(store)
    for other in added or []:
        more, more_runs, _ = _variants(other)
        for (v, kind), by_seed in more_runs.items():
            runs[(v + len(variants), kind)] = by_seed
        variants += more
    kinds = sorted({k for _, k in runs})
    ref = reference
    spread = {kind: _mean_errors(runs[(ref, kind)], runs[(ref, kind)]) for kind in kinds}
    rows: list[dict[str, Any]] = []
    for v, variant in enumerate(variants):
        per_kind = {}
        times = []
        for kind in kinds:
            if not runs.get((v, kind)):
                continue
            mine = {
                s: ds
                for s, ds in runs[(v, kind)].items()
                if seeds is None or seed_values[s] in seeds
            }
            if not mine:
                continue
            err = _mean_errors(mine, runs[(ref, kind)])
            per_kind[kind] = {
                m: {
                    "error": err[m],
                    "spread": spread[kind][m],
                    "ratio": _ratio(err[m], spread[kind][m]),
                }
                for m in MEASURES
            }
            times += [float(ds.deposit_time) for ds in mine.values()]
        if not per_kind:
            continue
        ratios = [
            c["ratio"] for k in per_kind.values() for c in k.values() if c["ratio"] is not None
        ]
        rows.append(
            {
                "index": v,
                "variant": variant,
                "deposit_s": float(np.mean(times)),
                "by_kind": per_kind,
                "mean_ratio": float(np.mean(ratios)) if ratios else None,
                "worst_ratio": float(np.max(ratios)) if ratios else None,
            }
        )
    ref_time = next(r["deposit_s"] for r in rows if r["index"] == ref)
    for row in rows:
        row["speedup"] = ref_time / row["deposit_s"] if row["deposit_s"] else None
    front = _pareto([(r["deposit_s"], r["mean_ratio"]) for r in rows])
    for i, row in enumerate(rows):
        row["pareto"] = i in front
    kind_axis = next((a for a in doc["axes"] if a["name"] == "kind"), None)
    names_of_kinds = ["scene"]
    if kind_axis:  # each kind by the values in which the kinds differ
        points = kind_axis["values"]
        differ = [i for i in range(len(points[0])) if len({str(p[i]) for p in points}) > 1]
        names_of_kinds = [" ".join(str(p[i]) for i in differ) for p in points]
    return {
        "sweep": doc["sweep"],
        "added": [other.read_plan()["sweep"] for other in added or []],
        "kinds": len(kinds),
        "kind_names": names_of_kinds,
        "reference": ref,
        "rows": rows,
    }


def _variants(
    store: Store,
) -> tuple[list[dict[str, Any]], dict[tuple[int, int], dict[int, xr.Dataset]], list[int]]:
    """A sweep's variants (their keys and values), its finished runs by ``(variant, kind)``
    and then seed index, and its seeds."""
    doc = store.read_plan()
    names = [a["name"] for a in doc["axes"]]
    variant_axis = next(a for a in doc["axes"] if a["name"] == "variant")
    at = {name: names.index(name) for name in ("variant", "kind", "seed") if name in names}
    seed_axis = next(a for a in doc["axes"] if a["name"] == "seed")
    seed_values = [int(v[0]) if isinstance(v, list) else int(v) for v in seed_axis["values"]]
    runs: dict[tuple[int, int], dict[int, xr.Dataset]] = defaultdict(dict)
    for run in doc["runs"]:
        if store.read_run(run["id"]) is None:
            continue
        index = run["index"]
        key = (index[at["variant"]], index[at["kind"]] if "kind" in at else 0)
        with xr.open_dataset(store.run_path(run["id"]), engine="h5netcdf") as ds:
            runs[key][index[at["seed"]]] = ds.load()
    variants = [dict(zip(variant_axis["keys"], p, strict=True)) for p in variant_axis["values"]]
    return variants, runs, seed_values


def _mean_errors(runs: dict[int, xr.Dataset], reference: dict[int, xr.Dataset]) -> dict[str, float]:
    """Mean error of each run against the reference runs of the other seeds."""
    pairs = [errors(ds, reference[r]) for s, ds in runs.items() for r in reference if r != s]
    if not pairs:
        return dict.fromkeys(MEASURES, float("nan"))
    return {m: float(np.mean([p[m] for p in pairs])) for m in MEASURES}


def _ratio(error: float, spread: float) -> float | None:
    return error / spread if spread > 0 else None


def _pareto(points: list[tuple[float, float | None]]) -> set[int]:
    """Indices of the points no other is both faster and closer than."""
    out = set()
    for i, (t, e) in enumerate(points):
        if e is None:
            continue
        beaten = any(
            t2 <= t and e2 is not None and e2 <= e and (t2, e2) != (t, e) for t2, e2 in points
        )
        if not beaten:
            out.add(i)
    return out


def label(variant: dict[str, Any], reference: dict[str, Any]) -> str:
    """The variant's model and the settings in which it differs from the reference."""
    model = variant.get("physics.model", "")
    other = [
        f"{k.removeprefix('physics.')}={v}"
        for k, v in variant.items()
        if k != "physics.model" and v != reference.get(k)
    ]
    return " ".join([model, *other]).strip() or "reference"


def write(report: dict[str, Any], out: Path, name: str = "speed_error") -> None:
    """``<name>.json``, ``.md`` and ``.png`` into ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    (out / f"{name}.json").write_text(json.dumps(report, indent=1) + "\n")
    reference = next(r for r in report["rows"] if r["index"] == report["reference"])["variant"]
    kinds = report["kind_names"]
    lines = [
        "| variant | deposit s | speed-up | mean error / spread | worst | "
        + " | ".join(f"worst, {k}" for k in kinds)
        + " | Pareto |",
        "| --- | --- | --- | --- | --- |" + " --- |" * len(kinds) + " --- |",
    ]
    for r in report["rows"]:
        per_kind = [
            _num(_worst(r["by_kind"][k])) if k in r["by_kind"] else "" for k in range(len(kinds))
        ]
        lines.append(
            f"| {label(r['variant'], reference)} | {r['deposit_s']:.2f} | {r['speedup']:.1f} | "
            f"{_num(r['mean_ratio'])} | {_num(r['worst_ratio'])} | "
            + " | ".join(per_kind)
            + f" | {'yes' if r['pareto'] else ''} |"
        )
    (out / f"{name}.md").write_text("\n".join(lines) + "\n")
    fig, ax = plt.subplots(figsize=(8, 5), dpi=100)
    rows = [r for r in report["rows"] if r["mean_ratio"] is not None]
    ax.scatter([r["deposit_s"] for r in rows], [r["mean_ratio"] for r in rows])
    for r in rows:
        ax.annotate(label(r["variant"], reference), (r["deposit_s"], r["mean_ratio"]), fontsize=6)
    front = sorted((r["deposit_s"], r["mean_ratio"]) for r in rows if r["pareto"])
    ax.plot(*zip(*front, strict=True), "g-", lw=1, label="Pareto front")
    ax.axhline(1.0, color="k", ls="--", lw=1, label="reference's own seed spread")
    ax.axhline(2.0, color="grey", ls=":", lw=1, label="twice the spread")
    ax.set_xscale("log")
    ax.set_xlabel("deposit time per run (s)")
    ax.set_ylabel("error / reference spread (mean of measures and scene kinds)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / f"{name}.png")
    plt.close(fig)


def _worst(by_measure: dict[str, dict[str, Any]]) -> float | None:
    ratios = [c["ratio"] for c in by_measure.values() if c["ratio"] is not None]
    return max(ratios) if ratios else None


def _num(v: float | None) -> str:
    return "" if v is None else f"{v:.2f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("results", type=Path, help="results folder of the speed-vs-error sweep")
    parser.add_argument("--out", type=Path, default=RESULTS)
    parser.add_argument(
        "--seeds", type=int, nargs="+", help="compare each variant's runs at these seeds only"
    )
    parser.add_argument("--name", default="speed_error", help="stem of the files written")
    parser.add_argument(
        "--reference", type=int, default=0, help="index of the reference on the variant axis"
    )
    parser.add_argument(
        "--add",
        type=Path,
        action="append",
        default=[],
        help="results folder of a sweep of more variants on the same kinds and seeds",
    )
    args = parser.parse_args()
    report = analyse(
        Store(args.results),
        args.seeds,
        reference=args.reference,
        added=[Store(a) for a in args.add],
    )
    report["seeds"] = args.seeds
    report["command"] = "PYTHONPATH=. python " + " ".join(sys.argv)
    write(report, args.out, args.name)
    print((args.out / f"{args.name}.md").read_text())


if __name__ == "__main__":
    main()
