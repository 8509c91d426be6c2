"""The SSH cluster of ``cluster/ssh/cluster.py``, started for real: an OpenSSH server on
127.0.0.1 on a free high port with a throwaway host key and login key (nothing else
listens beyond loopback), the scheduler and two workers started through it, a small sweep
run on them, and every process stopped again by its id."""

from __future__ import annotations

import getpass
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import psutil
import pytest

from tests.helpers import sandpic
from tests.sweep.conftest import TINY

ROOT = Path(__file__).parents[2]
SSHD = shutil.which("sshd") or "/usr/sbin/sshd"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Sshd:
    """A running sshd: its port, the login key and the known-hosts file that names it."""

    def __init__(self, folder: Path) -> None:
        self.folder, self.port = folder, _free_port()
        folder.mkdir(parents=True, exist_ok=True)
        for name in ("host_key", "user_key"):
            subprocess.run(
                ["ssh-keygen", "-q", "-t", "ed25519", "-N", "", "-f", str(folder / name)],
                check=True,
            )
        (folder / "authorized_keys").write_text((folder / "user_key.pub").read_text())
        host = (folder / "host_key.pub").read_text().split()
        self.known_hosts = folder / "known_hosts"
        self.known_hosts.write_text(f"[127.0.0.1]:{self.port} {host[0]} {host[1]}\n")
        config = folder / "sshd_config"
        config.write_text(
            f"ListenAddress 127.0.0.1\nPort {self.port}\nHostKey {folder / 'host_key'}\n"
            f"AuthorizedKeysFile {folder / 'authorized_keys'}\nPidFile {folder / 'sshd.pid'}\n"
            "PasswordAuthentication no\nKbdInteractiveAuthentication no\n"
            "PubkeyAuthentication yes\nPermitRootLogin prohibit-password\nUsePAM no\n"
            "StrictModes no\n"
        )
        if os.geteuid() == 0:
            Path("/run/sshd").mkdir(exist_ok=True)  # sshd's privilege separation folder
        self.log = (folder / "sshd.log").open("w")
        self.process = subprocess.Popen(
            [SSHD, "-D", "-e", "-f", str(config)], stdout=self.log, stderr=subprocess.STDOUT
        )
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", self.port)) == 0:
                    return
            time.sleep(0.1)
        raise RuntimeError(f"sshd did not listen: {(folder / 'sshd.log').read_text()}")

    def stop(self) -> None:
        self.process.terminate()
        self.process.wait(10)
        self.log.close()


@pytest.fixture
def sshd(tmp_path: Path) -> Iterator[Sshd]:
    if not Path(SSHD).exists():
        pytest.fail("needs Debian's openssh-server for sshd (./test installs it)")
    server = Sshd(tmp_path / "ssh")
    try:
        yield server
    finally:
        server.stop()


def _sessions(server: Sshd) -> list[psutil.Process]:
    """The processes running under the server's logins."""
    return psutil.Process(server.process.pid).children(recursive=True)


def test_a_sweep_runs_on_a_cluster_started_over_ssh(sshd: Sshd, tmp_path: Path) -> None:
    command = [
        sys.executable, str(ROOT / "cluster" / "ssh" / "cluster.py"), "127.0.0.1", "127.0.0.1",
        "--workers-per-host", "2", "--python", sys.executable, "--ssh-port", str(sshd.port),
        "--identity", str(sshd.folder / "user_key"), "--known-hosts", str(sshd.known_hosts),
        "--user", getpass.getuser(), "--listen", "127.0.0.1", "--scheduler-port", "0",
    ]  # fmt: skip
    log = (tmp_path / "cluster.log").open("w")
    cluster = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=log, text=True)
    try:
        assert cluster.stdout is not None
        line = cluster.stdout.readline()  # printed once both workers have joined
        assert line.startswith("scheduler tcp://127.0.0.1:"), (tmp_path / "cluster.log").read_text()
        address = line.split()[1].rstrip(";")
        started = _sessions(sshd)
        pythons = [p for p in started if p.name().startswith("python")]
        assert len(pythons) >= 3  # the scheduler and two workers, each under an SSH login
        for p in pythons:  # listening on loopback alone
            for c in p.net_connections(kind="inet"):
                if c.status == psutil.CONN_LISTEN:
                    assert c.laddr.ip == "127.0.0.1", (p.cmdline(), c)
        (tmp_path / "tiny.toml").write_text(TINY)
        (tmp_path / "s.toml").write_text('scene = "tiny.toml"\n[grid]\nseed = [1, 2, 3, 4]\n')
        out = tmp_path / "out"
        done = sandpic("sweep", "run", "s.toml", "--scheduler", address, "--out", out, cwd=tmp_path)
        assert done.returncode == 0, done.stderr
        assert "4 of 4 runs stored, 0 failed" in done.stderr
        assert len(list((out / "runs").glob("*.h5"))) == 4
    finally:
        cluster.send_signal(signal.SIGINT)
        cluster.wait(60)
        log.close()
    deadline = time.monotonic() + 20
    while _sessions(sshd) and time.monotonic() < deadline:
        time.sleep(0.2)
    left = _sessions(sshd)
    for p in left:
        p.kill()
    assert not left, f"processes left under the SSH logins: {[p.cmdline() for p in left]}"
