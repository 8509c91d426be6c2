"""A picture's pour through the paper's release, in LAMMPS beside numba ``full``: Fig. 9's
scene (``sweeps/scenes/fig9.toml``, 10,000 grains) as ``sweeps/fig9-reference.toml`` pours
it at the converged settings (4 substeps, 30 iterations), each cell's grains thrown by
Eq. 2 towards its 15 mm (75 px) outlet.

LAMMPS (``benchmarks/lammps/pour.in``) gets the release that sandpic computes: every solver
step's grains (the scene's release order, ``physics.release_rate`` a base step), where they
start in their cells, with their throw (:func:`sandpic.physics.release.launch_velocity`) in
px per time unit ``sqrt(d / g)`` (one base step is ``sqrt(G)`` of it, ``G`` the gravity a
step), the classes' diameters and their densities' ratios. The contacts are soft (Hooke with
history, normal stiffness ``--kn`` in ``m g / d``) where sandpic's are rigid; then the pile
settles for ``--settle`` time units (80 by default; the release takes about 22, and sandpic's
runs end 43-79 time units after the start).

Measured on both final piles (the finished reference sweep's run files for sandpic, read
from ``results``): the surface (the top of the highest disc in each 1 px column),
:func:`benchmarks.bench_fig9.measures` of it, its mean height, and the packing fraction of
the band from 10 % to 50 % of the mean height. Writes ``benchmarks/results/<name>.json``
and ``.md`` (mean and range over seeds)::

    PYTHONPATH=. python benchmarks/bench_pour.py results/fig9-reference [--friction 0.1 0.4
        0.9] [--seeds 1 2] [--reference-seeds 1 2 3 4 5] [--kn 2e4] [--settle 80]
        [--jobs 1] [--name pour] [--rows results/pour-rows]

(``--rows``: each LAMMPS pour's row, kept; a pour found there is not run again.)

LAMMPS (Debian's ``lammps``, the ``lmp`` command) is a benchmark of ours, not a dependency.
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import NDArray

from benchmarks.bench_fig9 import measures
from sandpic.physics.release import launch_velocity
from sandpic.physics.units import stepping
from sandpic.pipeline import prepare
from sandpic.scene import Scene
from sandpic.scene_file import load_scene
from sandpic.sweep.store import Store

RESULTS = Path(__file__).parent / "results"
LAMMPS_INPUT = Path(__file__).parent / "lammps" / "pour.in"
SCENE = Path(__file__).parents[1] / "sweeps" / "scenes" / "fig9.toml"
CONVERGED = ["physics.model=full", "physics.engine=numba", "physics.substeps=4",
             "physics.iterations=30"]  # fmt: skip
MEASURES = ["mean", "steep90", "steep95", "height_px", "packing"]


def pour_scene(friction: float, seed: int) -> Scene:
    """Fig. 9's scene as the reference sweep runs it at ``friction`` and ``seed``."""
    return load_scene(SCENE, [*CONVERGED, f"physics.friction={friction}", f"seed={seed}"])


def release_commands(scene: Scene, kn: float) -> tuple[str, int]:
    """The LAMMPS commands of the scene's release (module docstring), and its grains."""
    prepared = prepare(scene)
    grains, steps = prepared.grains, stepping(scene)
    n_sub = steps.substeps
    tau = math.sqrt(steps.gravity * n_sub**2)  # time units a base step
    vx = launch_velocity(scene, grains, prepared.cells, steps) * n_sub / tau
    diameter = np.asarray(scene.diameter_px())[grains.cls]
    density = np.asarray(scene.grains.density)[grains.cls] / max(scene.grains.density)
    dt = math.pi * math.sqrt(0.125 / kn) / 25.0
    height = float(scene.window.height)
    order, rate = prepared.schedule.grain_order, scene.physics.release_rate
    lines, released, t, atom, done = [], 0, 0, 0, 0
    while released < order.size:
        batch = order[released : steps.released_by(t, rate)]
        released += batch.size
        for g in batch:
            atom += 1
            lines += [
                f"create_atoms 1 single {grains.x[g]:.6f} {height - grains.y[g]:.6f} 0.0 units box",
                f"set atom {atom} diameter {diameter[g]:.6f} density/disc "
                f"{density[g] * 4 / math.pi:.7f}",
                f"set atom {atom} vx {vx[g]:.7f} vy 0.0",
            ]
        t += 1
        due = round(t * tau / n_sub / dt)
        lines.append(f"run {due - done} post no")
        done = due
    return "\n".join(lines) + "\n", int(order.size)


