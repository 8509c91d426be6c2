"""Results folders at an fsspec URL (``s3://bucket/prefix``, ``gcs://...``, ``memory://...``,
``file://...``), laid out as a local one (:mod:`sandpic.sweep.store`).

The commands work on a local copy of the URL's results folder, its cache (under
``$SANDPIC_CACHE``, default ``~/.cache/sandpic/results``, one folder per URL):

- :func:`open_store` brings the copy up to date: one listing of the URL, then it downloads
  each file that is not the one the copy last had from there (by size and ETag, or
  modification time), or whose copy changed since (a write cut short before it reached
  the URL), and removes from the copy the results files the URL no longer holds.
  Resuming a sweep from another machine therefore starts with a download of what is
  stored.
- Every process using a copy holds its lock (``.lock``, shared) for as long as it does;
  bringing the copy up to date takes it alone. A process that finds it in use (a sweep
  running on this machine, which keeps the copy current) uses the copy as it is, so no
  update removes a file under a running sweep.
- The store sends each file it writes to the URL as soon as it is renamed into place, and
  removes there what it removes (:class:`Mirror`). On an object store a file is put under
  its name whole (readers see all of it or none); elsewhere under a temporary name, then
  moved into place.

The workers never reach the URL: they share the cache only when they run on this machine,
and otherwise ship their run files back (:mod:`sandpic.sweep.task`), so they need no
credentials for it. What each file at the URL was when last seen, and what its copy
was then, is logged in the cache's ``.remote.log`` (a JSON line per file). Credentials
and endpoints are fsspec's (for S3, ``AWS_ACCESS_KEY_ID``, ``AWS_SECRET_ACCESS_KEY``,
``AWS_ENDPOINT_URL``, or ``FSSPEC_S3_ENDPOINT_URL``).
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import re
import shutil
import tempfile
import weakref
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sandpic.files import write_atomic
from sandpic.scene import SceneError

if TYPE_CHECKING:
    from sandpic.sweep.store import Store

__all__ = ["Mirror", "cache_folder", "is_url", "open_store"]

#: ``scheme://``: what makes ``--out`` or a results argument a URL.
_URL = re.compile(r"[A-Za-z][A-Za-z0-9+.-]*://")
#: Protocols whose put makes a file appear whole, under its name.
OBJECT_STORES = frozenset({"s3", "s3a", "gs", "gcs", "az", "abfs", "abfss", "memory"})
#: The files of a results folder, by name relative to it.
_RESULTS = re.compile(
    r"(?:plan\.json|sweep\.h5|delivery\.json|runs/[0-9a-f]{16}(?:\.h5|\.error\.json))"
)


def is_url(text: str | os.PathLike[str]) -> bool:
    """Whether a results argument names an fsspec URL rather than a local folder."""
    return isinstance(text, str) and _URL.match(text) is not None


def cache_folder(url: str) -> Path:
    """The local copy of the results folder at ``url``."""
    given = os.environ.get("SANDPIC_CACHE")
    base = Path(given).expanduser() if given else Path.home() / ".cache" / "sandpic" / "results"
    digest = hashlib.sha256(url.encode()).hexdigest()[:16]
    name = re.sub(r"[^A-Za-z0-9.-]+", "-", url.split("://", 1)[1]).strip("-")[-40:]
    return Path(base) / f"{name}-{digest}"


def open_store(url: str) -> Store:
    """The :class:`~sandpic.sweep.store.Store` of the local copy of ``url``'s results
    folder, brought up to date unless a sweep on this machine is using it, that sends what
    it writes to ``url``; the copy stays in this process's use (its lock) until the
    store's :meth:`Mirror.close`, or until the store is gone."""
    from sandpic.sweep.store import Store

    mirror = Mirror(url)
    mirror.use()
    return Store(mirror.cache, mirror=mirror)


