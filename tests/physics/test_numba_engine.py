"""The numba engine gives the same bytes whatever its number of threads."""

from __future__ import annotations

import subprocess
import sys

RUN = """
import hashlib, numba, numpy as np
import sandpic.physics.engines.numba as engine
from sandpic.physics.stability import small_scene
from sandpic.physics.units import stepping
from sandpic.scene import parse_scene
engine.PARALLEL = 0  # the parallel solver from the first contact on
numba.set_num_threads({threads})
raw = small_scene(model="full", engine="numba")
raw["window"] = {{"width": 160, "height": 60, "init_height": 12}}
scene = parse_scene(raw)
n = 3000
rng = np.random.default_rng(0)
radius = rng.choice([0.25, 0.5], n)
e = engine.NumbaEngine(scene, stepping(scene), radius, np.pi * radius**2)
e.add(np.arange(n), rng.uniform(1, 159, n), rng.uniform(20, 59, n), np.zeros(n), np.zeros(n))
e.step(60)
print(numba.get_num_threads(), hashlib.sha256(b"".join(a.tobytes() for a in e.state())).hexdigest())
"""


def run(threads: int) -> list[str]:
    code = RUN.format(threads=threads)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return out.stdout.split()


def test_one_and_two_threads_give_the_same_state_bit_for_bit() -> None:
    """3,000 grains dropped at random into a 160 x 60 window and stepped 60 times, their
    contacts solved on 1 and on 2 threads (the parallel solver from the first contact:
    strips of 6 columns, in two parities)."""
    one, two = run(1), run(2)
    assert one[0] == "1" and two[0] == "2"
    assert one[1] == two[1]