def surface_of(x: NDArray[np.float64], top: NDArray[np.float64], width: int) -> NDArray[np.float64]:
    """The top of the highest disc in each 1 px column (``top``: a disc's highest point)."""
    surface = np.zeros(width)
    np.maximum.at(surface, np.clip(np.floor(x).astype(int), 0, width - 1), top)
    return surface


def pile_measures(
    x: NDArray[np.float64], h: NDArray[np.float64], r: NDArray[np.float64], width: int
) -> dict[str, float]:
    """The measures of a final pile of discs at ``x``, heights ``h`` above the floor."""
    surface = surface_of(x, h + r, width)
    mean = float(surface.mean())
    band = (h >= 0.1 * mean) & (h < 0.5 * mean)
    packing = float((np.pi * r[band] ** 2).sum() / (width * 0.4 * mean))
    kept = measures(surface)
    return {**{m: kept[m] for m in ("mean", "steep90", "steep95")}, "height_px": mean,
            "packing": packing}  # fmt: skip


def lammps_pour(friction: float, seed: int, kn: float, settle: float) -> dict[str, Any]:
    scene = pour_scene(friction, seed)
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        text, n = release_commands(scene, kn)
        (work / "release.lmp").write_text(text)
        steps = stepping(scene)
        vt = steps.terminal / math.sqrt(steps.gravity)
        done = subprocess.run(
            ["lmp", "-in", str(LAMMPS_INPUT), "-var", "friction", str(friction), "-var", "kn",
             str(kn), "-var", "width", str(scene.window.width), "-var", "height",
             str(scene.window.height), "-var", "vt", f"{vt:.6f}", "-var", "release",
             "release.lmp", "-var", "settle", str(settle), "-var", "out", "pour.dump",
             "-log", "log.lammps", "-screen", "none"],
            check=False, cwd=work,
        )  # fmt: skip
        if done.returncode:
            log = (work / "log.lammps").read_text().splitlines()[-6:]
            raise RuntimeError(f"LAMMPS, friction {friction}, seed {seed}: " + " | ".join(log))
        rows = np.loadtxt(work / "pour.dump", skiprows=9)
    x, h, r = rows[:, 2], rows[:, 3], rows[:, 4] / 2.0
    return {"way": "lammps", "kn": kn, "friction": friction, "seed": seed,
            **pile_measures(x, h, r, scene.window.width), "lost": n - rows.shape[0],
            "seconds": time.perf_counter() - start,
            "x": x.tolist(), "h": h.tolist(), "r": r.tolist()}  # fmt: skip


def sandpic_pours(results: Path, frictions: list[float], seeds: list[int]) -> list[dict[str, Any]]:
    """The reference sweep's converged runs at ``frictions`` and ``seeds``, measured."""
    store = Store(results)
    rows = []
    for run in store.read_plan()["runs"]:
        v = run["values"]
        if v.get("physics.substeps") != 4 or v.get("physics.iterations") != 30:
            continue
        if v["physics.friction"] not in frictions or v["seed"] not in seeds:
            continue
        scene = pour_scene(v["physics.friction"], v["seed"])
        with xr.open_dataset(store.run_path(run["id"]), engine="h5netcdf") as ds:
            x, y = ds.grain_x.values, ds.grain_y.values
            r = np.asarray(scene.diameter_px())[ds.grain_class.values] / 2.0
            seconds = float(ds.deposit_time)
        h = scene.window.height - y
        rows.append({"way": "numba full", "kn": None, "friction": v["physics.friction"],
                     "seed": v["seed"], **pile_measures(x, h, r, scene.window.width),
                     "seconds": seconds, "x": x.tolist(), "h": h.tolist(),
                     "r": r.tolist()})  # fmt: skip
    return rows


