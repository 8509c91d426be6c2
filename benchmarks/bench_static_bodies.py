"""Microbenchmark for the next step of the three_layer model: what a step costs when most
of a pile's grains are pymunk STATIC bodies (one circle each) instead of dynamic ones.

60,000 touching unit grains on a floor settle for 30 steps; then either all stay dynamic or
55,000 become STATIC (frozen where they are), and 60 steps are timed. pymunk issue #168
(crashes past ~40,000 static shapes) did not show with pymunk 7.4: 55,000 static bodies ran.
Writes ``benchmarks/results/static_bodies.json``::

    PYTHONPATH=. python benchmarks/bench_static_bodies.py
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import pymunk

GRAINS, STATIC, STEPS = 60_000, 55_000, 60


def seconds_per_step(static: int) -> float:
    space = pymunk.Space(threaded=False)
    space.gravity = (0, 100)
    space.iterations = 10
    space.use_spatial_hash(2.0, 200_000)
    space.add(pymunk.Segment(space.static_body, (-10, 520), (1010, 520), 10))
    bodies = []
    for i in range(GRAINS):
        body = pymunk.Body(1, math.inf)
        body.position = (i % 1000 + 0.5, 509.5 - (i // 1000) * 1.0)
        shape = pymunk.Circle(body, 0.5)
        shape.friction = 0.6
        space.add(body, shape)
        bodies.append(body)
    for _ in range(30):
        space.step(1 / 60)
    for body in bodies[:static]:
        body.velocity = (0, 0)
        body.body_type = pymunk.Body.STATIC
    space.step(1 / 60)
    start = time.perf_counter()
    for _ in range(STEPS):
        space.step(1 / 60)
    return (time.perf_counter() - start) / STEPS


def main() -> None:
    dynamic, frozen = seconds_per_step(0), seconds_per_step(STATIC)
    result = {
        "grains": GRAINS,
        "static": STATIC,
        "all_dynamic_s_per_step": dynamic,
        "mostly_static_s_per_step": frozen,
        "ratio": dynamic / frozen,
        "pymunk": pymunk.version,
        "command": "PYTHONPATH=. python benchmarks/bench_static_bodies.py",
    }
    out = Path(__file__).parent / "results" / "static_bodies.json"
    out.write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
