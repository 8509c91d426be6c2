"""Session set-up: the numba kernels compiled once, before any test runs.

The numba engine and the body models' loop compile their kernels on first use and cache
them beside their modules (``cache=True``); in a fresh checkout that first use takes 15-20
s and several hundred MiB. Compiled here first, no test's run pays for it: a run under a
timeout or a memory limit (``tests/cluster/test_faults.py``) loads the kernels instead.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

pytest_plugins = ["tests.s3server"]  # the s3 fixture: a real S3-compatible server


@pytest.fixture(scope="session", autouse=True)
def numba_kernels_compiled() -> None:
    from sandpic.physics import simulate
    from sandpic.pipeline import prepare
    from sandpic.scene import parse_scene

    for model in ("full", "three_layer"):  # every kernel: the engine's, the settled pile's
        scene = parse_scene(
            {
                "seed": 1,
                "window": {"width": 40, "height": 30, "init_height": 10},
                "physics": {"model": model, "engine": "numba"},
            }
        )
        p = prepare(scene)
        simulate(scene, p.grains, p.cells, p.schedule, rng=np.random.default_rng(0))


@pytest.fixture(autouse=True)
def no_leaked_distributed_scheduler() -> Iterator[None]:
    """A distributed ``Client`` sets dask's ``scheduler`` to itself and puts the old value
    back when it closes; clients closed out of the order they opened in leave it set with no
    client alive, and the next computation of a later test then fails ("Requested
    dask.distributed scheduler but no Client active"). After each test, such a leftover is
    dropped."""
    yield
    import dask
    from distributed import default_client

    if dask.config.get("scheduler", None) not in ("dask.distributed", "distributed"):
        return
    try:
        default_client()
    except ValueError:  # no client alive: the setting is a leftover
        dask.config.config.pop("scheduler", None)
        dask.config.config.pop("shuffle", None)
