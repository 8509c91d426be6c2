"""Cost of the body models against the number of grains (the paper's Fig. 12), on each
engine side by side, and the shape of piles against friction (Fig. 9: ``three_layer``
unless ``--friction-models`` says otherwise).

Every size uses the same scene recipe: a region 50 px high whose width grows with the
number of grains (``grains / 50`` px), the default tessellation and ellipse cover, in a
window three times the region's height, so the cost per grain should stay flat. Each run
is a fresh process (peak memory is the child's maximum resident set). Records wall time,
steps, body-steps, microseconds per body-step and peak memory per model, engine, engine
threads and size into ``benchmarks/results/physics.json`` and plots time against grains into
``physics.png``. At each size the engines and thread counts run one after the other.

Run from the repository root (sizes, models, engines and threads are options;
``three_layer+sleep`` names ``three_layer`` with sleeping grains, ``bcre+bodies`` ``bcre``
with its grains bodies in the air)::

    PYTHONPATH=. python benchmarks/bench_physics.py --sizes 5000 10000 25000 45000 \
        --full-up-to 45000 --engines pymunk numba --threads 1 2
"""

from __future__ import annotations

import argparse
import itertools
import json
import multiprocessing
import os
import platform
import resource
import shlex
import sys
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from sandpic.physics import simulate
from sandpic.pipeline import prepare
from sandpic.scene import parse_scene

REGION_HEIGHT = 50
RESULTS = Path(__file__).parent / "results"


def scene_for(
    grains: int,
    model: str,
    friction: float = 0.4,
    engine: str = "pymunk",
    seed: int = 1,
    release_per_px: float | None = None,
) -> dict[str, Any]:
    """The benchmark scene with ``grains`` grains; ``release_per_px``, when given, sets the
    release rate in proportion to the width (grains a step per px), as a wider frame's
    outlets would pour, instead of the scene's fixed default. A model named
    ``three_layer+sleep`` is ``three_layer`` with ``physics.sleep = true``, ``bcre+bodies``
    ``bcre`` with ``physics.bodies_in_flight = true``."""
    width = grains // REGION_HEIGHT
    name, _, mode = model.partition("+")
    physics: dict[str, Any] = {"model": name, "friction": friction, "engine": engine}
    if mode == "sleep":
        physics["sleep"] = True
    elif mode == "bodies":
        physics["bodies_in_flight"] = True
    elif mode:
        raise SystemExit(f"bench_physics: model {model!r}: the modes are +sleep and +bodies")
    if release_per_px is not None:
        physics["release_rate"] = max(1, round(release_per_px * width))
    return {
        "seed": seed,
        "window": {"width": width, "height": 3 * REGION_HEIGHT, "init_height": REGION_HEIGHT},
        "physics": physics,
    }


def warm_up(engine: str) -> None:
    """Run a tiny scene on ``engine`` first, so that loading (or compiling) its kernels is
    not timed with the run (the numba engine's first run on a machine compiles them)."""
    tiny = scene_for(500, "full", engine=engine)
    tiny["window"] = {"width": 40, "height": 30, "init_height": 10}
    scene = parse_scene(tiny)
    p = prepare(scene)
    simulate(scene, p.grains, p.cells, p.schedule, rng=p.rng)


def run(raw: dict[str, Any]) -> dict[str, Any]:
    """Simulate one scene; wall time of the deposit model alone (after :func:`warm_up`)."""
    warm_up(raw["physics"].get("engine", "pymunk"))
    scene = parse_scene(raw)
    p = prepare(scene)
    grains = p.grains
    start = time.perf_counter()
    deposit = simulate(scene, grains, p.cells, p.schedule, rng=p.rng)
    wall = time.perf_counter() - start
    return {
        "grains": len(grains),
        "wall_s": wall,
        "steps": deposit.steps,
        "body_steps": deposit.body_steps,
        "peak_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "fixed": int((deposit.layer == 2).sum()),
        "surface": deposit.surface.tolist(),
    }


def _child(raw: dict[str, Any], queue: Any) -> None:
    queue.put(run(raw))


def in_child(raw: dict[str, Any], threads: int = 1) -> dict[str, Any]:
    """:func:`run` in a fresh process, so peak memory is this run's alone; the numba
    engine in it uses ``threads`` threads."""
    ctx = multiprocessing.get_context("spawn")
    queue = ctx.Queue()
    process = ctx.Process(target=_child, args=(raw, queue))
    before = os.environ.get("NUMBA_NUM_THREADS")
    os.environ["NUMBA_NUM_THREADS"] = str(threads)
    try:
        process.start()
    finally:
        if before is None:
            del os.environ["NUMBA_NUM_THREADS"]
        else:
            os.environ["NUMBA_NUM_THREADS"] = before
    result: dict[str, Any] = queue.get()
    process.join()
    return result


def slope_angles(surface: list[float]) -> float:
    """Mean angle (degrees) of a pile's flanks: a line fitted to each flank between 20 %
    and 80 % of the pile's height, over every flank of the profile."""
    h = np.asarray(surface)
    lo, hi = h.min() + 0.2 * np.ptp(h), h.min() + 0.8 * np.ptp(h)
    band = (h > lo) & (h < hi)
    slopes = np.abs(np.gradient(h))[band]
    return float(np.degrees(np.arctan(np.median(slopes)))) if slopes.size else 0.0


def _name(row: dict[str, Any]) -> str:
    """A row's model and engine (and the numba engine's threads, beyond one)."""
    engine = row.get("engine", "pymunk")
    threads = row.get("threads", 1)
    return f"{row['model']} {engine}" + (f" x{threads}" if threads > 1 else "")


