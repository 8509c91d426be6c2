"""A gentle heap of non-rotating discs in each of sandpic's engines and in LAMMPS: the
contact law's flank angle and packing against a soft-contact code.

The heap (``benchmarks/lammps/heap.in`` for LAMMPS, :func:`engine_heap` for ours): 2,500
discs, 75 % of diameter 1 px and 25 % of 0.5 px (by number, classes drawn by the seed's
``rng``), fall at the terminal speed from a source 4 px wide and 10 px high, ``--source`` (55)
px above the floor of a 300 px window 25 px higher than that, about 5 grains per time unit
``sqrt(d / g)``, and pile on the floor;
Coulomb friction ``friction`` between grains and with the floor, restitution 0.1, no
rotation, masses by area. Then they settle for 50 time units. In LAMMPS the contacts are
soft (Hooke with history, normal stiffness ``kn`` in ``m g / d``); in sandpic's engines
they are rigid (sequential impulses, ``physics.iterations`` and ``physics.substeps`` at
the scene's defaults unless ``--set`` says otherwise), and the release is straight into
the engine: no cells, no Eq. 2.

Measured on the final pile: the flank angle, a straight line fitted to each flank of the
surface (the top of the highest disc in each 1 px column) between 20 % and 80 % of the
heap's height, the mean of the two; and the packing fraction, the discs' area over the
area of the band from 10 % to 50 % of the height where the heap is at least that high.
Writes ``benchmarks/results/<name>.json`` and ``.md`` (mean and range over seeds)::

    PYTHONPATH=. python benchmarks/bench_heap.py [--friction 0.1 0.4 0.9] [--seeds 1 2 3]
        [--kn 2e4 2e5] [--engines numba pymunk lammps] [--set physics.substeps=2] [--name heap]

LAMMPS (Debian's ``lammps``, the ``lmp`` command) is needed for ``lammps`` alone; it is a
benchmark of ours, not a dependency.
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sandpic.physics.engines import make_engine
from sandpic.physics.units import stepping
from sandpic.scene import parse_scene
from sandpic.scene_file import apply_overrides

RESULTS = Path(__file__).parent / "results"
LAMMPS_INPUT = Path(__file__).parent / "lammps" / "heap.in"
GRAINS = 2500
WIDTH = 300
#: The source: x within 2 px of the middle, ``source`` to 10 px higher above the floor (55 by
#: default; the window 25 px higher than that); the grains' rate,
#: per time unit sqrt(d / g), as LAMMPS' fix pour makes it (heap.in: fraction 0.18).
SOURCE_X, SOURCE = (148.0, 152.0), 55.0
RATE = 0.18 * 4 * math.sqrt(20.0) / (math.pi * (0.75 * 0.25 + 0.25 * 0.0625))
SETTLE = 50.0  # time units


def heap_scene(friction: float, sets: list[str], source: float = SOURCE) -> Any:
    raw: dict[str, Any] = {
        "window": {"width": WIDTH, "height": int(source) + 25, "init_height": 10},
        "grains": {"density": [1.0, 1.0, 1.0, 1.0]},
        "physics": {"model": "full", "friction": friction, "restitution": 0.1},
    }
    return parse_scene(apply_overrides(raw, sets, label="heap"))


def engine_heap(
    engine: str, friction: float, seed: int, sets: list[str], source: float = SOURCE
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The heap in one of sandpic's engines: the final ``(x, height above the floor,
    radius)`` of every disc."""
    rng = np.random.default_rng(seed)
    scene = heap_scene(friction, [*sets, f"physics.engine={engine}"], source)
    height = float(scene.window.height)
    steps = stepping(scene)
    radius = np.where(rng.random(GRAINS) < 0.75, 0.5, 0.25)
    world = make_engine(scene, steps, radius, np.pi * radius**2)
    tau = 1.0 / math.sqrt(steps.gravity)  # steps a time unit sqrt(d / g): g = G px a step^2
    per_step = RATE / tau
    added, t = 0, 0
    x0 = rng.uniform(*SOURCE_X, GRAINS)
    y0 = np.full(GRAINS, height - source - 10.0)  # the source's top, in window y
    while added < GRAINS:
        due = min(GRAINS, math.floor((t + 1) * per_step))
        if due > added:
            new = np.arange(added, due)
            world.add(new, x0[new], y0[new], np.zeros(new.size), np.full(new.size, steps.terminal))
            added = due
        world.step()
        t += 1
    world.step(round(SETTLE * tau))
    g, x, y, _, _ = world.state()
    return x, height - y, radius[g]


