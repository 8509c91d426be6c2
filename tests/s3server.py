"""A real S3-compatible server on 127.0.0.1 for the tests: moto's ``moto_server`` (from
the package index, ``moto[server]``), with one empty bucket; the ``s3`` fixture is the
environment that reaches it, as any S3 service is reached (credentials and endpoint).
The ``relay`` fixture puts a :class:`Relay` in front of it: a process of its own that the
tests stop, and start again, to take the S3 service out of reach and bring it back with
what the bucket held (moto holds the bucket in its memory: stopping moto would empty it)."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

BUCKET = "sandpic-test"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture
def s3(tmp_path: Path) -> Iterator[dict[str, str]]:
    """The environment that reaches a moto S3 server on 127.0.0.1 holding one empty
    bucket; the server is stopped afterwards."""
    port = free_port()
    server = subprocess.Popen(
        [str(Path(sys.executable).parent / "moto_server"), "-H", "127.0.0.1", "-p", str(port)],
        stdout=(tmp_path / "moto.log").open("wb"),
        stderr=subprocess.STDOUT,
    )
    env = {
        **os.environ,
        "AWS_ENDPOINT_URL": f"http://127.0.0.1:{port}",
        "AWS_ACCESS_KEY_ID": "testing",
        "AWS_SECRET_ACCESS_KEY": "testing",
        "AWS_DEFAULT_REGION": "us-east-1",
        "SANDPIC_CACHE": str(tmp_path / "cache-1"),
    }
    try:
        wait_for_port(port, server, "moto server")
        bucket(env).mkdir(BUCKET)
        yield env
    finally:
        server.terminate()
        server.wait(timeout=20)


def wait_for_port(port: int, process: subprocess.Popen[bytes], what: str) -> None:
    """Wait until something listens on 127.0.0.1:``port`` (``process``, still running)."""
    deadline = time.monotonic() + 60
    while True:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            return
        except OSError:
            assert process.poll() is None and time.monotonic() < deadline, f"no {what}"
            time.sleep(0.2)


class Relay:
    """A TCP relay on 127.0.0.1 in front of the S3 server at ``target`` (``tests/relay.py``,
    a process of its own): :meth:`stop` kills it, and the S3 service at :attr:`endpoint`
    is out of reach (every connection refused), :meth:`start` brings it back on the same
    port, the bucket as it was."""

    def __init__(self, target: int) -> None:
        self.target, self.port = target, free_port()
        self.endpoint = f"http://127.0.0.1:{self.port}"
        self.process: subprocess.Popen[bytes] | None = None
        self.start()

    def start(self) -> None:
        script = str(Path(__file__).with_name("relay.py"))
        self.process = subprocess.Popen([sys.executable, script, str(self.port), str(self.target)])
        wait_for_port(self.port, self.process, "relay")

    def stop(self) -> None:
        if self.process is not None:
            self.process.kill()
            self.process.wait(timeout=20)
            self.process = None


@pytest.fixture
def relay(s3: dict[str, str]) -> Iterator[Relay]:
    """A :class:`Relay` in front of the ``s3`` fixture's server, stopped afterwards."""
    r = Relay(int(s3["AWS_ENDPOINT_URL"].rsplit(":", 1)[1]))
    yield r
    r.stop()


def bucket(env: dict[str, str]) -> object:
    import s3fs

    return s3fs.S3FileSystem(
        key=env["AWS_ACCESS_KEY_ID"],
        secret=env["AWS_SECRET_ACCESS_KEY"],
        endpoint_url=env["AWS_ENDPOINT_URL"],
        skip_instance_cache=True,
    )


def objects(env: dict[str, str], prefix: str) -> list[str]:
    fs = bucket(env)
    return sorted(p.removeprefix(f"{BUCKET}/{prefix}/") for p in fs.find(f"{BUCKET}/{prefix}"))  # type: ignore[attr-defined]
