"""Running a plan on Dask: one task per missing run, results stored as they arrive.

Without a scheduler address, an embedded :class:`distributed.LocalCluster` (worker
processes with one thread each, as many as cores, listening on 127.0.0.1; each run's
engine may use the cores the workers leave, ``NUMBA_NUM_THREADS`` = cores // workers, so
that workers times engine threads never exceed the cores: a run's result does not depend
on it); with one, a running Dask scheduler (whose workers set their own). Each run is a
task keyed by its id (a run is computed once however many sweeps ask for it at a time),
handed to the scheduler in batches so that at most ``window`` are in flight;
a run that raised is tried ``retries`` times more, and one whose worker died goes to
another worker (up to Dask's ``distributed.scheduler.allowed-failures``; past it, the run
fails with "worker died"). ``timeout`` and ``memory_mib`` limit each run
(:mod:`sandpic.sweep.limits`). A worker that shares the results folder (it finds the
probe file this process writes there, :meth:`Store.open_probe`) writes the run files of
its runs (:mod:`sandpic.sweep.task`), keeping what the sweep's ``keep`` asks, and returns
its report (:class:`~sandpic.sweep.store.Stored`), so that the process running the sweep
need not read the file back; a worker that does not ships each run file back whole, and
this process stores it (:meth:`Store.receive`). The progress line and ``delivery.json``
(for ``sweep status``) say which it was. This process writes the plan, the failure
records and the consolidated dataset, brought up to date with the runs that ended every
``refresh`` seconds (less often when that takes over a tenth of the time) and at the
end. A sweep that would not fit on the results folder's disk is refused before anything
runs (:meth:`Store.check_room`). A scheduler lost mid-sweep (killed, or out of reach for
longer than the client's reconnection) ends the sweep with :class:`SchedulerLost`, once
what is stored is laid out in the dataset: a rerun against a new scheduler runs only what
is missing (workers that outlived their scheduler may still have stored a few). A disk
that fills mid-sweep (a worker, or this process, cannot write) ends it likewise, with
:class:`DiskFull`: the runs in flight are cancelled, no file is left half-written under its
name (every file is written under a temporary name and renamed), the last dataset stays
whole, and a rerun once there is room runs only what is missing. Results at a URL whose
service goes out of reach mid-sweep (:mod:`sandpic.sweep.remote`) go on into its local
copy, and the files not sent are sent once more at the end; if the URL still cannot be
written, the sweep ends with :class:`URLLost` once every run has ended: the next ``sweep
run`` sends what the URL lacks and runs none of it again.
"""

from __future__ import annotations

import errno
import logging
import math
import os
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from typing import Any

import dask
from distributed import Client, Future, LocalCluster, as_completed
from distributed.comm import CommClosedError
from distributed.scheduler import KilledWorker

from sandpic.files import no_space
from sandpic.scene import SceneError
from sandpic.sweep.errors import SweepError
from sandpic.sweep.plan import Plan, Run
from sandpic.sweep.quiet import QuietWorkers
from sandpic.sweep.store import CORRUPT, DONE, Shipped, Store, Stored
from sandpic.sweep.task import execute

__all__ = ["DiskFull", "Outcome", "SchedulerLost", "URLLost", "delivery_text", "run_plan"]

#: Seconds to reach a scheduler given by address before giving up.
CONNECT_TIMEOUT = 10
#: Runs in flight at most (handed to the scheduler and not yet ended).
WINDOW = 1000
#: Seconds between fetches of the results of the runs that ended meanwhile.
GATHER_EVERY = 0.25
#: The failure of a run whose worker reported its file written, where this process does
#: not find it: the worker sees another folder at that path (and its probe file too).
LOST = (
    "the worker reported its run file written, but it is not in {folder} as this process "
    "sees it: the worker sees another folder at that path"
)
#: The states of a task that has ended (any other, once it had: its worker died holding
#: its result, and the scheduler computes it again).
ENDED = frozenset({"finished", "error", "cancelled"})
#: ``report(line, final)``: progress and messages for the user.
Report = Callable[[str, bool], None]
#: ``tally(done, failed, total)``: runs done and failed of the runs to run, for a progress
#: bar; given, it is called where the progress line would be reported.
Tally = Callable[[int, int, int], None]


