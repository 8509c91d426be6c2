"""Results folders at an fsspec URL (``s3://bucket/prefix``, ``gcs://...``, ``memory://...``,
``file://...``), laid out as a local one (:mod:`sandpic.sweep.store`).

The commands work on a local copy of the URL's results folder, its cache (under
``$SANDPIC_CACHE``, default ``~/.cache/sandpic/results``, one folder per URL):

- :func:`open_store` brings the copy up to date: one listing of the URL, then it downloads
  each file that is not the one the copy last had from there (by size and ETag, or
  modification time), and removes from the copy the results files the URL held and no
  longer holds. What the copy holds that never reached the URL (a file the URL never had,
  or one changed here since while the URL's is still the one last seen: a sweep that lost
  the URL, or was killed between writing a file and sending it) is kept, and is sent by
  the next ``sweep run`` (:meth:`Mirror.send_unsent`). Resuming a sweep from another
  machine therefore starts with a download of what is stored.
- Every process using a copy holds its lock (``.lock``, shared) for as long as it does;
  bringing the copy up to date takes it alone. A process that finds it in use (a sweep
  running on this machine, which keeps the copy current) uses the copy as it is, so no
  update removes a file under a running sweep.
- The store sends each file it writes to the URL as soon as it is renamed into place, and
  removes there what it removes (:class:`Mirror`). On an object store a file is put under
  its name whole (readers see all of it or none); elsewhere under a temporary name, then
  moved into place.
- A run file is stored at the URL once: one the URL did not hold when last seen is put
  only if it is still not there (S3's conditional put, ``If-None-Match``; elsewhere a look
  first, which two machines finishing the same run within the same instant may both pass).
  Where another machine stored it first, its file replaces this copy's, so that every
  copy, and every dataset made from one, holds the run as the URL does.
- A sweep's store (``open_store(url, sweep=True)``) holds a file that it cannot send (the
  URL out of reach, or refusing) in the copy rather than failing: the first failure is
  kept in :attr:`Mirror.lost`, nothing more is tried until :meth:`Mirror.send_unsent`,
  and the sweep goes on into the copy.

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
from datetime import datetime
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
#: The run files among them: stored at the URL once.
_RUN_FILE = re.compile(r"runs/[0-9a-f]{16}\.h5")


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


def open_store(url: str, *, sweep: bool = False) -> Store:
    """The :class:`~sandpic.sweep.store.Store` of the local copy of ``url``'s results
    folder, brought up to date unless a sweep on this machine is using it, that sends what
    it writes to ``url``; the copy stays in this process's use (its lock) until the
    store's :meth:`Mirror.close`, or until the store is gone. ``sweep``: the store of a
    ``sweep run``: what the copy holds that the URL lacks is sent first, and a file that
    cannot be sent is held in the copy (module docstring)."""
    from sandpic.sweep.store import Store

    mirror = Mirror(url, hold=sweep)
    mirror.use()
    if sweep:
        mirror.send_unsent()
    return Store(mirror.cache, mirror=mirror)


class Mirror:
    """The link between the results folder at ``url`` and its local copy (module
    docstring): the :class:`~sandpic.sweep.store.Remote` of the copy's store."""

    def __init__(self, url: str, *, hold: bool = False) -> None:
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
        self.hold = hold  # a file that cannot be sent is held in the copy, not an error
        #: Why the URL could not be written, once it could not (one line); None while it can.
        self.lost: str | None = None
        #: The copy's files that the URL does not hold as they are, by name, in order.
        self.unsent: dict[str, None] = {}
        #: Run files another writer had stored at the URL first, whose file replaced ours.
        self.adopted = 0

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
        fetch, unsent = [], []
        for name, seen in there.items():
            synced, local = before.get(name), _local_key(self.cache / name)
            if synced == (seen, local):
                continue
            if synced is not None and synced[0] == seen and local is not None:
                unsent.append(name)  # changed here since; the URL's is the one last seen
            else:
                fetch.append(name)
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
            if name in there:
                continue
            if name in before:  # the URL had it, and no longer has it
                (self.cache / name).unlink(missing_ok=True)
            else:  # it never reached the URL
                unsent.append(name)
        self.seen = there
        self.unsent = dict.fromkeys(sorted(unsent, key=_send_order))
        entries = {
            name: before[name] if name in self.unsent else (seen, _local_key(self.cache / name))
            for name, seen in there.items()
        }
        lines = "".join(
            json.dumps([name, *entry]) + "\n" for name, entry in sorted(entries.items())
        )
        write_atomic(self.log, lambda tmp: tmp.write_text(lines))

    def send_unsent(self) -> None:
        """Send the copy's files that the URL does not hold as they are (:attr:`unsent`):
        what a sweep that lost the URL held, or what the last update found. With
        :attr:`hold`, a failure leaves them (and :attr:`lost` says why)."""
        self.lost = None
        for name in list(self.unsent):
            path = self.cache / name
            if path.exists():
                self.put(path)
            else:
                self.unsent.pop(name)

    def put(self, path: Path) -> None:
        """Send the local copy's file ``path`` to the URL, whole; a run file the URL did
        not hold when last seen only if it still does not, else the URL's replaces it here
        (module docstring). With :attr:`hold`, a file that cannot be sent is held in the
        copy (:attr:`unsent`), and so is every file after it until :meth:`send_unsent`."""
        name = self._name(path)
        if self.lost is not None:
            self.unsent[name] = None
            return
        try:
            self._send(name, path)
        except SceneError as exc:
            if not self.hold:
                raise
            self.lost = str(exc)
            self.unsent[name] = None
            return
        self.unsent.pop(name, None)

    def _send(self, name: str, path: Path) -> None:
        target = self._remote(name)
        once = _RUN_FILE.fullmatch(name) is not None and name not in self.seen
        if self.whole_puts:

            def put() -> bool:
                try:
                    self.fs.put_file(str(path), target, mode="create" if once else "overwrite")
                except FileExistsError:
                    return False
                return True

        else:
            folder, _, base = f"{self.root}/{name}".rpartition("/")
            temp = f"{folder}/.{base}.{os.getpid()}.tmp"

            def put() -> bool:
                self.fs.makedirs(folder, exist_ok=True)
                if once and self.fs.exists(target):
                    return False
                self.fs.put_file(str(path), temp)
                self.fs.mv(temp, target)
                return True

        placed = self._call(f"write {name}", put)
        self.fs.invalidate_cache(target)  # a listing kept from before does not have it
        info = self._call(f"read {name}", lambda: self.fs.info(target))
        if not placed:  # another writer's: it replaces ours here
            temp_path = path.with_name(f".{path.name}.{os.getpid()}.url.tmp")
            self._call(f"read {name}", lambda: self.fs.get_file(target, str(temp_path)))
            os.replace(temp_path, path)
            self.adopted += 1
        self._note(name, _identity(info), _local_key(path))

    def remove(self, path: Path) -> None:
        """Remove the file ``path`` of the local copy from the URL, if it is there. With
        :attr:`hold`, one that cannot be removed stays there (the next update brings it
        back into the copy)."""
        name = self._name(path)
        self.unsent.pop(name, None)
        if self.lost is not None:
            return
        if name in self.seen:
            target = self._remote(name)

            def remove() -> None:
                if self.fs.exists(target):
                    self.fs.rm_file(target)

            try:
                self._call(f"remove {name}", remove)
            except SceneError as exc:
                if not self.hold:
                    raise
                self.lost = str(exc)
                return
            self._note(name, None, None)

    def unsent_runs(self) -> int:
        """How many run files the copy holds that the URL does not (:attr:`unsent`)."""
        return sum(_RUN_FILE.fullmatch(name) is not None for name in self.unsent)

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


def _send_order(name: str) -> tuple[bool, str]:
    """The run files first: a dataset or plan sent before them would name runs not there."""
    return (not name.startswith("runs/"), name)


def _local_key(path: Path) -> str | None:
    """What a file of the copy is (size and modification time), None if it is missing."""
    try:
        st = path.stat()
    except OSError:
        return None
    return f"{st.st_size}:{st.st_mtime_ns}"


def _identity(info: dict[str, Any]) -> str:
    """What a file at the URL is, for telling whether it changed: its size, and its ETag
    or modification time (in seconds, to the microsecond, whether given as a number or a
    datetime)."""
    keys = ("ETag", "etag", "mtime", "LastModified", "created")
    tag = next((info[k] for k in keys if info.get(k)), None)
    if isinstance(tag, datetime):  # as a listing has it where a file's info has a datetime
        tag = tag.timestamp()
    if isinstance(tag, float):
        tag = f"{tag:.6f}"
    return f"{info.get('size')}:{tag}"
