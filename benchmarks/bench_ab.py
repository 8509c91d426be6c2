"""One run of a scene with whichever sandpic is first on ``PYTHONPATH``: for comparing two
checkouts of the code side by side (same scene, same machine, one after the other).

Prints the deposit's wall time, steps and body-steps as JSON and writes the run's dataset,
to compare with :func:`sandpic.metrics.errors`::

    PYTHONPATH=/path/to/old python benchmarks/bench_ab.py SCENE.toml old.h5 '{"seed": 2}'
    PYTHONPATH=.             python benchmarks/bench_ab.py SCENE.toml new.h5 '{"seed": 2}'

The third argument sets dotted scene keys, as a sweep's ``[set]`` does. To check that a
change changed no deposit, compare the two run files bit for bit (every variable but the
times and memory; exit 1 when one differs)::

    python benchmarks/bench_ab.py --same old.h5 new.h5
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import sandpic
from sandpic.scene_file import resolve_scene
from sandpic.sweep.plan import run_id
from sandpic.sweep.task import compute

#: Variables that measure the run rather than make up its result.
MEASURED = {"wall_time", "deposit_time", "peak_memory_mib"}


def same(a_path: str, b_path: str) -> list[str]:
    """The variables of run file ``b_path`` that differ from ``a_path``'s, bit for bit."""
    import xarray as xr

    with (
        xr.open_dataset(a_path, engine="h5netcdf") as a,
        xr.open_dataset(b_path, engine="h5netcdf") as b,
    ):
        names = (set(a.data_vars) | set(b.data_vars)) - MEASURED
        return sorted(
            name
            for name in names
            if name not in a
            or name not in b
            or a[name].values.shape != b[name].values.shape
            or a[name].values.tobytes() != b[name].values.tobytes()
        )


def main() -> None:
    if sys.argv[1] == "--same":
        differ = same(sys.argv[2], sys.argv[3])
        print(f"{sys.argv[3]}: " + (f"differs in {', '.join(differ)}" if differ else "the same"))
        sys.exit(1 if differ else 0)
    scene_path, out = Path(sys.argv[1]), sys.argv[2]
    values = json.loads(sys.argv[3]) if len(sys.argv) > 3 else {}
    scene = resolve_scene(scene_path, values, label=str(scene_path))
    start = time.perf_counter()
    ds = compute(str(scene_path), values, run_id(scene))
    wall = time.perf_counter() - start
    ds.to_netcdf(out, engine="h5netcdf")
    print(
        json.dumps(
            {
                "code": sandpic.__file__,
                "wall_s": wall,
                "deposit_s": float(ds.deposit_time),
                "steps": int(ds.steps),
                "body_steps": int(ds.body_steps),
            }
        )
    )


if __name__ == "__main__":
    main()
