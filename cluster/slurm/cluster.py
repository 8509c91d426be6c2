"""Start Dask workers as SLURM jobs and print the scheduler address for ``sandpic sweep run``.

    DASK_CONFIG=cluster/slurm/jobqueue.yaml python cluster/slurm/cluster.py --jobs 8
    sandpic sweep run sweeps/models.toml --scheduler tcp://LOGIN_NODE:8786 --out /shared/results

The scheduler runs here (a login node) and lives until Ctrl-C; the results folder must be
on a filesystem every node mounts (workers write their run files there).
"""

from __future__ import annotations

import argparse
import time

from dask_jobqueue import SLURMCluster


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--jobs", type=int, default=4, help="SLURM jobs to submit")
    parser.add_argument("--port", type=int, default=8786)
    args = parser.parse_args()
    cluster = SLURMCluster(scheduler_options={"port": args.port, "dashboard_address": ":8787"})
    cluster.scale(jobs=args.jobs)
    print(f"scheduler {cluster.scheduler_address}; dashboard {cluster.dashboard_link}")
    print(cluster.job_script())
    try:
        while True:
            time.sleep(60)
    except KeyboardInterrupt:
        cluster.close()


if __name__ == "__main__":
    main()
