"""How the colours mix as the frame is flipped again and again (sandpic.flip).

For each seed, one run of ``--flips`` flips of the scene; per flip, the colour segregation
of its picture (:func:`sandpic.metrics.segregation`: 1 every neighbour the same colour, 0
colours at random) and its strata and composition errors against flip 1
(:func:`sandpic.metrics.errors`). Writes ``benchmarks/results/<name>.md`` (a table and the
command) and ``<name>.png`` (segregation against flip, one line per seed), and with
``--pictures`` the pictures of the flips it names side by side (``<name>-pictures.png``)::

    PYTHONPATH=. python benchmarks/flip_mixing.py sweeps/scenes/fig14-mountains.toml \\
        --set physics.model=heightfield --flips 10 --seeds 1 2 3 --name flip_mixing_fig14 \\
        --pictures 1 2 5
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import xarray as xr
from PIL import Image

from sandpic.metrics import errors, segregation
from sandpic.pipeline import Flip, run_scene
from sandpic.scene_file import load_scene

RESULTS = Path(__file__).parent / "results"


def as_run(flip: Flip) -> xr.Dataset:
    """The variables of a run file that the error measures read, for one flip."""
    d, g = flip.deposit, flip.grains
    return xr.Dataset(
        {
            "image": (("y", "x", "rgb"), flip.picture),
            "surface": ("column", d.surface),
            "grain_x": ("grain", d.x),
            "grain_y": ("grain", d.y),
            "grain_class": ("grain", g.cls),
            "grain_colour": ("grain", g.colour),
        }
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scene", type=Path)
    parser.add_argument("--set", dest="overrides", action="append", default=[])
    parser.add_argument("--flips", type=int, default=10)
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--name", default="flip_mixing")
    parser.add_argument("--pictures", type=int, nargs="*", default=[])
    args = parser.parse_args()
    rows: dict[int, list[tuple[float, float, float, float]]] = {}
    pictures: list[np.ndarray] = []
    for seed in args.seeds:
        scene = load_scene(args.scene, [*args.overrides, f"seed={seed}", f"flips={args.flips}"])
        start = time.perf_counter()
        result = run_scene(scene)
        seconds = time.perf_counter() - start
        first = as_run(result.flips[0])
        rows[seed] = []
        for flip in result.flips:
            e = errors(as_run(flip), first)
            rows[seed].append(
                (
                    segregation(flip.picture, scene.rendering.background),
                    e["strata"],
                    e["composition"],
                    flip.deposit.wall_time,
                )
            )
        print(f"seed {seed}: {args.flips} flips in {seconds:.1f} s", flush=True)
        if seed == args.seeds[0]:
            pictures = [result.flips[k - 1].picture for k in args.pictures]
    command = "PYTHONPATH=. python benchmarks/flip_mixing.py " + shlex.join(sys.argv[1:])
    lines = [
        f"# Colour mixing over {args.flips} flips: `{args.scene.name}`",
        "",
        f"Command: `{command}`",
        "",
        "Per flip, mean over seeds " + ", ".join(map(str, args.seeds)) + ": segregation "
        "(1 every neighbour the same colour, 0 at random), strata and composition errors "
        "against flip 1, deposit seconds.",
        "",
        "| flip | segregation | per seed | strata vs flip 1 | composition vs flip 1 | deposit s |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for k in range(args.flips):
        per = [rows[s][k] for s in args.seeds]
        mean = np.mean(per, axis=0)
        each = " / ".join(f"{p[0]:.3f}" for p in per)
        lines.append(
            f"| {k + 1} | {mean[0]:.3f} | {each} | {mean[1]:.3f} | {mean[2]:.3f} | {mean[3]:.2f} |"
        )
    out = RESULTS / f"{args.name}.md"
    out.write_text("\n".join(lines) + "\n")
    fig, ax = plt.subplots(figsize=(6, 3.5), dpi=120)
    for seed in args.seeds:
        ax.plot(
            range(1, args.flips + 1), [r[0] for r in rows[seed]], marker="o", label=f"seed {seed}"
        )
    ax.set_xlabel("flip")
    ax.set_ylabel("colour segregation (kappa)")
    ax.set_title(f"{args.scene.stem}: colours mix with each flip")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(RESULTS / f"{args.name}.png")
    if pictures:
        h, w = pictures[0].shape[:2]
        gap = 20
        sheet = Image.new("RGB", (len(pictures) * (w + gap) - gap, h), "white")
        for i, picture in enumerate(pictures):
            sheet.paste(Image.fromarray(picture), (i * (w + gap), 0))
        sheet = sheet.resize((sheet.width // 2, sheet.height // 2), Image.LANCZOS)
        sheet.save(RESULTS / f"{args.name}-pictures.png")
    print(out.read_text())


if __name__ == "__main__":
    main()
