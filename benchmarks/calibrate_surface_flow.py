"""Fit the constants of the ``surface_flow`` model to the reference, pymunk ``full``.

Two sources, both pymunk ``full`` at its defaults:

- The speed-against-error study's reference runs (``sweeps/speed-vs-error-reference.toml``,
  the same run ids as ``sweeps/speed-vs-error.toml``'s ``full`` variant): the fit uses the
  kinds :data:`FIT_KINDS` at the seeds :data:`FIT_SEEDS` only. A model run at one fit seed
  is compared (:func:`sandpic.metrics.errors`) with the reference run at the other, and
  each error is read as a ratio of the reference's own spread (its two fit seeds against
  each other), as ``bench_speed_error.py`` reads them.
- Fig. 9's flank angles at friction 0.1 / 0.4 / 0.9 (``bench_physics.py``'s measure: the
  mean over three seeds of pymunk ``full`` in ``benchmarks/results/engines-fig9-seeds.json``);
  the model's angle is the mean over :data:`FIG9_SEEDS` of its runs of the same scene.

The loss of a set of constants is ``max(worst ratio, 2 * worst angle miss / 3 degrees)``
plus a tenth of the mean ratio: the goal is every ratio at most 2 and every angle within
3 degrees. A seeded random search over :data:`BOUNDS` (with the model's current
:data:`~sandpic.physics.surface_flow.CONSTANTS` among its points), then an evolution
strategy from its best (:func:`search`), chooses the constants. Nothing of the
held-out seed (3) or kind (the halftone) is used here. Writes
``benchmarks/results/surface_flow_fit.json``; ``--validate`` then scores its constants on
every kind and seed (the held-out seed 3 against the reference's other seeds) and adds
that to the file::

    PYTHONPATH=. python benchmarks/calibrate_surface_flow.py <reference results folder>
    PYTHONPATH=. python benchmarks/calibrate_surface_flow.py <same folder> --validate
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import json
import multiprocessing
import shlex
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from sandpic.metrics import MEASURES, errors
from sandpic.physics import surface_flow
from sandpic.pipeline import Prepared, prepare
from sandpic.render import render
from sandpic.scene import Scene, parse_scene
from sandpic.sweep.plan import plan_sweep
from sandpic.sweep.spec import load_sweep
from sandpic.sweep.store import Store

sys.path.insert(0, str(Path(__file__).parent))
from bench_physics import scene_for, slope_angles

ROOT = Path(__file__).parent.parent
RESULTS = Path(__file__).parent / "results"
SWEEP = ROOT / "sweeps" / "speed-vs-error-reference.toml"
FIG9 = RESULTS / "engines-fig9-seeds.json"

#: Kinds (index on the sweep's ``kind`` axis) and seeds the fit reads.
FIT_KINDS = (0, 2)  # tessellated mountains, the regular pattern
FIT_SEEDS = (1, 2)
#: Seeds of the model's runs of the Fig. 9 scene.
FIG9_SEEDS = (1, 2, 3, 4, 5, 6)
#: Search range of each constant (``capture`` is searched per species).
BOUNDS = {
    "saturation": (0.05, 1.5),
    "friction_scale": (0.0, 1.0),
    "size_deg": (-6.0, 10.0),
    "rough_deg": (-6.0, 6.0),
    "capture_large": (0.05, 5.0),
    "capture_small": (0.05, 5.0),
    "settle_large": (0.0, 1.0),
    "settle_small": (0.0, 1.0),
    "tolerance_large": (0.0, 3.0),
    "tolerance_small": (0.0, 3.0),
}


def constants_of(point: dict[str, float]) -> surface_flow.Constants:
    """The model's constants at a point of the search."""
    return surface_flow.Constants(
        saturation=point["saturation"],
        friction_scale=point["friction_scale"],
        size_deg=point["size_deg"],
        rough_deg=point["rough_deg"],
        capture=(point["capture_large"], point["capture_small"]),
        settle=(point["settle_large"], point["settle_small"]),
        tolerance=(point["tolerance_large"], point["tolerance_small"]),
    )


def point_of(c: surface_flow.Constants) -> dict[str, float]:
    """The search point of a set of constants."""
    return {
        "saturation": c.saturation,
        "friction_scale": c.friction_scale,
        "size_deg": c.size_deg,
        "rough_deg": c.rough_deg,
        "capture_large": c.capture[0],
        "capture_small": c.capture[1],
        "settle_large": c.settle[0],
        "settle_small": c.settle[1],
        "tolerance_large": c.tolerance[0],
        "tolerance_small": c.tolerance[1],
    }


