"""A Dask cluster over SSH (``distributed.SSHCluster``): the scheduler on the first host,
single-threaded workers on the others; prints the address for ``sandpic sweep run``.

    python cluster/ssh/cluster.py head.lan node1.lan node2.lan --workers-per-host 8
    sandpic sweep run sweeps/models.toml --scheduler tcp://head.lan:8786 --out /shared/results

Every host needs the same sandpic installed (same Python environment path) and the
results folder at the same path (an NFS mount): workers write their run files there.
Needs ``pip install asyncssh`` and key-based SSH logins to every host.
"""

from __future__ import annotations

import argparse
import time

from distributed import SSHCluster


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("hosts", nargs="+", help="scheduler host first, then worker hosts")
    parser.add_argument("--workers-per-host", type=int, default=2)
    parser.add_argument("--python", help="the Python of sandpic's environment on the hosts")
    args = parser.parse_args()
    cluster = SSHCluster(
        args.hosts,
        scheduler_options={"port": 8786, "dashboard_address": ":8787"},
        worker_options={"nthreads": 1, "n_workers": args.workers_per_host},
        remote_python=args.python,
    )
    print(f"scheduler {cluster.scheduler_address}; dashboard {cluster.dashboard_link}")
    try:
        while True:
            time.sleep(60)
    except KeyboardInterrupt:
        cluster.close()


if __name__ == "__main__":
    main()
