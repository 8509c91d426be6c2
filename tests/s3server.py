"""A real S3-compatible server on 127.0.0.1 for the tests: moto's ``moto_server`` (from
the package index, ``moto[server]``), with one empty bucket; the ``s3`` fixture is the
environment that reaches it, as any S3 service is reached (credentials and endpoint)."""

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
        deadline = time.monotonic() + 60
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                assert server.poll() is None and time.monotonic() < deadline, "no moto server"
                time.sleep(0.2)
        bucket(env).mkdir(BUCKET)
        yield env
    finally:
        server.terminate()
        server.wait(timeout=20)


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