class Study:
    """The study's scenes prepared once, and the reference runs."""

    def __init__(self, results: Path) -> None:
        store = Store(results)
        plan = plan_sweep(load_sweep(SWEEP))
        names = [a.name for a in plan.sweep.axes]
        seed_at, kind_at = names.index("seed"), names.index("kind")
        self.kinds = len(plan.sweep.axes[kind_at].values)
        self.scenes: dict[tuple[int, int], Scene] = {}
        self.reference: dict[tuple[int, int], xr.Dataset] = {}
        for run in plan.runs:
            seed = int(plan.sweep.axes[seed_at].values[run.index[seed_at]][0])
            at = (run.index[kind_at], seed)
            self.scenes[at] = dataclasses.replace(
                run.scene,
                physics=dataclasses.replace(run.scene.physics, model="surface_flow"),
            )
            if store.read_run(run.id) is None:
                continue  # a missing reference run fails the measures that need it
            with xr.open_dataset(store.run_path(run.id), engine="h5netcdf") as ds:
                self.reference[at] = ds.load()
        self._prepared: dict[tuple[int, int], Prepared] = {}

    def run(self, at: tuple[int, int], c: surface_flow.Constants) -> xr.Dataset:
        """The model's run of scene ``at`` (kind, seed) with constants ``c``, as the
        variables :func:`sandpic.metrics.errors` reads."""
        scene = self.scenes[at]
        if at not in self._prepared:
            self._prepared[at] = prepare(scene)
        p = self._prepared[at]
        rng = copy.deepcopy(p.rng)
        deposit = surface_flow.simulate(scene, p.grains, p.cells, p.schedule, rng=rng, constants=c)
        picture = render(scene, p.grains, deposit, rng=rng)
        return xr.Dataset(
            {
                "image": (("y", "x", "rgb"), picture),
                "grain_x": ("grain", deposit.x),
                "grain_y": ("grain", deposit.y),
                "grain_class": ("grain", p.grains.cls),
                "grain_colour": ("grain", p.grains.colour),
                "surface": ("column", deposit.surface),
            }
        )

    def ratios(
        self,
        c: surface_flow.Constants,
        kinds: tuple[int, ...],
        seeds: tuple[int, ...],
        against: tuple[int, ...],
    ) -> dict[int, dict[str, float]]:
        """Per kind and measure: the mean error of the model's runs at ``seeds`` against
        the reference runs at the other seeds of ``against``, over the mean error between
        the reference runs of ``against``."""
        out = {}
        for kind in kinds:
            refs = {s: self.reference[(kind, s)] for s in against}
            spread = _mean([errors(refs[a], refs[b]) for a in against for b in against if a != b])
            error = _mean(
                [errors(self.run((kind, s), c), refs[r]) for s in seeds for r in against if r != s]
            )
            out[kind] = {m: error[m] / spread[m] for m in MEASURES}
        return out


def _mean(pairs: list[dict[str, float]]) -> dict[str, float]:
    return {m: float(np.mean([p[m] for p in pairs])) for m in MEASURES}


def fig9_targets(path: Path = FIG9) -> dict[float, float]:
    """pymunk ``full``'s flank angle (degrees) by friction: the mean over the seeds of
    ``path`` (a ``bench_physics.py`` result)."""
    rows = json.loads(path.read_text())["friction_fig9"]
    found: dict[float, list[float]] = {}
    for r in rows:
        if r["model"] == "full" and r.get("engine", "pymunk") == "pymunk":
            found.setdefault(r["friction"], []).append(r["slope_deg"])
    return {mu: float(np.mean(v)) for mu, v in sorted(found.items())}


_FIG9_PREPARED: dict[tuple[float, int], tuple[Scene, Prepared]] = {}


def fig9_angles(c: surface_flow.Constants, frictions: list[float]) -> dict[float, float]:
    """The model's flank angle of the Fig. 9 scene by friction (mean over seeds)."""
    out = {}
    for mu in frictions:
        angles = []
        for seed in FIG9_SEEDS:
            if (mu, seed) not in _FIG9_PREPARED:
                scene = parse_scene(scene_for(10_000, "surface_flow", friction=mu, seed=seed))
                _FIG9_PREPARED[(mu, seed)] = (scene, prepare(scene))
            scene, p = _FIG9_PREPARED[(mu, seed)]
            d = surface_flow.simulate(
                scene, p.grains, p.cells, p.schedule, rng=copy.deepcopy(p.rng), constants=c
            )
            angles.append(slope_angles(d.surface.tolist()))
        out[mu] = float(np.mean(angles))
    return out


def loss(study: Study, targets: dict[float, float], c: surface_flow.Constants) -> dict[str, Any]:
    """The fit's loss of ``c`` (module docstring) and its parts."""
    ratios = study.ratios(c, FIT_KINDS, FIT_SEEDS, FIT_SEEDS)
    values = [r for kind in ratios.values() for r in kind.values()]
    angles = fig9_angles(c, sorted(targets))
    miss = max(abs(angles[mu] - targets[mu]) for mu in targets)
    worst = max(values)
    return {
        "loss": max(worst, 2.0 * miss / 3.0) + 0.1 * float(np.mean(values)),
        "worst_ratio": worst,
        "mean_ratio": float(np.mean(values)),
        "fig9_miss_deg": miss,
        "fig9_deg": angles,
        "ratios": ratios,
    }


_WORKER: dict[str, Any] = {}


def _start_worker(results: Path, targets: dict[float, float]) -> None:
    _WORKER["study"], _WORKER["targets"] = Study(results), targets