class SchedulerLost(SweepError):
    """The sweep's scheduler went away mid-sweep; the message is one line for the user:
    what is stored, and how to go on."""


class DiskFull(SweepError):
    """The results folder's disk filled mid-sweep; the message is one line for the user:
    what is stored, and how to go on."""


class URLLost(SweepError):
    """The URL of the results went out of reach mid-sweep, and was still out of reach at
    its end; the message is one line for the user: what is stored in the local copy, what
    of it the URL lacks, and how to go on."""


@dataclass(frozen=True)
class Outcome:
    """What one ``sweep run`` did."""

    planned: int
    skipped: int  # already stored
    done: int
    failed: int


def run_plan(
    plan: Plan,
    store: Store,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    client: Client | None = None,
    retries: int = 1,
    timeout: float | None = None,
    memory_mib: float | None = None,
    refresh: float = 30.0,
    window: int = WINDOW,
    report: Report | None = None,
    tally: Tally | None = None,
    ship: bool = False,
) -> Outcome:
    """Run every planned run that the store does not hold yet, at most ``window`` of
    them handed to the scheduler at a time: on the cluster of ``client`` (left open), of
    the scheduler at ``scheduler``, or of an embedded one of ``workers`` processes.
    ``ship``: every worker ships its run files back, even one that shares the folder (to
    measure what shipping costs)."""
    say = report or (lambda line, final: None)
    table = store.table([r.id for r in plan.runs])
    todo = [r for r, state in zip(plan.runs, table.state, strict=True) if state != DONE]
    skipped = len(plan.runs) - len(todo)
    corrupt = [r.id for r, state in zip(plan.runs, table.state, strict=True) if state == CORRUPT]
    if corrupt:
        say(f"{len(corrupt)} unreadable run files, run again: {', '.join(corrupt)}", True)
    if skipped:
        say(f"{skipped} of {len(plan.runs)} runs already stored; {len(todo)} to run", True)
    if not todo:
        store.write_plan(plan)
        store.write_dataset()
        return _sent(plan, store, Outcome(len(plan.runs), skipped, 0, 0))
    store.check_room(plan, todo)
    try:
        with _client(workers, scheduler, client) as connected:  # now the folder is written
            store.write_plan(plan)
            say(f"Dask dashboard: {connected.dashboard_link}", True)
            token = store.open_probe()
            submit = _Submitter(
                connected,
                store,
                todo,
                window=window,
                retries=retries,
                timeout=timeout,
                memory_mib=memory_mib,
                keep=plan.sweep.keep,
                probe="" if ship else token,  # no probe file has an empty token
            )
            progress = _Progress(len(todo), say, _Running(connected), tally)
            known: dict[str, Stored] = {}
            try:
                _collect(submit, store, progress, refresh, known)
            except KeyboardInterrupt:  # keep what is stored, laid out, for the next run
                with suppress(SceneError):  # a URL out of reach: the interrupt is the news
                    store.write_delivery(progress.written, progress.shipped)
                    store.write_dataset(known=known)
                raise
            except (CommClosedError, OSError, TimeoutError) as exc:
                if no_space(exc):  # stop what still runs; what is stored is laid out below
                    submit.cancel()
                    with suppress(OSError, SceneError):
                        store.write_dataset(known=known)
                    raise
                if connected.status == "running" and not isinstance(exc, CommClosedError):
                    raise  # not the scheduler's connection
                address = scheduler if client is None else _address(client)
                raise _lost(address, plan, store, progress, known, exc) from None
            finally:
                store.probe_path(token).unlink(missing_ok=True)
            store.write_delivery(progress.written, progress.shipped)
            progress.show(final=True)
        store.remove_leftovers(r.id for r in todo)
        store.write_dataset(known=known)
    except OSError as exc:  # a worker's run, or this process, found no room
        if not no_space(exc):
            raise
        if scheduler is None and client is None:  # the embedded cluster is gone: no
            # worker writes any more
            with suppress(OSError):
                store.remove_leftovers(r.id for r in todo)
        raise _full(plan, store, exc) from None
    return _sent(plan, store, Outcome(len(plan.runs), skipped, progress.done, progress.failed))


