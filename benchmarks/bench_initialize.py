"""Speed of the initialization stage at the paper's size (1000 x 350 = 350,000 grains).

Times halftoning (without and with reading a 1000 x 350 PNG), tessellation + fill
("rows", the default scene ranges) and the whole ``initialize()`` of one
1000 x 350 region, best of N and median (``time.perf_counter``), beside the
paper's Table 1 initialization times and our goal (< 0.1 s each). Writes
``benchmarks/results/initialize.json`` (numbers, machine, command line) and
prints a table.

Run from the repository root::

    PYTHONPATH=. python benchmarks/bench_initialize.py
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shlex
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import PIL
from PIL import Image

from sandpic.initialize import fill_cells, halftone, initialize, load_gray, tessellate
from sandpic.scene import Initialization, Region, Scene, Segmentation, Window

WIDTH, HEIGHT = 1000, 350
GOAL_S = 0.1
# Table 1 of the paper (2.6 GHz Core CPU): "Initial" column for 3.5e5 grains.
PAPER_HALFTONE_S = 0.17  # Fig. 15 (Fig. 16: 0.145 s)
PAPER_TESSELLATION_S = 2.373  # Fig. 14 (Figs. 17, 18: 3.223 s, 2.935 s)


def _time(run: Callable[[], object], repeat: int) -> tuple[float, float]:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return min(times), statistics.median(times)


def _picture(path: Path) -> None:
    """A deterministic photograph-like RGB picture: smooth shapes plus grain."""
    y, x = np.mgrid[0:HEIGHT, 0:WIDTH]
    base = 127.5 + 100 * np.sin(x / 90.0) * np.cos(y / 50.0)
    noise = np.random.default_rng(0).normal(0, 20, (HEIGHT, WIDTH, 3))
    rgb = np.clip(base[..., None] * np.array([1.0, 0.9, 0.7]) + noise, 0, 255).astype(np.uint8)
    Image.fromarray(rgb).save(path)


def _scene(init: Initialization) -> Scene:
    region = Region(0, WIDTH, 0, HEIGHT, init, Segmentation())
    return Scene(window=Window(WIDTH, 700, HEIGHT), regions=(region,))


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def _command() -> str:
    """The command line that ran this, with PYTHONPATH when it was set."""
    command = shlex.join(sys.orig_argv)
    pythonpath = os.environ.get("PYTHONPATH")
    return f"PYTHONPATH={shlex.quote(pythonpath)} {command}" if pythonpath else command


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="runs per measurement")
    parser.add_argument(
        "--output",
        type=Path,
        default=Path(__file__).parent / "results" / "initialize.json",
        help="where to write the JSON results",
    )
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        png = Path(tmp) / "picture.png"
        _picture(png)
        gray = load_gray(png, size=(WIDTH, HEIGHT))
        init = Initialization()  # default scene: rows, widths 30-90, heights 8-30

        def tessellate_and_fill() -> object:
            rng = np.random.default_rng(0)
            labels = tessellate.rows(
                HEIGHT, WIDTH, cell_width=init.cell_width, cell_height=init.cell_height, rng=rng
            )
            return fill_cells(labels, dominant=init.dominant, rng=rng)

        cases: list[tuple[str, Callable[[], object], float]] = [
            ("halftone (loaded grey)", lambda: halftone(gray), PAPER_HALFTONE_S),
            (
                "halftone incl. PNG load",
                lambda: halftone(load_gray(png, size=(WIDTH, HEIGHT))),
                PAPER_HALFTONE_S,
            ),
            ("tessellation + fill (rows)", tessellate_and_fill, PAPER_TESSELLATION_S),
            (
                "initialize(), tessellation",
                lambda: initialize(_scene(init), rng=np.random.default_rng(0)),
                PAPER_TESSELLATION_S,
            ),
            (
                "initialize(), halftone",
                lambda: initialize(
                    _scene(Initialization(method="halftone", image=png)),
                    rng=np.random.default_rng(0),
                ),
                PAPER_HALFTONE_S,
            ),
        ]
        timings = []  # (name, best, median, paper)
        for name, run, paper in cases:
            run()  # warm-up: imports, caches
            timings.append((name, *_time(run, args.repeat), paper))
    results = [
        {"name": n, "best_s": b, "median_s": m, "paper_s": p, "goal_s": GOAL_S}
        for n, b, m, p in timings
    ]

    report = {
        "benchmark": "initialize",
        "grains": WIDTH * HEIGHT,
        "size": [WIDTH, HEIGHT],
        "repeat": args.repeat,
        "results": results,
        "paper": "Table 1, Initial column: 0.17 s halftoning, 2.4-3.2 s tessellation + fill",
        "machine": {
            "platform": platform.platform(),
            "cpu": _cpu(),
            "cpu_count": os.cpu_count(),
            "python": platform.python_version(),
            "numpy": np.__version__,
            "pillow": PIL.__version__,
        },
        "command": _command(),
        "cwd": os.getcwd(),
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
    }
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(report, indent=2) + "\n")

    print(
        f"initialization, {WIDTH} x {HEIGHT} = {WIDTH * HEIGHT:,} grains, "
        f"best/median of {args.repeat}"
    )
    print(f"{'stage':<28} {'best s':>8} {'median s':>9} {'paper s':>8} {'goal s':>7}  ok")
    for name, best, median, paper in timings:
        ok = "yes" if best < GOAL_S else "NO"
        print(f"{name:<28} {best:8.4f} {median:9.4f} {paper:8.3f} {GOAL_S:7.2f}  {ok}")
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