def draw(runs: list[dict[str, Any]], seed: int, path: Path) -> None:
    """Both piles' surfaces at ``seed``, a panel per friction."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    frictions = sorted({r["friction"] for r in runs})
    fig, axes = plt.subplots(len(frictions), 1, figsize=(7, 2.2 * len(frictions)), sharex=True)
    for ax, f in zip(np.atleast_1d(axes), frictions, strict=True):
        for r in runs:
            if r["friction"] == f and r["seed"] == seed:
                x, h, rad = (np.asarray(r[k]) for k in ("x", "h", "r"))
                width = int(np.ceil(x.max()))
                name = f"LAMMPS kn {r['kn']:g}" if r["way"] == "lammps" else r["way"]
                ax.plot(surface_of(x, h + rad, width), label=name, lw=1)
        ax.set_title(f"friction {f:g}, seed {seed}", fontsize=8)
        ax.set_ylabel("height, px")
        ax.legend(fontsize=7)
    np.atleast_1d(axes)[-1].set_xlabel("x, px")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def table(doc: dict[str, Any]) -> str:
    ways = sorted({(r["way"], r["kn"] or 0.0) for r in doc["runs"]})
    names = [f"LAMMPS kn {kn:g}" if w == "lammps" else w for w, kn in ways]
    lines = [
        "# Fig. 9's pour through Eq. 2's release: LAMMPS against numba full (converged)",
        "",
        f"`{doc['command']}`",
        "",
        "mean, steep90, steep95: the surface's mean, 90th and 95th percentile 8 px slope (deg); "
        "height: the surface's mean (px); packing: 10-50 % of that height. "
        "Mean (range) over seeds.",
        "",
        "| friction | measure | " + " | ".join(names) + " |",
        "| --- | --- |" + " --- |" * len(names),
    ]
    for f in sorted({r["friction"] for r in doc["runs"]}):
        for m in MEASURES:
            cells = []
            for w, kn in ways:
                mine = [r for r in doc["runs"] if r["way"] == w and r["friction"] == f]
                vals = [r[m] for r in mine if (r["kn"] or 0.0) == kn]
                digits = 3 if m == "packing" else 1
                cells.append(
                    f"{np.mean(vals):.{digits}f} ({min(vals):.{digits}f}-{max(vals):.{digits}f}; "
                    f"{len(vals)})"
                    if vals
                    else "-"
                )
            lines.append(f"| {f:g} | {m} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _task(task: tuple[float, int, float, float, Path]) -> dict[str, Any]:
    """One LAMMPS pour, kept in ``rows`` (a finished pour is not poured again)."""
    friction, seed, kn, settle, rows = task
    kept = rows / f"lammps-{friction:g}-{seed}-{kn:g}-{settle:g}.json"
    if kept.exists():
        row: dict[str, Any] = json.loads(kept.read_text())
        return row
    row = lammps_pour(friction, seed, kn, settle)
    kept.write_text(json.dumps(row) + "\n")
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path, help="the finished fig9-reference sweep")
    parser.add_argument("--friction", type=float, nargs="+", default=[0.1, 0.4, 0.9])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2], help="LAMMPS' seeds")
    parser.add_argument(
        "--reference-seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5], help="numba's"
    )
    parser.add_argument("--kn", type=float, nargs="+", default=[2e4])
    parser.add_argument("--settle", type=float, default=80.0, help="time units after release")
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--name", default="pour")
    parser.add_argument(
        "--rows", type=Path, default=Path("results/pour-rows"), help="each LAMMPS pour's row"
    )
    args = parser.parse_args()
    args.rows.mkdir(parents=True, exist_ok=True)
    tasks = [
        (f, s, kn, args.settle, args.rows)
        for s in args.seeds
        for kn in args.kn
        for f in args.friction
    ]
    runs = sandpic_pours(args.results, args.friction, args.reference_seeds)
    with ProcessPoolExecutor(args.jobs) as pool:
        for row in pool.map(_task, tasks):
            print(json.dumps({k: v for k, v in row.items() if k not in "xhr"}), flush=True)
            runs.append(row)
    command = shlex.join(["python", *sys.argv])
    draw(runs, args.seeds[0], RESULTS / f"{args.name}.png")
    kept = [{k: v for k, v in r.items() if k not in ("x", "h", "r")} for r in runs]
    doc = {"command": f"PYTHONPATH=. {command}", "runs": kept}
    (RESULTS / f"{args.name}.json").write_text(json.dumps(doc, indent=1) + "\n")
    (RESULTS / f"{args.name}.md").write_text(table(doc))
    print(table(doc))


if __name__ == "__main__":
    main()