def _command() -> str:
    command = shlex.join(sys.orig_argv)
    pythonpath = os.environ.get("PYTHONPATH")
    return f"PYTHONPATH={shlex.quote(pythonpath)} {command}" if pythonpath else command


def plot(rows: list[dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for name in sorted({_name(r) for r in rows}):
        mine = sorted((r for r in rows if _name(r) == name), key=lambda r: r["grains"])
        ax.plot([r["grains"] for r in mine], [r["wall_s"] for r in mine], "o-", label=name)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("grains")
    ax.set_ylabel("wall time of the deposit model, s")
    ax.set_title("sandpic physics cost (cf. the paper's Fig. 12)")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="*", default=[5000, 10000, 25000, 45000])
    parser.add_argument("--models", nargs="+", default=["three_layer", "bcre", "full"])
    parser.add_argument("--engines", nargs="+", default=["pymunk"])
    parser.add_argument("--threads", type=int, nargs="+", default=[1], help="numba threads")
    parser.add_argument("--full-up-to", type=int, default=45000, help="largest size for full")
    parser.add_argument("--friction-grains", type=int, default=10000, help="0 skips Fig. 9")
    parser.add_argument("--friction-models", nargs="+", default=["three_layer"])
    parser.add_argument("--friction-seeds", type=int, nargs="+", default=[1])
    parser.add_argument(
        "--release-per-px",
        type=float,
        help="release rate in proportion to the width (grains a step per px; default: the "
        "scene's fixed rate)",
    )
    parser.add_argument("--output", type=Path, default=RESULTS / "physics.json")
    args = parser.parse_args()

    rows: list[dict[str, Any]] = []
    friction: list[dict[str, Any]] = []
    runs = [
        (engine, threads)
        for engine in args.engines
        for threads in (args.threads if engine == "numba" else [1])
    ]
    for grains in args.sizes:
        for model in args.models:
            if model == "full" and grains > args.full_up_to:
                continue
            for engine, threads in runs:
                raw = scene_for(grains, model, engine=engine, release_per_px=args.release_per_px)
                result = in_child(raw, threads)
                result.pop("surface")
                result["release_rate"] = parse_scene(raw).physics.release_rate
                result["us_per_body_step"] = 1e6 * result["wall_s"] / result["body_steps"]
                rows.append({"model": model, "engine": engine, "threads": threads, **result})
                write(args.output, rows, friction)
                print(
                    f"{model:<12} {engine:<6} {threads} {result['grains']:>8,} grains "
                    f"{result['wall_s']:8.1f} s {result['steps']:>6} steps "
                    f"{result['body_steps']:.3g} body-steps "
                    f"{result['us_per_body_step']:6.2f} us/body-step "
                    f"{result['peak_mib']:7.0f} MiB",
                    flush=True,
                )
    if args.friction_grains:
        for model, seed, engine, mu in itertools.product(
            args.friction_models, args.friction_seeds, args.engines, (0.1, 0.4, 0.9)
        ):
            raw = scene_for(args.friction_grains, model, friction=mu, engine=engine, seed=seed)
            result = in_child(raw)
            angle = slope_angles(result["surface"])
            friction.append(
                {
                    "model": model,
                    "engine": engine,
                    "seed": seed,
                    "friction": mu,
                    "slope_deg": angle,
                    "wall_s": result["wall_s"],
                }
            )
            write(args.output, rows, friction)
            print(
                f"{model} {engine} seed {seed} friction {mu}: flank slope {angle:.1f} degrees",
                flush=True,
            )
    report = write(args.output, rows, friction)
    plot(rows, args.output.with_suffix(".png"))
    for name, value in report["ratios"].items():
        print(f"{name}: {value:.2f}")
    print(f"wrote {args.output} and {args.output.with_suffix('.png')}")


def write(path: Path, rows: list[dict[str, Any]], friction: list[dict[str, Any]]) -> dict[str, Any]:
    """Write the report so far (after every run: a stopped benchmark keeps its numbers)."""

    def at(name: str, grains: int) -> float | None:
        hits = [r["wall_s"] for r in rows if _name(r) == name and r["grains"] == grains]
        return hits[0] if hits else None

    ratios = {}
    for name in sorted({_name(r) for r in rows}):
        small, big = at(name, 25000), at(name, 225000)
        if small and big:
            ratios[f"{name} 225k / 25k"] = big / small
    for name in sorted({_name(r) for r in rows if r["model"] == "three_layer"}):
        engine = name.removeprefix("three_layer ")
        full45, tl45 = at("full pymunk", 45000), at(name, 45000)
        if full45 and tl45:
            ratios[f"full pymunk / three_layer {engine} at 45k"] = full45 / tl45
    # the paper's claim (3LM 2 to 4 times faster than BCRE): bcre's time over each
    # three_layer's, on the same engine and threads, at every size both ran
    for row in rows:
        if row["model"].startswith("three_layer") or row["model"] == "bcre+bodies":
            base = {**row, "model": "bcre"}
            bcre = at(_name(base), row["grains"])
            if bcre:
                ratios[f"{_name(base)} / {_name(row)} at {row['grains']:,}"] = bcre / row["wall_s"]
    report = {
        "benchmark": "physics",
        "scene": f"region {REGION_HEIGHT} px high, width = grains / {REGION_HEIGHT}, window 3x",
        "results": rows,
        "ratios": ratios,
        "friction_fig9": friction,
        "machine": {
            "platform": platform.platform(),
            "cpu_count": os.cpu_count(),
            "python": platform.python_version(),
        },
        "command": _command(),
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(report, indent=2) + "\n")
    return report


if __name__ == "__main__":
    main()
