"""How far the numba engine's solve is from what a disc contact costs on this machine: its
calls from one run, each timed on one thread as the engine solves it, and again with what
holds it back taken away one thing at a time.

The calls are captured as :mod:`benchmarks.solve_scaling` captures them (fig14 under
``three_layer``, ``--width`` px, one thread). For each call, the best of ``--repeats``
rounds, each round every way in turn, on one thread, in nanoseconds per contact and
iteration:

- *as run*: ``_solve_serial`` on the call. A grain's contacts follow one another (they are
  found grain by grain), so most contacts read the velocity the contact before has just
  written: a chain of dependent arithmetic the processor cannot overlap.
- *interleaved*: the same contacts, each strip's in another order (every ``STRIDE``-th
  first, then the next), so that neighbours in the order seldom share a grain; the grains'
  reads as scattered as in the run. What a graph-coloured or batched order could buy on
  one thread. (Another order gives other impulses: this is for its time alone.)
- *own pairs, in order*: every contact given two grains of its own, laid out in the
  contacts' order: no chain, and every read in sequence. The limit of the kernel's own
  arithmetic and streaming.
- *own pairs, scattered*: the same, the grains placed at random over as many slots: no
  chain, every read of a grain a miss of the caches near the core.
- *cached pairs*: contact m given the pair of slots ``m % CACHED``, so that every grain it
  reads is in the first level cache and a pair comes back only ``CACHED`` contacts later:
  the limit of the kernel's arithmetic and its contacts' own stream.

Also measured: the machine's streaming bandwidth (a numpy copy of 512 MiB), the bytes a
contact and iteration reads and writes, and the share of neighbouring contacts that share
a grain in each order. Results go to ``benchmarks/results/<name>.json`` and are printed::

    NUMBA_NUM_THREADS=1 PYTHONPATH=. python benchmarks/solve_limits.py --width 400 \
        [--calls CALLS] [--repeats 9] [--name solve_limits]
"""

from __future__ import annotations

import argparse
import itertools
import json
import pickle
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.solve_scaling import captured_calls, timed

#: Contacts apart that neighbours in the interleaved order were in the run's.
STRIDE = 16
#: Pairs of grains the cached pairs share out (4 KiB of velocities).
CACHED = 64
#: The arguments of ``_solve_serial`` by position: the contacts' arrays, then the grains'.
CONTACT_ARRAYS = range(0, 11)  # owner, other, nx, ny, mass, bias, bounce, jn, jt, jb, jr
GRAIN_ARRAYS = range(11, 16)  # vx, vy, bx, by, w (by slot)
OWNER, OTHER, INV_MASS, RADIUS, GRAIN, STRIP_START = 0, 1, 16, 17, 18, 22
#: Bytes a contact and iteration reads and writes when nothing is cached, without rotation:
#: its own 2 indices and 5 coefficients and 3 accumulated impulses read, the 3 written; for
#: each of its grains the grain and inverse mass looked up, 4 velocities read and written.
CONTACT_BYTES = (2 + 5 + 3) * 8 + 3 * 8 + 2 * (2 * 8 + 4 * 8 + 4 * 8)
#: The ways each call is solved (module docstring).
WAYS = ("as_run", "interleaved", "own_pairs_in_order", "own_pairs_scattered", "cached_pairs")


def interleaved(args: list[Any]) -> list[Any]:
    """The call with each strip's contacts reordered: every ``STRIDE``-th first."""
    starts = args[STRIP_START]
    order = np.concatenate(
        [
            a + np.argsort((np.arange(b - a) % STRIDE), kind="stable")
            for a, b in itertools.pairwise(starts)
        ]
    ).astype(np.int64)
    out = list(args)
    for k in CONTACT_ARRAYS:
        out[k] = args[k][order].copy()
    return out


def own_pairs(args: list[Any], slot: np.ndarray) -> list[Any]:
    """The call with contact m's grains at slots ``slot[2m]`` and ``slot[2m + 1]`` (a
    wall's partner stays a wall), each slot a grain of its own, first taking the state of
    the last contact's grain that it is given."""
    owner, other, grain = args[OWNER], args[OTHER], args[GRAIN]
    slots = int(slot.max()) + 1
    new_owner = slot[0::2].astype(np.int64)
    new_other = np.where(other >= 0, slot[1::2], -1).astype(np.int64)
    old_of = np.zeros(slots, np.int64)  # each new slot's grain slot in the run
    old_of[new_owner] = owner
    old_of[slot[1::2]] = np.where(other >= 0, other, owner)
    out = list(args)
    out[OWNER], out[OTHER] = new_owner, new_other
    for k in GRAIN_ARRAYS:
        out[k] = args[k][old_of].copy()
    out[GRAIN] = np.arange(slots, dtype=np.int64)
    out[INV_MASS] = args[INV_MASS][grain[old_of]].copy()
    out[RADIUS] = args[RADIUS][grain[old_of]].copy()
    return out


