"""``cluster/local.sh``: a scheduler and workers on 127.0.0.1 that a sweep can use."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import psutil

from sandpic.sweep.store import Store
from tests.cluster.test_tls import listening
from tests.helpers import sandpic
from tests.sweep.conftest import TINY

LOCAL = Path(__file__).parents[2] / "cluster" / "local.sh"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class LocalSh:
    """``cluster/local.sh`` started with ``workers`` workers, its state in ``state``: the
    scheduler's ``port`` reachable on 127.0.0.1 on entry, everything stopped on exit."""

    def __init__(self, state: Path, workers: int = 1) -> None:
        self.state, self.workers, self.port = state, workers, free_port()
        self.env = {
            **os.environ,
            "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}",
            "SCHEDULER_PORT": str(self.port),
            "DASHBOARD_PORT": str(free_port()),
            "MEMORY_LIMIT": "1GiB",
        }

    def __enter__(self) -> LocalSh:
        command = [str(LOCAL), "start", str(self.workers), str(self.state)]
        started = subprocess.run(command, env=self.env, capture_output=True, text=True)
        assert started.returncode == 0, started.stderr
        deadline = time.monotonic() + 60
        while True:  # the scheduler listens on 127.0.0.1 only
            try:
                socket.create_connection(("127.0.0.1", self.port), timeout=1).close()
                return self
            except OSError:
                if time.monotonic() > deadline:
                    self.__exit__()
                    raise AssertionError((self.state / "scheduler.log").read_text()) from None
                time.sleep(0.3)

    def __exit__(self, *exc: object) -> None:
        command = [str(LOCAL), "stop", str(self.state)]
        stopped = subprocess.run(command, env=self.env, capture_output=True)
        assert stopped.returncode == 0


def test_local_cluster_runs_a_sweep(tmp_path: Path) -> None:
    state = tmp_path / "state"
    with LocalSh(state) as cluster:
        port = cluster.port
        (tmp_path / "tiny.toml").write_text(TINY)
        (tmp_path / "s.toml").write_text('scene = "tiny.toml"\n[grid]\nseed = [1, 2]\n')
        done = sandpic(
            "sweep", "run", "s.toml", "--scheduler", f"tcp://127.0.0.1:{port}", cwd=tmp_path
        )
        assert done.returncode == 0, done.stderr
        status = Store(tmp_path / "results" / "s").status()
        assert [s for s, _ in status.values()] == ["done", "done"]
        log = (state / "scheduler.log").read_text()
        assert "tcp://127.0.0.1:" in log and "0.0.0.0" not in log
        # what listens, as the kernel has it (a log's "127.0.0.1" was once a dashboard on
        # every address): the scheduler, its dashboard, the worker's nanny, the worker and
        # its dashboard, on the loopback only
        pids = [int((state / f"{n}.pid").read_text()) for n in ("scheduler", "worker-1")]
        found = {pid: listening(pid) for pid in pids}
        found.update({c.pid: listening(c.pid) for c in psutil.Process(pids[1]).children()})
        assert sum(map(len, found.values())) == 5, found
        assert {ip for a in found.values() for ip, _ in a} == {"127.0.0.1"}, found
    assert not list(state.glob("*.pid"))
