"""A Dask cluster over SSH (``distributed.SSHCluster``): the scheduler on the first host,
single-threaded workers on the others; prints the address for ``sandpic sweep run``.

    python cluster/ssh/cluster.py head.lan node1.lan node2.lan --workers-per-host 8
    sandpic sweep run sweeps/models.toml --scheduler tcp://head.lan:8786 --out /shared/results

Every host needs the same sandpic installed (same Python environment path) and the
results folder at the same path (an NFS mount): workers write their run files there.
Needs ``pip install asyncssh`` and key-based SSH logins to every host. ``--ssh-port``,
``--identity`` and ``--known-hosts`` say how to log in (default: port 22, the user's keys
and known hosts); ``--listen`` the address the scheduler and workers listen on (default:
every interface of their host). It prints ``scheduler tcp://HOST:PORT`` once every worker
has joined, and stays up until Ctrl-C or SIGTERM, then stops every process it started.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from typing import Any

from distributed import Client, SSHCluster


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("hosts", nargs="+", help="scheduler host first, then worker hosts")
    parser.add_argument("--workers-per-host", type=int, default=2)
    parser.add_argument("--python", help="the Python of sandpic's environment on the hosts")
    parser.add_argument("--ssh-port", type=int, default=22, help="SSH port of every host")
    parser.add_argument("--identity", help="private key to log in with (default: the user's)")
    parser.add_argument(
        "--known-hosts", help="known hosts file to check the hosts' keys against (default: ~/.ssh)"
    )
    parser.add_argument("--user", help="user to log in as (default: this one)")
    parser.add_argument(
        "--listen", help="address the scheduler and workers listen on (default: every one)"
    )
    parser.add_argument("--scheduler-port", type=int, default=8786, help="0: any free port")
    args = parser.parse_args()
    connect: dict[str, Any] = {"port": args.ssh_port}
    if args.identity:
        connect["client_keys"] = [args.identity]
    if args.known_hosts:
        connect["known_hosts"] = args.known_hosts
    if args.user:
        connect["username"] = args.user
    listen = {"host": args.listen} if args.listen else {}
    dashboard = f"{args.listen or ''}:{8787 if args.scheduler_port else 0}"
    cluster = SSHCluster(
        args.hosts,
        connect_options=connect,
        scheduler_options={"port": args.scheduler_port, "dashboard_address": dashboard, **listen},
        worker_options={"nthreads": 1, "n_workers": args.workers_per_host, **listen},
        remote_python=args.python,
    )
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    try:
        with Client(cluster) as client:
            client.wait_for_workers(args.workers_per_host * (len(args.hosts) - 1), timeout=120)
        print(f"scheduler {cluster.scheduler_address}; dashboard {cluster.dashboard_link}")
        sys.stdout.flush()
        while True:
            time.sleep(60)
    except (KeyboardInterrupt, SystemExit):
        pass
    finally:
        cluster.close()


if __name__ == "__main__":
    main()