def shared(args: list[Any]) -> float:
    """The share of neighbouring contacts of a strip (in the call's order) that share a
    grain."""
    owner, other, starts = args[OWNER], args[OTHER], args[STRIP_START]
    same = pairs = 0
    for a, b in itertools.pairwise(starts):
        o, t = owner[a:b], other[a:b]
        if b - a < 2:
            continue
        first = np.stack([o[:-1], t[:-1]], axis=1)
        second = np.stack([o[1:], t[1:]], axis=1)
        hit = (first[:, :, None] == second[:, None, :]) & (first[:, :, None] >= 0)
        same += int(hit.any(axis=(1, 2)).sum())
        pairs += b - a - 1
    return same / max(pairs, 1)


def bandwidth(mib: int = 512, repeats: int = 5) -> float:
    """Bytes a second a numpy copy moves (read and written), best of ``repeats``."""
    a = np.ones(mib * 1024 * 1024 // 8)
    b = np.empty_like(a)
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        np.copyto(b, a)
        best = min(best, time.perf_counter() - t)
    return 2 * a.nbytes / best


def measure(calls: Path, repeats: int) -> list[dict[str, Any]]:
    """Each call ``repeats`` rounds, every way in turn, and the best of each way's."""
    import numba

    import sandpic.physics.engines.numba as engine

    numba.set_num_threads(1)
    rng = np.random.default_rng(0)
    rows = []
    for args in pickle.loads(calls.read_bytes()):
        count = args[OWNER].shape[0]
        variants = {
            "as_run": args,
            "interleaved": interleaved(args),
            "own_pairs_in_order": own_pairs(args, np.arange(2 * count)),
            "own_pairs_scattered": own_pairs(args, rng.permutation(2 * count)),
            "cached_pairs": own_pairs(args, np.arange(2 * count) % (2 * CACHED)),
        }
        times: dict[str, list[float]] = {k: [] for k in WAYS}
        for _ in range(repeats):
            for way in WAYS:
                times[way].append(timed(engine._solve_serial, variants[way])[0])
        work = args[OWNER].shape[0] * args[21]  # contacts times iterations
        rows.append(
            {
                "contacts": int(args[OWNER].shape[0]),
                "grains": int(args[11].shape[0]),
                "iterations": int(args[21]),
                **{f"{way}_ns": 1e9 * min(times[way]) / work for way in WAYS},
                "shared_as_run": shared(args),
                "shared_interleaved": shared(variants["interleaved"]),
            }
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--width", type=int, default=400)
    parser.add_argument("--repeats", type=int, default=9)
    parser.add_argument("--calls", type=Path, help="captured calls (default: capture them)")
    parser.add_argument("--name", default=None)
    a = parser.parse_args()
    rows = measure(captured_calls(a.calls, a.width), a.repeats)
    streaming = bandwidth()
    weights = np.array([r["contacts"] * r["iterations"] for r in rows], float)
    mean = {
        k: float(np.average([r[k] for r in rows], weights=weights))
        for k in rows[0]
        if k.endswith("_ns") or k.startswith("shared")
    }
    doc = {
        "command": "NUMBA_NUM_THREADS=1 PYTHONPATH=. python benchmarks/solve_limits.py "
        + " ".join(sys.argv[1:]),
        "time": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "width": a.width,
        "stride": STRIDE,
        "rows": rows,
        "mean": mean,
        "streaming_bytes_per_s": streaming,
        "contact_bytes": CONTACT_BYTES,
        "contact_bytes_at_streaming_ns": 1e9 * CONTACT_BYTES / streaming,
    }
    for r in rows:
        print(
            f"{r['contacts']:>7} contacts {r['grains']:>7} grains  "
            + "  ".join(f"{way} {r[f'{way}_ns']:5.1f}" for way in WAYS)
            + f"  shared {r['shared_as_run']:.2f} -> {r['shared_interleaved']:.2f}"
        )
    print("mean (ns a contact and iteration):", json.dumps(mean))
    print(
        f"streaming {streaming / 1e9:.1f} GB/s: {CONTACT_BYTES} B a contact and iteration "
        f"uncached would take {doc['contact_bytes_at_streaming_ns']:.1f} ns"
    )
    if a.name:
        path = Path(__file__).parent / "results" / f"{a.name}.json"
        path.write_text(json.dumps(doc, indent=1) + "\n")


if __name__ == "__main__":
    main()
