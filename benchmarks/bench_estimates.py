"""``sandpic sweep plan``'s estimates against measured runs, for every shipped sweep.

Each sweep under ``sweeps/`` is planned, and three of its runs are measured: its cheapest,
its median and its dearest by the plan's estimate (fewer if it has fewer runs; a run that
two sweeps share, by id, is measured once). Each is computed in this process, one at a time,
on one thread, as a sweep's worker computes it and writes it
(:func:`sandpic.sweep.task.compute` keeping what its sweep keeps, then
:meth:`~sandpic.sweep.store.Store.write_run` into a scratch folder), after a tiny scene has
loaded each engine's kernels; its time is the two together. Run it on a quiet machine:
nothing else running on the other core. ``--again-under S`` measures again the stored runs
that took less than ``S`` seconds (the same runs, the others' times as they were), and the
sample of each sweep that has no stored run (a sweep added).

Per sweep the table gives the sampled runs' estimated and measured seconds and their ratio,
and the sweep's whole estimate with the same ratio applied (what the sweep would take, as
measured by its sample). Results go to ``benchmarks/results/estimates.json`` and ``.md``;
``tests/sweep/test_estimates.py`` checks today's estimates against the measured times there.
Run from the repository root::

    NUMBA_NUM_THREADS=1 PYTHONPATH=. python benchmarks/bench_estimates.py
    PYTHONPATH=. python benchmarks/bench_estimates.py --list       # the sample, not run
    PYTHONPATH=. python benchmarks/bench_estimates.py --table      # today's estimates against
                                                                   # the measured times stored
    PYTHONPATH=. python benchmarks/bench_estimates.py --fit        # cost constants fitted to them

``--table`` writes the ``.md`` again with today's estimates; ``--fit`` prints the constants of
the cost model (:mod:`sandpic.sweep.cost`) fitted to the measured runs (:func:`fit`);
``--large`` measures the :data:`LARGE` runs alone, between two measurements of the
machine's speed against the sample's day (:data:`SPEED`).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shlex
import sys
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results"

#: Runs that no shipped sweep holds and the estimates must hold too: numba ``full`` at its
#: defaults on fig14 at 400 px, 600 px and full size (the README's figure), falls and
#: widths past the sample's ``full`` runs (``--large`` measures them; they go in the fit,
#: scaled to the sample's day, and in a table of their own).
FULL = {"physics.model": "full", "physics.engine": "numba"}
LARGE = [("fig14-mountains.toml", {**FULL, "window.width": w}) for w in (400, 600, 1000)]
#: The sample's runs measured again beside the :data:`LARGE` runs, before and after them:
#: the machine's speed drifts from day to day (1.3-1.7 times on 2026-12-25), and the large
#: runs' times are scaled to the sample's day by the mean of the two (``sample_day_s``).
#: A sample measured again anew wants the large runs measured again after it.
SPEED = ("233fd218bde37c32", "670bbbf2e2817426", "c397f5a0b5b51253", "4c1cc2c60b7ffd13")
#: What measuring a run records.
MEASURED = ("measured_s", "deposit_s", "steps", "body_steps")
#: The physics keys recorded beside each run, the ones the cost model reads or may read.
KEYS = (
    "model", "engine", "substeps", "iterations", "friction", "restitution", "settling",
    "rolling_resistance", "bodies_in_flight",
)  # fmt: skip


def sample(plan: Any) -> list[Any]:
    """The cheapest, the median and the dearest run of ``plan`` by estimate (ties in the
    plan's order), each once."""
    runs = sorted(plan.runs, key=lambda r: r.estimate)  # stable: ties keep the plan's order
    picked = [runs[0], runs[len(runs) // 2], runs[-1]]
    return list({r.id: r for r in picked}.values())


def describe(scene: Any) -> dict[str, Any]:
    """What the cost model may read of a run's scene."""
    w, p = scene.window, scene.physics
    return {
        "grains": w.width * w.init_height,  # as Run.grains
        "width": w.width,
        "height": w.height,
        "flips": scene.flip_count,
        "sleep": bool(p.sleep),
        **{k: getattr(p, k) for k in KEYS},
    }


def warm_up(engines: set[str]) -> None:
    """Load (or compile) every kernel the body models use on each engine, untimed."""
    from sandpic import parse_scene
    from sandpic.physics import MODELS, simulate
    from sandpic.physics.stability import small_scene
    from sandpic.pipeline import prepare

    for engine in sorted(engines):
        for name, model in MODELS.items():
            variants = [{}] if name != "three_layer" or engine != "numba" else [{}, {"sleep": True}]
            for extra in variants if model.engine else [{}]:
                raw = small_scene(model=name, **extra)
                raw["physics"]["engine"] = engine
                scene = parse_scene(raw)
                p = prepare(scene)
                simulate(scene, p.grains, p.cells, p.schedule, rng=p.rng)


def fit(rows: list[dict[str, Any]]) -> None:
    """Print the cost constants of :mod:`sandpic.sweep.cost` that fit ``rows`` best: a
    least-squares line through the logarithm of each body model's measured deposit, over
    its grains and width as the cost has them today, with a constant for each model and
    engine, an exponent of the grains' fall for each model measured at more than one
    (the others take their layer model's or their model's on numba), and the exponents of
    friction each side of 0.4 and the factor of water, shared (substeps, iterations,
    rotating grains and bodies in flight divided out by their own measured factors), and
    ``full``'s exponent of the grains past ``LARGE_GRAINS`` (its ``large`` runs);
    then the rest of a run against its grains, on the runs of the models without an engine
    (whose time is mostly that rest)."""
    import numpy as np

    from sandpic.registry import MODELS
    from sandpic.scene import Physics
    from sandpic.scene_file import resolve_scene
    from sandpic.sweep.cost import (
        BODIES_IN_FLIGHT_COST,
        ITERATION_COST,
        LARGE_GRAINS,
        ROLLING_COST,
        SUBSTEP_COST,
        cell_count,
    )

    body = [r for r in rows if MODELS[r["model"]].engine]
    for r in body:
        w = resolve_scene(Path(r["scene"]), r["values"]).window
        r["fall"] = w.height - w.init_height
    keys = sorted({(r["model"], r["engine"]) for r in body})
    depths = {k: {r["fall"] for r in body if (r["model"], r["engine"]) == k} for k in keys}
    deep = sorted(k[0] for k in keys if len(depths[k]) > 1)
    # full alone keeps every grain in its solver (Model.large_cost)
    large = [
        m for m in ["full"] if any(r["model"] == m and r["grains"] > LARGE_GRAINS for r in body)
    ]
    x, y = [], []
    for r in body:
        key = (r["model"], r["engine"])
        default = Physics(model=r["model"], engine=r["engine"]).iterations
        depth = np.log(r["fall"] / 100)
        own = r["model"] if r["model"] in deep else "three_layer"
        mu = max(r["friction"], 0.05)
        x.append(
            [float(key == k) for k in keys]
            + [depth * (own == m) for m in deep]
            + [
                np.log(max(r["grains"], LARGE_GRAINS) / LARGE_GRAINS) * (m == r["model"])
                for m in large
            ]
            + [max(0.0, np.log(0.4 / mu)), max(0.0, np.log(mu / 0.4))]
            + [float(r["settling"] == "water")]
        )
        b = MODELS[r["model"]].cost_on(r["engine"])[1]
        fixed = ROLLING_COST[r["model"]] if r["rolling_resistance"] is not None else 1.0
        fixed *= BODIES_IN_FLIGHT_COST if r["bodies_in_flight"] else 1.0
        fixed *= (r["substeps"] or 1) ** SUBSTEP_COST
        fixed *= ((r["iterations"] or default) / default) ** ITERATION_COST
        y.append(np.log(r["deposit_s"] / fixed / (r["grains"] / 1e5) / (r["width"] / 1000) ** b))
    coef, *_ = np.linalg.lstsq(np.array(x), np.array(y), rcond=None)
    names = [f"a {m} {e}" for m, e in keys] + [f"fall {m}" for m in deep]
    names += [f"large {m}" for m in large]
    names += ["FRICTION_LOW", "FRICTION_HIGH", "WATER_COST"]
    for name, c in zip(names, coef, strict=True):
        value = np.exp(c) if name.startswith("a ") or name == "WATER_COST" else c
        print(f"{name:<26} {value:.3g}")
    fast = [r for r in rows if not MODELS[r["model"]].engine]
    cells = {r["id"]: cell_count(resolve_scene(Path(r["scene"]), r["values"])) for r in fast}
    for r in fast:
        print(
            f"{r['model']:<13} {r['engine']:<7} {r['grains']:>7} grains"
            f" {cells[r['id']]:>6.1f} cells  deposit {r['deposit_s']:.3f} s"
        )
    heightfield = [r for r in fast if r["model"] == "heightfield"]
    (per_cell, per_grain), *_ = np.linalg.lstsq(
        np.array([[cells[r["id"]], r["grains"] / 1e5] for r in heightfield], float),
        np.array([r["deposit_s"] for r in heightfield]),
        rcond=None,
    )
    print(f"heightfield: a = {per_grain:.3g}, cell_cost = {per_cell:.3g}")
    # the rest of a run against its grains, each run's error relative to its own time (the
    # small runs' few hundredths of a second weigh as much as the large runs' tenths);
    # surface_flow on pymunk spends 0.3 s outside its deposit that no other run does
    rest = [r for r in fast if (r["model"], r["engine"]) != ("surface_flow", "pymunk")]
    grains = np.array([r["grains"] * r["flips"] for r in rest], float)
    other = np.array([r["measured_s"] - r["deposit_s"] for r in rest])
    slope, intercept = np.polyfit(grains, other, 1, w=1 / other)
    print(f"SECONDS_PER_RUN = {intercept:.3f}, SECONDS_PER_GRAIN_OTHER = {slope:.2e}")


def measure(row: dict[str, Any]) -> None:
    """Compute the run of ``row`` and write its file as a worker does; its seconds and
    deposit into ``row``."""
    import tempfile

    from sandpic.sweep.store import Store
    from sandpic.sweep.task import compute

    with tempfile.TemporaryDirectory() as tmp:
        store = Store(Path(tmp))
        store.runs.mkdir(parents=True)
        start = time.perf_counter()
        ds = compute(row["scene"], row["values"], row["id"], keep=row["keep"])
        store.write_run(ds)
        row["measured_s"] = time.perf_counter() - start
    row["deposit_s"] = float(ds.deposit_time)
    row["steps"], row["body_steps"] = int(ds.steps), int(ds.body_steps)


def day_speed(stored: list[dict[str, Any]]) -> float:
    """Today's time of the :data:`SPEED` runs over their stored time (the sums'), each
    measured again here and not stored."""
    rows = [r for r in stored if r["id"] in SPEED]
    again = []
    for r in rows:
        row = {k: r[k] for k in ("id", "scene", "values", "keep")}
        measure(row)
        again.append(row["measured_s"])
    speed = sum(again) / sum(r["measured_s"] for r in rows)
    print(f"the day's speed: {speed:.3f} times the sample's times", flush=True)
    return speed


def large_row(name: str, values: dict[str, Any]) -> dict[str, Any]:
    """A row of :data:`LARGE`, as the sample's rows are, without its measurement."""
    from sandpic.scene_file import resolve_scene
    from sandpic.sweep.cost import estimate_seconds
    from sandpic.sweep.plan import run_id

    path = ROOT / "sweeps" / "scenes" / name
    scene = resolve_scene(path, values)
    return {"id": run_id(scene), "sweeps": [], "scene": str(path), "values": values,
            "keep": "grains", "estimate_s": estimate_seconds(scene), **describe(scene)}  # fmt: skip


def estimate_of(row: dict[str, Any]) -> float:
    """Today's estimate of a stored row's run, from its scene."""
    from sandpic.scene_file import resolve_scene
    from sandpic.sweep.cost import estimate_seconds

    return estimate_seconds(resolve_scene(Path(row["scene"]), row["values"]))


def plans(paths: list[Path]) -> list[tuple[Path, Any]]:
    from sandpic.sweep.plan import plan_sweep
    from sandpic.sweep.spec import load_sweep

    return [(path, plan_sweep(load_sweep(path))) for path in paths]


def table(rows: list[dict[str, Any]], planned: list[tuple[Path, Any]]) -> list[dict[str, Any]]:
    """Per sweep: the sample's estimate (today's code) against its measured time."""
    measured = {r["id"]: r["measured_s"] for r in rows}
    out = []
    for path, plan in planned:
        by_id = {r.id: r for r in plan.runs}
        ids = [i for r in rows for i in [r["id"]] if path.name in r["sweeps"] and i in by_id]
        est = sum(by_id[i].estimate for i in ids)
        meas = sum(measured[i] for i in ids)
        out.append(
            {
                "sweep": path.name,
                "runs": len(plan.runs),
                "sampled": len(ids),
                "sample_estimate_s": est,
                "sample_measured_s": meas,
                "ratio": est / meas if meas else float("nan"),
                "sweep_estimate_s": plan.estimate,
                "sweep_measured_s": plan.estimate * meas / est if est else float("nan"),
            }
        )
    return out


def markdown(doc: dict[str, Any], sweeps: list[dict[str, Any]]) -> str:
    lines = [
        "# `sweep plan`'s estimates against measured runs, every shipped sweep",
        "",
        f"`{doc['command']}` ({doc['time']}, {doc['machine']}, one thread, nothing else running)",
        "",
        "Each sweep's cheapest, median and dearest run by estimate, computed alone as a "
        "worker computes it. *ratio* is estimate over measured; *sweep, as measured* is the "
        "sweep's estimate scaled by its sample's ratio.",
        "",
        "| sweep | runs | sampled | sample estimate s | sample measured s | ratio "
        "| sweep estimate s | sweep, as measured s |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for s in sweeps:
        lines.append(
            f"| {s['sweep']} | {s['runs']} | {s['sampled']} | {s['sample_estimate_s']:.1f} "
            f"| {s['sample_measured_s']:.1f} | {s['ratio']:.2f} | {s['sweep_estimate_s']:.0f} "
            f"| {s['sweep_measured_s']:.0f} |"
        )
    lines += [
        "",
        "| run | sweeps | model | engine | grains | width | substeps | iterations | friction "
        "| sleep | estimate s | measured s | ratio |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in doc["runs"]:
        lines.append(
            f"| {r['id']} | {', '.join(r['sweeps'])} | {r['model']} | {r['engine']} "
            f"| {r['grains']} | {r['width']} | {r['substeps']} | {r['iterations']} "
            f"| {r['friction']} | {r['sleep']} | {r['estimate_s']:.1f} | {r['measured_s']:.1f} "
            f"| {r['estimate_s'] / r['measured_s']:.2f} |"
        )
    if doc.get("large"):
        lines += [
            "",
            "The reference on fig14 at the README's sizes, in no shipped sweep "
            f"(`{doc['large_command']}`):",
            "",
            "| run | model | grains | width | estimate s | measured s | the day's speed "
            "| on the sample's day s | ratio |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        for r in doc["large"]:
            lines.append(
                f"| {r['id']} | {r['model']} | {r['grains']} | {r['width']} "
                f"| {r['estimate_s']:.1f} | {r['measured_s']:.1f} | {r['day_speed']:.3f} "
                f"| {r['sample_day_s']:.1f} | {r['estimate_s'] / r['sample_day_s']:.2f} |"
            )
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweeps", type=Path, nargs="*", help="sweep files (default: sweeps/)")
    parser.add_argument("--list", action="store_true", help="list the sample; run nothing")
    parser.add_argument("--table", action="store_true", help="today's estimates, stored times")
    parser.add_argument("--fit", action="store_true", help="fit the cost to the stored times")
    parser.add_argument("--name", default="estimates")
    parser.add_argument("--again-under", type=float, metavar="S", help="measure these again")
    parser.add_argument("--large", action="store_true", help="measure the LARGE runs only")
    args = parser.parse_args()
    os.chdir(ROOT)
    paths = [p.resolve() for p in args.sweeps] or sorted((ROOT / "sweeps").glob("*.toml"))
    json_path = RESULTS / f"{args.name}.json"
    if args.fit:
        doc = json.loads(json_path.read_text())
        large = [{**r, "deposit_s": r["deposit_s"] / r["day_speed"]} for r in doc.get("large", [])]
        fit(doc["runs"] + large)
        return
    if args.large:
        doc = json.loads(json_path.read_text())
        warm_up({"numba"})
        before = day_speed(doc["runs"])
        doc["large"] = []
        for name, values in LARGE:
            row = large_row(name, values)
            measure(row)
            print(f"{row['id']} estimate {row['estimate_s']:7.1f} s  measured "
                  f"{row['measured_s']:7.1f} s", flush=True)  # fmt: skip
            doc["large"].append(row)
        speed = (before + day_speed(doc["runs"])) / 2
        for row in doc["large"]:
            row["day_speed"] = speed
            row["sample_day_s"] = row["measured_s"] / speed
        threads = os.environ.get("NUMBA_NUM_THREADS", "")
        when = datetime.now(UTC).isoformat(timespec="seconds")
        doc["large_command"] = (
            f"NUMBA_NUM_THREADS={threads} PYTHONPATH=. python {shlex.join(sys.argv)} ({when})"
        )
        json_path.write_text(json.dumps(doc, indent=1, default=str) + "\n")
        (RESULTS / f"{args.name}.md").write_text(markdown(doc, doc["sweeps"]))
        return
    planned = plans(paths)
    if args.table:
        doc = json.loads(json_path.read_text())
        by_id = {run.id: run for _, plan in planned for run in plan.runs}
        for r in doc["runs"]:
            r["estimate_s"] = by_id[r["id"]].estimate
        for r in doc.get("large", []):
            r["estimate_s"] = estimate_of(r)
        doc["sweeps"] = table(doc["runs"], planned)
        json_path.write_text(json.dumps(doc, indent=1, default=str) + "\n")
        (RESULTS / f"{args.name}.md").write_text(markdown(doc, doc["sweeps"]))
        print(markdown(doc, doc["sweeps"]))
        return
    chosen: dict[str, dict[str, Any]] = {}
    for path, plan in planned:
        for run in sample(plan):
            row = chosen.setdefault(
                run.id,
                {"id": run.id, "sweeps": [], "scene": str(plan.sweep.scene), "values": run.values,
                 "keep": plan.sweep.keep, "estimate_s": run.estimate, **describe(run.scene)},
            )  # fmt: skip
            row["sweeps"].append(path.name)
    if args.list:
        for r in sorted(chosen.values(), key=lambda r: r["estimate_s"]):
            print(f"{r['id']} {r['estimate_s']:7.1f} s  {', '.join(r['sweeps'])}  {r['model']}")
        total = sum(r["estimate_s"] for r in chosen.values())
        print(f"{len(chosen)} runs, {total:.0f} s estimated")
        return
    if args.again_under is not None:  # the stored sample, its quick runs measured again
        stored = json.loads(json_path.read_text())["runs"]
        by_id = {run.id: (path, plan, run) for path, plan in planned for run in plan.runs}
        chosen = {}
        for old in stored:
            path, plan, run = by_id[old["id"]]
            row = {
                **old,
                "keep": plan.sweep.keep,
                "estimate_s": run.estimate,
                **describe(run.scene),
            }
            if old["measured_s"] < args.again_under:
                for k in MEASURED:
                    row.pop(k)
            chosen[old["id"]] = row
        stored_sweeps = {name for r in stored for name in r["sweeps"]}
        for path, plan in planned:  # and the sample of a sweep added since
            if path.name in stored_sweeps:
                continue
            for run in sample(plan):
                if run.id not in chosen:
                    chosen[run.id] = {
                        "id": run.id, "sweeps": [], "scene": str(plan.sweep.scene),
                        "values": run.values, "keep": plan.sweep.keep,
                        "estimate_s": run.estimate, **describe(run.scene),
                    }  # fmt: skip
                if path.name not in chosen[run.id]["sweeps"]:
                    chosen[run.id]["sweeps"].append(path.name)
    warm_up({r["engine"] for r in chosen.values()})
    rows = []
    for r in sorted(chosen.values(), key=lambda r: r["estimate_s"]):
        if "measured_s" not in r:
            measure(r)
            print(f"{r['id']} estimate {r['estimate_s']:7.1f} s  measured {r['measured_s']:7.1f} s",
                  flush=True)  # fmt: skip
        rows.append(r)
    doc = {
        "command": f"NUMBA_NUM_THREADS={os.environ.get('NUMBA_NUM_THREADS', '')} "
        + "PYTHONPATH=. python "
        + shlex.join(sys.argv),
        "time": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores",
        "runs": rows,
    }
    if json_path.exists():  # the large runs, measured on their own (--large), kept
        old = json.loads(json_path.read_text())
        doc.update({k: old[k] for k in ("large", "large_command") if k in old})
    sweeps = table(rows, planned)
    doc["sweeps"] = sweeps
    json_path.write_text(json.dumps(doc, indent=1, default=str) + "\n")
    (RESULTS / f"{args.name}.md").write_text(markdown(doc, sweeps))
    print(markdown(doc, sweeps))


if __name__ == "__main__":
    main()
