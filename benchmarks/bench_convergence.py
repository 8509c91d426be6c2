"""The convergence of the reference from a finished ``sweeps/convergence.toml`` sweep (or
``convergence-deep.toml``): every measure against the finest setting, beside the seed
spread, and the coarsest setting that has converged.

The sweep's ``variant`` axis refines the numerics of numba ``full`` one at a time at the same
physics (``physics.substeps``, ``iterations``, ``overlap_fix``, ``slop``). Two readings:

- The error measures (:data:`sandpic.metrics.MEASURES`) of each variant's runs against the
  finest variant's runs of the other seeds, over the finest's own spread
  (:func:`benchmarks.bench_speed_error.analyse` with the finest as its reference): 1 is as
  close as the finest is to itself. A variant has converged on a measure and kind when its
  ratio is at most 1.5: within half the seed spread of the finest.
- Two numbers of each run, the study's mean |slope| of the surface (degrees) and the pile's
  mean height (px), as a mean over the seeds with the seeds' standard deviation; against
  the step (``substeps``), Richardson's extrapolation from the three finest steps where the
  changes shrink (an observed order ``p`` and the limit), else none.

The finest variant is the one with the most solver work a base step
(``substeps * iterations``) unless ``--finest`` names its index. The converged reference
is the cheapest variant (deposit time) within 1.5 on every measure and kind and whose mean
slope and height lie within half the finest's seed deviation of the finest's. Writes
``<name>.json``, ``.md`` and ``.png`` under ``benchmarks/results/``::

    PYTHONPATH=. python benchmarks/bench_convergence.py results/convergence [--name convergence]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from benchmarks.bench_speed_error import analyse
from sandpic.metrics import MEASURES, slope_angle
from sandpic.sweep.store import Store

RESULTS = Path(__file__).parent / "results"
#: A variant has converged on a measure when its error over the finest's spread is at most
#: this (within half the spread of the finest).
CONVERGED = 1.5
#: Its mean slope and height may lie this many of the finest's seed deviations away.
SCALAR_TOLERANCE = 0.5
SCALARS = ("slope_deg", "height_px")

#: A variant's settings, read with the engines' defaults where the sweep leaves them out.
DEFAULTS = {
    "physics.substeps": 1,
    "physics.iterations": 10,
    "physics.overlap_fix": 0.3,
    "physics.slop": 0.05,
}


def settings(variant: dict[str, Any]) -> dict[str, Any]:
    return {k: variant.get(k, v) for k, v in DEFAULTS.items()}


def work(variant: dict[str, Any]) -> float:
    s = settings(variant)
    return float(s["physics.substeps"] * s["physics.iterations"])


def scalars(store: Store) -> dict[tuple[int, int], dict[str, list[float]]]:
    """Each run's mean |slope| and mean pile height, by (variant, kind), in seed order."""
    doc = store.read_plan()
    names = [a["name"] for a in doc["axes"]]
    at = {n: names.index(n) for n in ("variant", "kind", "seed") if n in names}
    out: dict[tuple[int, int], dict[str, list[float]]] = {}
    for run in sorted(doc["runs"], key=lambda r: r["index"][at["seed"]]):
        if store.read_run(run["id"]) is None:
            continue
        index = run["index"]
        key = (index[at["variant"]], index[at["kind"]] if "kind" in at else 0)
        with xr.open_dataset(store.run_path(run["id"]), engine="h5netcdf") as ds:
            surface = ds.surface.values
        row = out.setdefault(key, {name: [] for name in SCALARS})
        row["slope_deg"].append(slope_angle(surface))
        row["height_px"].append(float(surface.mean()))
    return out


def richardson(values: list[float]) -> dict[str, float] | None:
    """From a measure at steps ``h, h/2, h/4`` (the three finest, coarse to fine): the
    observed order and the limit, when the changes shrink; else None (noise-bound)."""
    a, b, c = values
    d1, d2 = b - a, c - b
    if d1 == 0 or d2 == 0 or np.sign(d1) != np.sign(d2) or abs(d2) >= abs(d1):
        return None
    p = math.log2(d1 / d2)
    return {"order": p, "limit": c + d2 / (2**p - 1)}


