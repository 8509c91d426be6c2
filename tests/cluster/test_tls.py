"""TLS started for real: certificates made by ``cluster/tls/make-certs.sh``, a ``dask
scheduler`` and two ``dask worker`` processes (each under its nanny) started with
``cluster/tls/dask-tls.yaml`` on 127.0.0.1 as cluster/README.md's TLS section starts
them (the config's certificate paths pointed at the test's), and ``sandpic sweep run
--scheduler tls://...`` through them."""

from __future__ import annotations

import socket
import ssl
import subprocess
from collections.abc import Iterator
from pathlib import Path

import dask
import psutil
import pytest
from distributed import Client

from sandpic.sweep.store import Store
from tests.cluster.test_faults import CLUSTER, SCENE, DaskCluster
from tests.helpers import sandpic

TLS = CLUSTER / "tls"
#: Where dask-tls.yaml expects the certificates.
DEFAULT_DIR = "/etc/sandpic/tls"
LOOPBACK = {"127.0.0.1", "::1"}


def make_certs(folder: Path) -> Path:
    """The committed recipe: a private CA and a node certificate in ``folder``."""
    made = subprocess.run(
        ["bash", str(TLS / "make-certs.sh"), str(folder)], capture_output=True, text=True
    )
    assert made.returncode == 0, made.stderr
    for key in ("ca-key.pem", "node-key.pem"):
        assert (folder / key).stat().st_mode & 0o077 == 0, key  # readable by its owner only
    return folder


def tls_config(path: Path, certs: Path, *, ca: Path | None = None) -> Path:
    """dask-tls.yaml with its certificates in ``certs`` (and its CA file ``ca``, if given)."""
    text = (TLS / "dask-tls.yaml").read_text()
    assert text.count(DEFAULT_DIR) == 7
    text = text.replace(f"{DEFAULT_DIR}/ca.pem", str(ca or certs / "ca.pem"))
    path.write_text(text.replace(DEFAULT_DIR, str(certs)))
    return path


@pytest.fixture
def tls_cluster(tmp_path: Path) -> Iterator[tuple[DaskCluster, Path]]:
    """A TLS cluster of two workers, and the folder of its certificates."""
    certs = make_certs(tmp_path / "tls")
    config = tls_config(tmp_path / "dask-tls.yaml", certs)
    env = {"DASK_CONFIG": str(config)}
    c = DaskCluster(tmp_path, workers=2, env=env, protocol="tls", nanny=True)
    yield c, certs
    c.close()


def listening(pid: int) -> set[tuple[str, int]]:
    """The addresses on which the process ``pid`` listens (TCP)."""
    try:
        connections = psutil.Process(pid).net_connections(kind="inet")
    except psutil.NoSuchProcess:
        return set()
    return {(c.laddr.ip, c.laddr.port) for c in connections if c.status == psutil.CONN_LISTEN}


def test_a_sweep_over_tls_and_clients_without_the_certificate_refused(
    tls_cluster: tuple[DaskCluster, Path], tmp_path: Path
) -> None:
    cluster, certs = tls_cluster
    port = int(cluster.address.rsplit(":", 1)[1])

    # Encrypted, and trusting the scheduler's certificate, but presenting none: the
    # scheduler ends the handshake ("certificate required").
    trusting = ssl.create_default_context(cafile=str(certs / "ca.pem"))
    trusting.check_hostname = False  # the node certificate names no host: Dask checks none
    with pytest.raises(ssl.SSLError, match=r"CERTIFICATE_REQUIRED|certificate required"):
        with socket.create_connection(("127.0.0.1", port), timeout=30) as raw:
            with trusting.wrap_socket(raw) as tls:
                tls.recv(1)

    (tmp_path / "scene.toml").write_text(SCENE)
    (tmp_path / "s.toml").write_text('scene = "scene.toml"\n[grid]\nseed = [1, 2]\n')
    command = ("sweep", "run", "s.toml", "--scheduler", cluster.address, "-q")

    # A client with no TLS config, and one whose certificate another CA signed.
    bare = sandpic(*command, cwd=tmp_path, env={**cluster.env, "DASK_CONFIG": ""})
    assert bare.returncode == 2 and bare.stderr.count("\n") == 1, bare.stderr
    assert f"sandpic: error: --scheduler {cluster.address}: cannot connect: " in bare.stderr
    foreign = make_certs(tmp_path / "foreign")
    config = tls_config(tmp_path / "foreign.yaml", foreign, ca=certs / "ca.pem")
    stranger = sandpic(*command, cwd=tmp_path, env={**cluster.env, "DASK_CONFIG": str(config)})
    assert stranger.returncode == 2 and stranger.stderr.count("\n") == 1, stranger.stderr
    assert f"sandpic: error: --scheduler {cluster.address}: cannot connect: " in stranger.stderr
    assert not (tmp_path / "results").exists()  # nothing written

    done = sandpic(*command, cwd=tmp_path, env=cluster.env)
    assert done.returncode == 0, done.stderr
    status = Store(tmp_path / "results" / "s").status()
    assert [s for s, _ in status.values()] == ["done", "done"]
    with dask.config.set(cluster.client_config), Client(cluster.address, timeout=30) as client:
        workers = client.scheduler_info()["workers"]
    assert len(workers) == 2 and all(a.startswith("tls://127.0.0.1:") for a in workers)

    # Nothing listens beyond the loopback: the scheduler, its dashboard, the nannies, the
    # workers and their dashboards.
    addresses = {pid: listening(pid) for pid in cluster.pids()}
    assert ("127.0.0.1", port) in addresses[cluster.scheduler.pid]
    assert len(addresses[cluster.scheduler.pid]) == 2  # and the dashboard
    assert sum(len(a) for a in addresses.values()) == 2 + 2 * 3  # a nanny, a worker, its dashboard
    assert {ip for a in addresses.values() for ip, _ in a} <= LOOPBACK, addresses