class Mirror:
    """The link between the results folder at ``url`` and its local copy (module
    docstring): the :class:`~sandpic.sweep.store.Remote` of the copy's store."""

    def __init__(self, url: str) -> None:
        import fsspec

        self.url = url.rstrip("/")
        try:
            self.fs, root = fsspec.core.url_to_fs(self.url)
        except (ImportError, ValueError) as exc:  # an unknown protocol, or its package missing
            raise SceneError(f"{url}: cannot open: {exc}") from None
        self.root = root.rstrip("/")
        protocols = self.fs.protocol if isinstance(self.fs.protocol, tuple) else (self.fs.protocol,)
        self.whole_puts = bool(OBJECT_STORES.intersection(protocols))
        self.cache = cache_folder(self.url)
        self.log = self.cache / ".remote.log"
        self.seen: dict[str, str] = {}  # name -> what the file at the URL was
        self._lock: int | None = None  # the copy's lock, held shared while in use

    def use(self) -> None:
        """Take the copy into use (its lock, shared), brought up to date first if no
        other process is using it (module docstring)."""
        try:
            self.cache.mkdir(parents=True, exist_ok=True)
            self._lock = os.open(self.cache / ".lock", os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:  # in use: wait out an update, then use it as it is
                fcntl.flock(self._lock, fcntl.LOCK_SH)
                self.seen = {name: seen for name, (seen, _) in self._read_log().items()}
                return
            self._pull()
            fcntl.flock(self._lock, fcntl.LOCK_SH)
        except OSError as exc:
            raise SceneError(f"{self.cache}: cannot keep the copy of {self.url}: {exc}") from None
        finally:
            if self._lock is not None:
                weakref.finalize(self, os.close, self._lock)  # released with the mirror

    def close(self) -> None:
        """Leave the copy (its lock): another process may bring it up to date now."""
        if self._lock is not None:
            fcntl.flock(self._lock, fcntl.LOCK_UN)

    def _pull(self) -> None:
        """Bring the copy up to date with the URL; with the copy's lock held alone."""
        before = self._read_log()
        there = self._listing()
        fetch = [
            name
            for name, seen in there.items()
            if before.get(name) != (seen, _local_key(self.cache / name))
        ]
        for stale in self.cache.glob(".incoming-*"):  # of an update cut short
            shutil.rmtree(stale, ignore_errors=True)
        if fetch:
            incoming = Path(tempfile.mkdtemp(prefix=".incoming-", dir=self.cache))
            temps = [str(incoming / name.replace("/", "--")) for name in fetch]
            self._call("download", lambda: self.fs.get([self._remote(n) for n in fetch], temps))
            for name, temp in zip(fetch, temps, strict=True):
                (self.cache / name).parent.mkdir(parents=True, exist_ok=True)
                os.replace(temp, self.cache / name)
            incoming.rmdir()
        for name in self._local_names():
            if name not in there:  # the URL no longer has it
                (self.cache / name).unlink(missing_ok=True)
        self.seen = there
        lines = "".join(
            json.dumps([name, seen, _local_key(self.cache / name)]) + "\n"
            for name, seen in sorted(there.items())
        )
        write_atomic(self.log, lambda tmp: tmp.write_text(lines))

    def put(self, path: Path) -> None:
        """Send the local copy's file ``path`` to the URL, whole."""
        name = self._name(path)
        target = self._remote(name)
        if self.whole_puts:
            self._call(f"write {name}", lambda: self.fs.put_file(str(path), target))
        else:
            folder, _, base = f"{self.root}/{name}".rpartition("/")
            temp = f"{folder}/.{base}.{os.getpid()}.tmp"

            def put_then_move() -> None:
                self.fs.makedirs(folder, exist_ok=True)
                self.fs.put_file(str(path), temp)
                self.fs.mv(temp, target)

            self._call(f"write {name}", put_then_move)
        info = self._call(f"read {name}", lambda: self.fs.info(target))
        self._note(name, _identity(info), _local_key(path))

    def remove(self, path: Path) -> None:
        """Remove the file ``path`` of the local copy from the URL, if it is there."""
        name = self._name(path)
        if name in self.seen:
            target = self._remote(name)

            def remove() -> None:
                if self.fs.exists(target):
                    self.fs.rm_file(target)

            self._call(f"remove {name}", remove)
            self._note(name, None, None)

    # ------------------------------------------------------------------ helpers

    def _listing(self) -> dict[str, str]:
        """Every results file at the URL, by name, with what it is (:func:`_identity`)."""
        if not self._call("list", lambda: self.fs.exists(self.root)):
            return {}
        found = self._call("list", lambda: self.fs.find(self.root, detail=True))
        prefix = self.root + "/"
        out = {}
        for path, info in found.items():
            name = path.removeprefix(prefix)
            if _RESULTS.fullmatch(name) and info.get("type", "file") == "file":
                out[name] = _identity(info)
        return out

    def _local_names(self) -> Iterable[str]:
        for name in ("plan.json", "sweep.h5", "delivery.json"):
            if (self.cache / name).exists():
                yield name
        runs = self.cache / "runs"
        if runs.is_dir():
            for path in runs.iterdir():
                if _RESULTS.fullmatch(f"runs/{path.name}"):
                    yield f"runs/{path.name}"

    def _read_log(self) -> dict[str, tuple[str, str | None]]:
        """By name: what the file at the URL was when last seen, and what its copy was."""
        out: dict[str, tuple[str, str | None]] = {}
        try:
            lines = self.log.read_text(encoding="utf-8").splitlines()
        except OSError:
            return out
        for line in lines:
            try:
                name, seen, local = json.loads(line)
            except (ValueError, TypeError):
                continue  # a line cut short by a kill
            if seen is None:
                out.pop(name, None)
            else:
                out[name] = (seen, local)
        return out

    def _note(self, name: str, seen: str | None, local: str | None) -> None:
        if seen is None:
            self.seen.pop(name, None)
        else:
            self.seen[name] = seen
        with self.log.open("a", encoding="utf-8") as f:
            f.write(json.dumps([name, seen, local]) + "\n")

    def _name(self, path: Path) -> str:
        return path.relative_to(self.cache).as_posix()

    def _remote(self, name: str) -> str:
        return f"{self.root}/{name}"

    def _call(self, what: str, do: Any) -> Any:
        """``do()``, its failure one line naming the URL and what was being done."""
        try:
            return do()
        except Exception as exc:  # the filesystem's own errors (botocore's, aiohttp's...) vary
            text = " ".join(str(exc).split())  # one line
            raise SceneError(f"{self.url}: cannot {what}: {type(exc).__name__}: {text}") from None


def _local_key(path: Path) -> str | None:
    """What a file of the copy is (size and modification time), None if it is missing."""
    try:
        st = path.stat()
    except OSError:
        return None
    return f"{st.st_size}:{st.st_mtime_ns}"


def _identity(info: dict[str, Any]) -> str:
    """What a file at the URL is, for telling whether it changed: its size, and its ETag
    or modification time."""
    keys = ("ETag", "etag", "mtime", "LastModified", "created")
    tag = next((info[k] for k in keys if info.get(k)), None)
    return f"{info.get('size')}:{tag}"