def _loss_at(point: dict[str, float]) -> float:
    return float(loss(_WORKER["study"], _WORKER["targets"], constants_of(point))["loss"])


def search(
    results: Path,
    targets: dict[float, float],
    samples: int,
    rounds: int,
    offspring: int,
    jobs: int,
    starts: list[dict[str, float]],
) -> tuple[dict[str, float], list[tuple[dict[str, float], float]]]:
    """Random search over :data:`BOUNDS` (``samples`` points, the model's current
    constants and those changed by each of ``starts``), then an evolution strategy from
    the best: each round ``offspring`` points, every constant moved at once by a normal
    step of ``sigma`` times its range (clipped to it); the best of them replaces the
    parent if it is better, and ``sigma`` grows by 1.2 on a success and shrinks by 0.85
    on a failure. Points are drawn from one seeded generator and evaluated on ``jobs``
    processes: the result depends on the inputs only."""
    rng = np.random.default_rng(2025)
    points = [point_of(surface_flow.CONSTANTS)]
    points += [{**points[0], **start} for start in starts]
    points += [
        {k: float(rng.uniform(lo, hi)) for k, (lo, hi) in BOUNDS.items()} for _ in range(samples)
    ]
    with multiprocessing.get_context("spawn").Pool(
        jobs, initializer=_start_worker, initargs=(results, targets)
    ) as pool:
        losses = pool.map(_loss_at, points, chunksize=4)
        history = list(zip(points, losses, strict=True))
        best_point, best = min(history, key=lambda h: h[1])
        sigma = 0.1
        for done in range(1, rounds + 1):
            tries = []
            for _ in range(offspring):
                point = {}
                for key, (lo, hi) in BOUNDS.items():
                    moved = best_point[key] + sigma * (hi - lo) * rng.standard_normal()
                    point[key] = float(np.clip(moved, lo, hi))
                tries.append(point)
            found = list(zip(tries, pool.map(_loss_at, tries), strict=True))
            history += found
            point, value = min(found, key=lambda h: h[1])
            if value < best:
                best_point, best, sigma = point, value, min(sigma * 1.2, 0.5)
            else:
                sigma = max(sigma * 0.85, 0.002)
            print(f"round {done}: loss {best:.3f}, sigma {sigma:.3f}", flush=True)
    return best_point, history


def validate(study: Study, c: surface_flow.Constants) -> dict[str, Any]:
    """Ratios of ``c`` on every kind: the fit seeds, the held-out seed (3) against all
    reference seeds, and every seed."""
    seeds = (1, 2, 3)
    kinds = tuple(range(study.kinds))
    return {
        "held_out_seed_3": study.ratios(c, kinds, (3,), seeds),
        "all_seeds": study.ratios(c, kinds, seeds, seeds),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("results", type=Path, help="results folder of the reference sweep")
    parser.add_argument("--samples", type=int, default=800)
    parser.add_argument("--rounds", type=int, default=200, help="rounds of the evolution")
    parser.add_argument("--offspring", type=int, default=8, help="points tried a round")
    parser.add_argument("--jobs", type=int, default=2, help="processes evaluating points")
    parser.add_argument(
        "--start",
        type=json.loads,
        action="append",
        default=[],
        help="a point to start from: constants changed from the current, as JSON "
        '({"tolerance_small": 2.0}); may be given more than once',
    )
    parser.add_argument("--out", type=Path, default=RESULTS / "surface_flow_fit.json")
    parser.add_argument(
        "--fig9", type=Path, default=FIG9, help="bench_physics.py result with pymunk full's Fig. 9"
    )
    parser.add_argument(
        "--validate",
        action="store_true",
        help="no search: score the constants of --out on every kind and seed, into --out",
    )
    args = parser.parse_args()
    study = Study(args.results)
    command = "PYTHONPATH=. " + shlex.join(["python", *sys.orig_argv[1:]])
    if args.validate:
        report = json.loads(args.out.read_text())
        c = constants_of(report["constants"])
        report["validation"] = {"command": command, **validate(study, c)}
        args.out.write_text(json.dumps(report, indent=1) + "\n")
        print(json.dumps(report["validation"], indent=1))
        return
    targets = fig9_targets(args.fig9)
    start = time.perf_counter()
    best_point, history = search(
        args.results, targets, args.samples, args.rounds, args.offspring, args.jobs, args.start
    )
    best_point = {k: round(v, 4) for k, v in best_point.items()}
    c = constants_of(best_point)
    best = loss(study, targets, c)
    report = {
        "command": command,
        "fit_kinds": FIT_KINDS,
        "fit_seeds": FIT_SEEDS,
        "fig9_source": str(args.fig9.resolve().relative_to(ROOT.resolve())),
        "fig9_targets_pymunk_full": targets,
        "bounds": BOUNDS,
        "evaluations": len(history),
        "search_s": time.perf_counter() - start,
        "constants": best_point,
        "fit": best,
    }
    args.out.write_text(json.dumps(report, indent=1) + "\n")
    print(json.dumps({k: report[k] for k in ("constants", "fit")}, indent=1))


if __name__ == "__main__":
    main()