def study(store: Store, finest: int | None = None) -> dict[str, Any]:
    doc = store.read_plan()
    variants = next(a for a in doc["axes"] if a["name"] == "variant")
    points = [dict(zip(variants["keys"], p, strict=True)) for p in variants["values"]]
    if finest is None:
        finest = max(range(len(points)), key=lambda i: work(points[i]))
    report = analyse(store, reference=finest)
    numbers = scalars(store)
    kinds = report["kind_names"]
    for row in report["rows"]:
        v = row["index"]
        row["settings"] = settings(row["variant"])
        row["scalars"] = {}
        for k in range(len(kinds)):
            if (v, k) not in numbers:
                continue
            mine, ref = numbers[(v, k)], numbers.get((finest, k))
            row["scalars"][k] = {}
            for name in SCALARS:
                mean, sd = float(np.mean(mine[name])), float(np.std(mine[name], ddof=1))
                entry = {"mean": mean, "seed_sd": sd, "values": mine[name]}
                if ref is not None:
                    ref_sd = float(np.std(ref[name], ddof=1))
                    entry["shift"] = mean - float(np.mean(ref[name]))
                    entry["shift_over_sd"] = entry["shift"] / ref_sd if ref_sd else None
                row["scalars"][k][name] = entry
        ratios = [c["ratio"] for by in row["by_kind"].values() for c in by.values() if c["ratio"]]
        shifts = [
            abs(e["shift_over_sd"])
            for by in row["scalars"].values()
            for e in by.values()
            if e.get("shift_over_sd") is not None
        ]
        row["converged"] = bool(
            ratios
            and max(ratios) <= CONVERGED
            and (not shifts or max(shifts) <= SCALAR_TOLERANCE)
            and len(row["by_kind"]) == len(kinds)
        )
    steps = _along_the_step(report, numbers, len(kinds))
    converged = [r for r in report["rows"] if r["converged"]]
    chosen = min(converged, key=lambda r: r["deposit_s"]) if converged else None
    today = next((r for r in report["rows"] if r["settings"] == DEFAULTS), report["rows"][0])
    return {
        **report,
        "finest": finest,
        "steps": steps,
        "reference": None if chosen is None else chosen["index"],
        "reference_cost_over_today": None
        if chosen is None
        else chosen["deposit_s"] / today["deposit_s"],
    }


def _along_the_step(
    report: dict[str, Any], numbers: dict[tuple[int, int], dict[str, list[float]]], kinds: int
) -> dict[str, Any]:
    """The scalars against ``substeps`` at the other defaults, with Richardson's limit."""
    line = sorted(
        (r for r in report["rows"] if _only_substeps(r["settings"])),
        key=lambda r: r["settings"]["physics.substeps"],
    )
    out: dict[str, Any] = {"substeps": [r["settings"]["physics.substeps"] for r in line]}
    for k in range(kinds):
        for name in SCALARS:
            means = [float(np.mean(numbers[(r["index"], k)][name])) for r in line]
            out[f"{k}:{name}"] = {
                "means": means,
                "richardson": richardson(means[-3:]) if len(means) >= 3 else None,
            }
    return out


def _only_substeps(s: dict[str, Any]) -> bool:
    return all(s[k] == DEFAULTS[k] for k in DEFAULTS if k != "physics.substeps")


def label(s: dict[str, Any]) -> str:
    other = [f"{k.removeprefix('physics.')}={v}" for k, v in s.items() if v != DEFAULTS[k]]
    return " ".join(other) or "today's defaults"