class _Submitter:
    """Hands the runs to the scheduler in batches, at most ``window`` in flight: a batch
    of ``window // 2`` more whenever half of them have ended, so that the workers never
    run dry and neither the scheduler nor this process holds a task per run of a large
    sweep at once."""

    def __init__(
        self,
        client: Client,
        store: Store,
        todo: list[Run],
        *,
        window: int,
        retries: int,
        timeout: float | None,
        memory_mib: float | None,
        keep: str = "grains",
        probe: str | None = None,
    ) -> None:
        self.client, self.todo = client, todo
        self.keep, self.probe = keep, probe
        self.root = str(store.root.resolve())
        self.batch = max(1, window // 2)
        self.retries, self.timeout, self.memory_mib = retries, timeout, memory_mib
        self.next = 0
        self.in_flight: dict[Future, Run] = {}
        self.ended = as_completed()

    def cancel(self) -> None:
        """Cancel every run in flight."""
        self.client.cancel(list(self.in_flight))
        self.in_flight.clear()

    def top_up(self) -> None:
        """Submit the next batches while no more than a batch is in flight."""
        while len(self.in_flight) <= self.batch and self.next < len(self.todo):
            runs = self.todo[self.next : self.next + self.batch]
            self.next += len(runs)
            futures = self.client.map(
                execute,
                [self.root] * len(runs),
                [str(run.scene.source) for run in runs],
                [run.values for run in runs],
                [run.id for run in runs],
                key=[f"sandpic-run-{run.id}" for run in runs],
                retries=self.retries,
                pure=False,
                timeout=self.timeout,
                memory_mib=self.memory_mib,
                keep=self.keep,
                probe=self.probe,
            )
            for future, run in zip(futures, runs, strict=True):
                self.in_flight[future] = run
                self.ended.add(future)

    def __iter__(self) -> Iterator[tuple[Future, Run, Any]]:
        """Each run as it ends, with its result (or, for a failed run, ``None``), topping
        up as they end, until every run has ended. The results of the runs that ended
        since the last time are fetched in one call, at most every ``GATHER_EVERY``
        seconds: one request to the scheduler per run took as much CPU on a 2-core
        machine as a short run's writing of its file."""
        self.top_up()
        last = -math.inf
        while self.in_flight:
            time.sleep(max(0.0, last + GATHER_EVERY - time.monotonic()))
            ended = []
            for future in self.ended.next_batch(block=True):
                if future.status in ENDED:
                    ended.append(future)
                else:  # its result was lost with its worker since: it is computed again
                    self.ended.add(future)
            last = time.monotonic()
            finished = [f for f in ended if f.status == "finished"]
            results = dict(zip(finished, self.client.gather(finished), strict=True))
            for future in ended:
                yield future, self.in_flight.pop(future), results.get(future)
            self.top_up()


def _collect(
    submit: _Submitter,
    store: Store,
    progress: _Progress,
    refresh: float,
    known: dict[str, Stored],
) -> None:
    """Record each run as it ends (its report into ``known``); bring the dataset up to
    date now and then."""
    next_refresh = time.monotonic() + refresh
    lost = None
    for future, run, result in submit:
        stored = store.receive(result) if isinstance(result, (Stored, Shipped)) else None
        if store.mirror is not None and store.mirror.lost not in (None, lost):
            lost = store.mirror.lost
            progress.say(f"{lost}; the sweep goes on into the local copy {store.root}", True)
        if isinstance(result, Stored) and stored is None:  # written where we do not see
            store.write_failure(run.id, LOST.format(folder=store.runs))
            progress.failed += 1
        elif future.status == "finished":  # the worker stored it and reported it, or shipped it
            progress.done += 1
            if stored is not None:
                known[run.id] = stored
                progress.shipped += stored.shipped
                progress.written += not stored.shipped
        else:
            exc = future.exception()
            if no_space(exc):  # no room for its file, nor for the others': stop
                raise OSError(errno.ENOSPC, f"a worker could not write run {run.id}: {exc}")
            store.write_failure(run.id, _reason(exc))
            progress.failed += 1
        future.release()
        progress.show()
        if time.monotonic() > next_refresh:  # at most a tenth of the time on the dataset
            began = time.monotonic()
            store.write_dataset(known=known)
            known.clear()  # in the dataset's index now
            next_refresh = time.monotonic() + max(refresh, 9 * (time.monotonic() - began))


def _lost(
    scheduler: str | None,
    plan: Plan,
    store: Store,
    progress: _Progress,
    known: dict[str, Stored],
    exc: BaseException,
) -> SchedulerLost:
    """The sweep's end when its scheduler went away: what is stored laid out in the
    dataset, and the one line that says so."""
    with suppress(SceneError, OSError):  # a URL out of reach too: the scheduler is the news
        store.write_delivery(progress.written, progress.shipped)
        store.write_dataset(known=known)
    stored = int((store.table([r.id for r in plan.runs]).state == DONE).sum())
    where = f"at {scheduler}" if scheduler else "of the embedded cluster"
    why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return SchedulerLost(
        f"lost the scheduler {where} mid-sweep ({type(exc).__name__}: {why}); "
        f"{stored} of {len(plan.runs)} runs stored in {store.name}, every one kept: start "
        "a scheduler and run the same command again to run the "
        f"{len(plan.runs) - stored} missing"
    )


def _sent(plan: Plan, store: Store, outcome: Outcome) -> Outcome:
    """``outcome``, once what the local copy of a URL holds is at the URL too (one more
    try, if the URL went out of reach mid-sweep); else :class:`URLLost`."""
    mirror = store.mirror
    if mirror is None or mirror.lost is None:
        return outcome
    mirror.send_unsent()
    if mirror.lost is None:
        return outcome
    stored = int((store.table([r.id for r in plan.runs]).state == DONE).sum())
    missing = len(plan.runs) - stored
    unsent = mirror.unsent_runs()
    why = mirror.lost.removeprefix(f"{mirror.url}: ")
    raise URLLost(
        f"lost {mirror.url} mid-sweep ({why}); {stored} of {len(plan.runs)} runs stored in "
        f"its local copy {store.root}, {unsent} of them not sent there yet, every one kept: "
        f"run the same command again once {mirror.url} can be reached to send what it "
        "lacks (no stored run is run again)"
        + (f" and run the {missing} missing" if missing else "")
    )


def _full(plan: Plan, store: Store, exc: OSError) -> DiskFull:
    """The sweep's end when the results folder's disk is full: the one line that says what
    is stored and how to go on."""
    stored = int((store.table([r.id for r in plan.runs]).state == DONE).sum())
    return DiskFull(
        f"the disk of {store.name} is full ({os.strerror(errno.ENOSPC)}): {stored} of "
        f"{len(plan.runs)} runs stored, every one kept and none half-written; make room "
        f"there and run the same command again to run the {len(plan.runs) - stored} missing"
    )


def _reason(exc: BaseException) -> str:
    """A failed run's record: its exception, or how often its worker died under it."""
    if isinstance(exc, KilledWorker):
        return (
            f"worker died: {exc.allowed_failures + 1} workers died running it (Dask's "
            f"distributed.scheduler.allowed-failures is {exc.allowed_failures})"
        )
    return f"{type(exc).__name__}: {exc}"


def _address(client: Client) -> str | None:
    """The address of the scheduler of a client given by the caller, for messages."""
    with suppress(Exception):  # a client whose scheduler has gone may not know it
        return str(client.scheduler.address)
    return None


@contextmanager
def _client(
    workers: int | None, scheduler: str | None, given: Client | None = None
) -> Iterator[Client]:
    """The client ``given`` (left open), a client of the scheduler at ``scheduler``, or
    of an embedded cluster."""
    if given is not None:
        yield given
        return
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError, ValueError, TypeError) as exc:  # TypeError: no TLS set up
            raise SceneError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
        with client:
            yield client
        return
    cores = os.cpu_count() or 1
    n_workers = workers or cores
    with (
        dask.config.set(
            {
                "distributed.worker.daemon": False,  # runs may have a process of their own
                # Dask's nanny starts workers with MALLOC_TRIM_THRESHOLD_=65536 (to hand
                # freed memory back at once); glibc then stops raising its mmap threshold,
                # and every large array a run frees and allocates again is mapped and
                # page-faulted in afresh: fig14 under three_layer took 1.6 times as long
                # (benchmarks/results/alone_sweep.md). None: the variable is not set.
                "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
            }
        ),
        LocalCluster(
            n_workers=n_workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address="127.0.0.1:0",
            env={"NUMBA_NUM_THREADS": str(max(1, cores // n_workers))},
            # the nannies' and workers' warnings (a worker restarted as the disk filled, a
            # run's memory) are the sweep's own lines to report; their errors still print
            silence_logs=logging.ERROR,
        ) as cluster,
        Client(cluster) as client,
    ):
        client.register_plugin(QuietWorkers())  # their output is this process's terminal
        yield client


class _Running:
    """Runs in progress: tasks assigned to each worker, up to its threads (a worker is
    given more than it can run at once); asked of the scheduler at most once a second."""

    def __init__(self, client: Client) -> None:
        self.client = client
        self.asked = -math.inf
        self.count = 0

    def __call__(self) -> int:
        if time.monotonic() - self.asked >= 1.0:
            workers = self.client.scheduler_info()["workers"]
            threads = {w: info["nthreads"] for w, info in workers.items()}
            processing = self.client.processing().items()
            self.count = sum(min(len(keys), threads.get(w, 1)) for w, keys in processing)
            self.asked = time.monotonic()
        return self.count


class _Progress:
    """Runs done, failed, running and remaining, and the time left at the rate so far."""

    def __init__(
        self, total: int, say: Report, running: _Running, tally: Tally | None = None
    ) -> None:
        self.total, self.say, self.running, self.tally = total, say, running, tally
        self.done = self.failed = 0
        self.written = self.shipped = 0  # run files written by the workers, shipped back
        self.start = time.monotonic()

    def show(self, *, final: bool = False) -> None:
        finished = self.done + self.failed
        if self.tally is not None:
            self.tally(self.done, self.failed, self.total)
            return
        running = 0 if final else min(self.running(), self.total - finished)
        elapsed = time.monotonic() - self.start
        left = elapsed / finished * (self.total - finished) if finished else float("nan")
        bar = "#" * (30 * finished // self.total)
        self.say(
            f"runs [{bar:<30}] {self.done} done, {self.failed} failed, {running} running, "
            f"{self.total - finished - running} remaining, {elapsed:.0f} s, ~{left:.0f} s left"
            f"{delivery_text(self.written, self.shipped)}",
            final,
        )


def delivery_text(written: int, shipped: int) -> str:
    """How run files reached the results folder, for the progress line and ``sweep
    status``: ``""`` before the first."""
    if written and shipped:
        return f"; {written} written by the workers, {shipped} shipped back"
    if shipped:
        return "; shipped back (the workers do not share the results folder)"
    if written:
        return "; written by the workers (shared results folder)"
    return ""