def lammps_heap(
    friction: float, seed: int, kn: float, work: Path, source: float = SOURCE
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The heap in LAMMPS (``heap.in``): the final ``(x, height, radius)`` of every disc."""
    out = work / f"heap-{friction}-{seed}-{kn}.dump"
    subprocess.run(
        ["lmp", "-in", str(LAMMPS_INPUT), "-var", "friction", str(friction), "-var", "seed",
         str(seed), "-var", "kn", str(kn), "-var", "out", str(out), "-var", "source",
         str(source), "-log", "none",
         "-screen", "none"],
        check=True, cwd=work,
    )  # fmt: skip
    rows = np.loadtxt(out, skiprows=9)
    return rows[:, 2], rows[:, 3], rows[:, 4] / 2.0


def measure(
    x: NDArray[np.float64], h: NDArray[np.float64], r: NDArray[np.float64]
) -> dict[str, float]:
    """The flank angle (degrees) and packing fraction of a heap (module docstring)."""
    column = np.clip(np.floor(x).astype(int), 0, WIDTH - 1)
    surface = np.zeros(WIDTH)
    np.maximum.at(surface, column, h + r)
    top = float(surface.max())
    peak = int(np.argmax(surface))
    cols = np.arange(WIDTH) + 0.5
    band = (surface >= 0.2 * top) & (surface <= 0.8 * top)
    angles = []
    for side in (cols < peak, cols > peak):
        pick = band & side
        if pick.sum() >= 3:
            slope = np.polyfit(cols[pick], surface[pick], 1)[0]
            angles.append(math.degrees(math.atan(abs(slope))))
    lo, hi = 0.1 * top, 0.5 * top
    inside = surface >= hi  # columns where the heap reaches the band's top
    in_band = inside[column] & (h >= lo) & (h < hi)
    packing = float((np.pi * r[in_band] ** 2).sum() / (inside.sum() * (hi - lo)))
    return {
        "flank_deg": float(np.mean(angles)) if angles else float("nan"),
        "height_px": top,
        "packing": packing,
    }


def one(
    task: tuple[str, float | None, float, int, list[str], float],
) -> tuple[dict[str, Any], Any]:
    """One heap: its row of measures, and the heap."""
    way, kn, friction, seed, sets, source = task
    start = time.perf_counter()
    if way == "lammps":
        assert kn is not None
        with tempfile.TemporaryDirectory() as tmp:
            heap = lammps_heap(friction, seed, kn, Path(tmp), source)
    else:
        heap = engine_heap(way, friction, seed, sets, source)
    row = {"way": way, "kn": kn, "friction": friction, "seed": seed, **measure(*heap),
           "seconds": time.perf_counter() - start}  # fmt: skip
    return row, heap


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--friction", type=float, nargs="+", default=[0.1, 0.4, 0.9])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    parser.add_argument("--kn", type=float, nargs="+", default=[2e4, 2e5])
    parser.add_argument("--engines", nargs="+", default=["numba", "pymunk", "lammps"])
    parser.add_argument("--set", action="append", default=[], help="a scene key=value")
    parser.add_argument("--name", default="heap")
    parser.add_argument("--jobs", type=int, default=1, help="heaps poured at once")
    parser.add_argument(
        "--source", type=float, default=SOURCE, help="the source's height above the floor, px"
    )
    args = parser.parse_args()
    if "lammps" in args.engines and shutil.which("lmp") is None:
        sys.exit("bench_heap.py: lammps needs LAMMPS' lmp on PATH (Debian: apt-get install lammps)")
    # LAMMPS first: its heaps take minutes, the engines' seconds
    ways: list[tuple[str, float | None]] = (
        [("lammps", kn) for kn in args.kn] if "lammps" in args.engines else []
    )
    ways += [(e, None) for e in args.engines if e != "lammps"]
    tasks = [
        (way, kn, friction, seed, args.set, args.source)
        for friction in args.friction
        for way, kn in ways
        for seed in args.seeds
    ]
    runs: list[dict[str, Any]] = []
    first: dict[tuple[str, float | None, float], Any] = {}  # the first seed's heaps, drawn
    with ProcessPoolExecutor(args.jobs) as pool:
        for row, heap in pool.map(one, tasks):
            runs.append(row)
            if row["seed"] == args.seeds[0]:
                first[(row["way"], row["kn"], row["friction"])] = heap
            print(json.dumps(row), flush=True)
    doc = {
        "command": "PYTHONPATH=. python benchmarks/bench_heap.py "
        + " ".join(shlex.quote(a) for a in sys.argv[1:]),
        "runs": runs,
    }
    (RESULTS / f"{args.name}.json").write_text(json.dumps(doc, indent=1) + "\n")
    (RESULTS / f"{args.name}.md").write_text(table(doc))
    draw(first, RESULTS / f"{args.name}.png")
    print(table(doc))


def draw(heaps: dict[tuple[str, float | None, float], Any], path: Path) -> None:
    """Each way's heap at each friction (its first seed), the discs to scale."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt
    from matplotlib.collections import EllipseCollection

    ways = sorted({(w, kn) for w, kn, _ in heaps}, key=lambda w: (w[0] != "lammps", str(w)))
    frictions = sorted({f for _, _, f in heaps})
    fig, axes = plt.subplots(
        len(ways), len(frictions), figsize=(4.5 * len(frictions), 1.6 * len(ways)), squeeze=False
    )
    for i, (w, kn) in enumerate(ways):
        for j, f in enumerate(frictions):
            ax = axes[i][j]
            if (w, kn, f) in heaps:
                x, h, r = heaps[(w, kn, f)]
                d = 2 * r
                ax.add_collection(
                    EllipseCollection(d, d, 0.0, units="x", offsets=np.column_stack([x, h]),
                                      offset_transform=ax.transData, facecolors="0.3",
                                      edgecolors="none")
                )  # fmt: skip
            ax.set_xlim(60, 240)
            ax.set_ylim(0, max(60.0, float(h.max()) + 5.0) if (w, kn, f) in heaps else 60.0)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            name = f"LAMMPS kn {kn:g}" if w == "lammps" else f"{w} engine"
            ax.set_title(f"{name}, friction {f:g}", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def table(doc: dict[str, Any]) -> str:
    """Mean and range over seeds of each way at each friction."""
    runs = doc["runs"]
    ways = sorted({(r["way"], r["kn"] or 0.0) for r in runs}, key=lambda w: (w[0] != "lammps", w))
    frictions = sorted({r["friction"] for r in runs})
    names = [f"LAMMPS kn {kn:g}" if w == "lammps" else f"{w} engine" for w, kn in ways]
    lines = [
        "# A gentle heap: flank angle (deg) and packing fraction, mean (range) over seeds",
        "",
        f"`{doc['command']}`",
        "",
        "| friction | " + " | ".join(names) + " |",
        "| --- |" + " --- |" * len(ways),
    ]
    for f in frictions:
        cells = []
        for w, kn in ways:
            mine = [
                r for r in runs if r["way"] == w and (r["kn"] or 0.0) == kn and r["friction"] == f
            ]
            if not mine:
                cells.append("")
                continue
            a = [r["flank_deg"] for r in mine]
            p = [r["packing"] for r in mine]
            cells.append(
                f"{np.mean(a):.1f} ({min(a):.1f}-{max(a):.1f}); packing {np.mean(p):.3f} "
                f"({len(mine)} seeds)"
            )
        lines.append(f"| {f:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