def write(report: dict[str, Any], name: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    kinds = report["kind_names"]
    (RESULTS / f"{name}.json").write_text(json.dumps(report, indent=1) + "\n")
    finest = next(r for r in report["rows"] if r["index"] == report["finest"])
    lines = [
        f"# Convergence of numba full: `{report['sweep']}`",
        "",
        f"Against the finest setting, {label(finest['settings'])}. Error: each measure's "
        "error against the finest's runs of the other seeds over the finest's own seed "
        f"spread (converged: at most {CONVERGED}). Slope and height: mean over seeds, "
        "(seed deviation), and the shift from the finest in its seed deviations.",
        "",
        "| setting | deposit s | cost | worst error / spread | "
        + " | ".join(f"{k}: slope deg | {k}: height px" for k in kinds)
        + " | converged |",
        "| --- | --- | --- | --- |" + " --- | --- |" * len(kinds) + " --- |",
    ]
    today = next((r for r in report["rows"] if r["settings"] == DEFAULTS), report["rows"][0])
    for r in report["rows"]:
        worst = max(
            (c["ratio"] for by in r["by_kind"].values() for c in by.values() if c["ratio"]),
            default=float("nan"),
        )
        cells = []
        for k in range(len(kinds)):
            for n in SCALARS:
                e = r["scalars"].get(k, {}).get(n)
                if e is None:
                    cells.append("")
                    continue
                shift = e.get("shift_over_sd")
                cells.append(
                    f"{e['mean']:.2f} ({e['seed_sd']:.2f})"
                    + ("" if shift is None else f" {shift:+.2f} sd")
                )
        lines.append(
            f"| {label(r['settings'])} | {r['deposit_s']:.1f} | "
            f"{r['deposit_s'] / today['deposit_s']:.2f} | {worst:.2f} | "
            + " | ".join(cells)
            + f" | {'yes' if r['converged'] else ''} |"
        )
    lines += ["", "Worst error over spread by measure and kind:", ""]
    lines.append("| setting | " + " | ".join(f"{k}: {m}" for k in kinds for m in MEASURES) + " |")
    lines.append("| --- |" + " --- |" * (len(kinds) * len(MEASURES)))
    for r in report["rows"]:
        cells = [
            f"{r['by_kind'][k][m]['ratio']:.2f}"
            if k in r["by_kind"] and r["by_kind"][k][m]["ratio"] is not None
            else ""
            for k in range(len(kinds))
            for m in MEASURES
        ]
        lines.append(f"| {label(r['settings'])} | " + " | ".join(cells) + " |")
    lines += ["", "Against the step (the other settings at today's defaults):", ""]
    steps = report["steps"]
    for k in range(len(kinds)):
        for n in SCALARS:
            entry = steps[f"{k}:{n}"]
            rich = entry["richardson"]
            tail = (
                f"Richardson: order {rich['order']:.2f}, limit {rich['limit']:.2f}"
                if rich
                else "Richardson: none (the changes do not shrink: noise-bound)"
            )
            lines.append(
                f"- {kinds[k]}, {n}: "
                + ", ".join(
                    f"{m:.2f} at {s}"
                    for s, m in zip(steps["substeps"], entry["means"], strict=True)
                )
                + f" substeps; {tail}"
            )
    chosen = report["reference"]
    lines += [""]
    if chosen is None:
        lines.append("No setting has converged by this reading.")
    else:
        row = next(r for r in report["rows"] if r["index"] == chosen)
        lines.append(
            f"Converged reference: {label(row['settings'])}, "
            f"{report['reference_cost_over_today']:.2f} times today's deposit time."
        )
    (RESULTS / f"{name}.md").write_text("\n".join(lines) + "\n")

    fig, axes = plt.subplots(2, len(kinds), figsize=(4 * len(kinds), 6.5), squeeze=False)
    for k in range(len(kinds)):
        for j, n in enumerate(SCALARS):
            ax = axes[j][k]
            for r in report["rows"]:
                e = r["scalars"].get(k, {}).get(n)
                if e is None:
                    continue
                s = r["settings"]
                shift = {10: 1.0, 30: 1.08, 100: 1.16}.get(s["physics.iterations"], 1.24)
                x = s["physics.substeps"] * shift  # side by side at one step
                marker = {10: "o", 30: "s", 100: "^"}.get(s["physics.iterations"], "x")
                colour = (
                    "C0" if s["physics.overlap_fix"] == 0.3 and s["physics.slop"] == 0.05 else "C3"
                )
                ax.errorbar(x, e["mean"], yerr=e["seed_sd"], fmt=marker, color=colour, capsize=3)
            ref = finest["scalars"].get(k, {}).get(n)
            if ref is not None:
                ax.axhspan(
                    ref["mean"] - SCALAR_TOLERANCE * ref["seed_sd"],
                    ref["mean"] + SCALAR_TOLERANCE * ref["seed_sd"],
                    color="grey", alpha=0.2, label="finest +- half its seed sd",
                )  # fmt: skip
            ax.set_xscale("log", base=2)
            ax.set_xlabel("substeps")
            ax.set_ylabel(n)
            ax.set_title(kinds[k], fontsize=9)
    fig.suptitle(
        f"numba full, {report['sweep']}: mean over seeds, bars one seed sd; circles 10, "
        "squares 30, triangles 100 iterations; red: overlap_fix or slop halved; grey: the "
        "finest +- half its seed sd",
        fontsize=8,
    )
    fig.tight_layout()
    fig.savefig(RESULTS / f"{name}.png", dpi=90)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path)
    parser.add_argument("--finest", type=int, help="index of the finest variant")
    parser.add_argument("--name", help="name of the files written (default: the folder's)")
    args = parser.parse_args()
    report = study(Store(args.results), args.finest)
    write(report, args.name or args.results.name)
    print((RESULTS / f"{args.name or args.results.name}.md").read_text())


if __name__ == "__main__":
    sys.exit(main())
