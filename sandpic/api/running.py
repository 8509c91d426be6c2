"""Running a sweep from Python: :func:`run_sweep` on a Dask client of the caller's or on
an embedded cluster, with progress as a bar in a notebook or as lines in a terminal.

``sandpic sweep run`` is :func:`execute` with the command line's options; every check of
them is here, so that both refuse bad input with the same one line
(:class:`~sandpic.scene.SceneError`), and a sweep stopped mid-way raises the same
:class:`~sandpic.sweep.errors.SweepError` line.
"""

from __future__ import annotations

import os
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sandpic.api.plans import SweepPlan, plan_sweep, sweep_toml
from sandpic.scene import SceneError
from sandpic.sweep.errors import SweepError
from sandpic.sweep.store import Store

if TYPE_CHECKING:
    import xarray as xr
    from distributed import Client

    from sandpic.sweep.runner import Outcome

__all__ = ["TABLES_FILE", "LineReporter", "execute", "outcome_line", "run_sweep"]

#: The sweep file a results folder holds for a sweep given as tables (a dict, or a file
#: with values set): the sweep file its plan records.
TABLES_FILE = "sweep.toml"


def run_sweep(
    sweep: SweepPlan | str | os.PathLike[str],
    /,
    *,
    out: str | os.PathLike[str] | None = None,
    client: Client | str | None = None,
    workers: int | None = None,
    retries: int = 1,
    timeout: float | None = None,
    memory_limit: float | None = None,
    progress: bool = True,
) -> xr.Dataset:
    """Run what is missing of a sweep on Dask, and return its consolidated dataset.

    Each run is one Dask task; its file is stored under ``out/runs/`` as it ends, and
    ``out/sweep.h5`` is kept up to date. A second call with the same sweep and ``out``
    runs only what is missing, failed or new (resumes).

    Parameters
    ----------
    sweep : SweepPlan, str or path
        A plan (:func:`sandpic.plan_sweep`) or a sweep file.
    out : str or path, optional
        The results folder, or an fsspec URL (``s3://bucket/prefix``). Default
        ``results/<sweep name>``; a sweep given as a dict or with values set
        (:func:`sandpic.plan_sweep`) needs one: its tables are written there as
        ``sweep.toml`` (before the cluster starts), the sweep file the folder records.
    client : distributed.Client or str, optional
        A client of the cluster to run on (left open), or a scheduler's address. Default:
        an embedded ``LocalCluster`` of ``workers`` single-threaded processes, closed at
        the end.
    workers : int, optional
        Worker processes of the embedded cluster (default: one per core).
    retries : int, default 1
        Times a run that raised is tried again.
    timeout : float, optional
        Seconds a run may take; then it is stopped and recorded as failed.
    memory_limit : float, optional
        MiB a run may take; likewise.
    progress : bool, default True
        Show progress: a ``tqdm.auto`` bar in a notebook (tqdm installed), else the
        command line's lines on standard error; and a last line of what is stored.

    Returns
    -------
    xarray.Dataset
        The results, opened lazily as :func:`sandpic.open_results` opens them. Failed
        runs are there with ``status`` "failed" and their ``error``.

    Raises
    ------
    SceneError
        Bad input (the sweep, an option, ``out``), before anything is written.
    SweepError
        The scheduler went away or the disk filled mid-sweep; every run stored is kept.
    """
    from sandpic.api.dataset import open_results

    say: Callable[[str, bool], None] | None = None
    tally = None
    if progress:
        bar = _NotebookBar.make()
        say, tally = (LineReporter(), None) if bar is None else (bar.say, bar.tally)
    store, outcome = execute(
        sweep,
        out=out,
        client=client,
        workers=workers,
        retries=retries,
        timeout=timeout,
        memory_limit=memory_limit,
        report=say,
        tally=tally,
    )
    try:
        if say is not None:
            say(outcome_line(store, outcome), True)
        where = store.name
    finally:
        store.close()
    return open_results(where)


def execute(
    sweep: SweepPlan | str | os.PathLike[str],
    *,
    out: str | os.PathLike[str] | None = None,
    client: Client | str | None = None,
    workers: int | None = None,
    retries: int = 1,
    timeout: float | None = None,
    memory_limit: float | None = None,
    report: Callable[[str, bool], None] | None = None,
    tally: Callable[[int, int, int], None] | None = None,
) -> tuple[Store, Outcome]:
    """:func:`run_sweep`'s work, returning the results folder's store and what was done
    (``sandpic sweep run`` prints it); ``report(line, final)`` and ``tally(done, failed,
    total)`` as :func:`sandpic.sweep.runner.run_plan` has them."""
    from distributed import Client as DaskClient

    from sandpic.sweep.runner import run_plan

    plan = sweep if isinstance(sweep, SweepPlan) else plan_sweep(sweep)  # checked first
    given = client if isinstance(client, DaskClient) else None
    address = client if isinstance(client, str) else None
    if client is not None and given is None and address is None:
        raise SceneError(f"client: a distributed.Client or an address, got {client!r}")
    if workers is not None and workers < 1:
        raise SceneError(f"--workers: must be >= 1, got {workers}")
    if workers is not None and client is not None:
        raise SceneError(
            "--workers: the embedded cluster's size; a --scheduler has its own workers"
        )
    for flag, value in (("--timeout", timeout), ("--memory-limit", memory_limit)):
        if value is not None and not value > 0:
            raise SceneError(f"{flag}: must be > 0, got {value:g}")
    if retries < 0:
        raise SceneError(f"--retries: must be >= 0, got {retries}")
    if out is None and plan.tables is not None:
        raise SceneError(
            f"{plan.path}: --out: a sweep given as a dict or with values set needs a results "
            "folder (out=...), which then holds it as sweep.toml"
        )
    store = results_out(str(out) if out is not None else f"results/{plan.name}")
    if plan.tables is not None:  # the sweep file the results folder records: checked, then
        check_plan_matches(store, store.root / TABLES_FILE)  # written before a cluster starts
        plan = _written(plan, store)
    check_plan_matches(store, plan.path)
    try:
        outcome = run_plan(
            plan.plan,
            store,
            workers=workers,
            scheduler=address,
            client=given,
            retries=retries,
            timeout=timeout,
            memory_mib=memory_limit,
            report=report,
            tally=tally,
        )
    except SweepError as exc:
        raise type(exc)(f"{plan.path}: {exc}") from None
    return store, outcome


def _written(plan: SweepPlan, store: Store) -> SweepPlan:
    """A plan of a sweep given as tables, planned again from them written into the results
    folder as ``sweep.toml`` (the same runs and ids: an id is its scene's)."""
    from sandpic.files import write_atomic

    assert plan.tables is not None
    text = sweep_toml(plan.tables)
    path = store.root / TABLES_FILE
    store.root.mkdir(parents=True, exist_ok=True)
    if not path.exists() or path.read_text(encoding="utf-8") != text:
        write_atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
        if store.mirror is not None:  # beside the plan that names it, at the URL too
            store.mirror.put(path)
    replanned = plan_sweep(path)
    if replanned.ids != plan.ids:  # the ids are the scenes': never, unless a file changed
        raise SceneError(f"{path}: planned other runs than the dict it was written from")
    return SweepPlan(replanned.plan, plan.tables)


def results_out(where: str) -> Store:
    """The store ``--out`` names: a folder this process can write, or the local copy of
    the results folder at an fsspec URL (:mod:`sandpic.sweep.remote`), what it holds that
    the URL lacks sent first."""
    from sandpic.sweep.remote import is_url, open_store

    if is_url(where):
        store: Store = open_store(where, sweep=True)
        return store
    out = Path(where)
    if out.exists() and not out.is_dir():
        raise SceneError(f"{out}: --out: is not a folder")
    made = next(p for p in (out, *out.absolute().parents) if p.exists())  # what exists of it
    if not made.is_dir() or not os.access(made, os.W_OK):
        problem = "is not a folder" if not made.is_dir() else "is not writable"
        raise SceneError(f"{out}: --out: cannot write output: {made} {problem}")
    return Store(out)


def check_plan_matches(store: Store, sweep: Path) -> None:
    """A results folder belongs to one sweep file: refuse to mix another one's runs in."""
    if not store.plan_file.exists():
        return
    recorded = store.read_plan()["sweep"]
    if store.mirror is not None:  # results at a URL: the same sweep file, wherever it is now
        same = Path(recorded).name == sweep.name
    else:
        same = Path(recorded).resolve() == sweep.resolve()
    if not same:
        raise SceneError(f"{store.name}: --out: holds the results of another sweep ({recorded})")


def outcome_line(store: Store, outcome: Outcome) -> str:
    """The last line of a sweep run: what is stored, and where the dataset is."""
    return (
        f"{store.name}: {outcome.skipped + outcome.done} of {outcome.planned} runs stored, "
        f"{outcome.failed} failed; dataset {store.dataset_name}"
    )


class LineReporter:
    """Progress lines to standard error: redrawn on a terminal, every few seconds otherwise."""

    def __init__(self) -> None:
        self.tty = sys.stderr.isatty()
        self.last = 0.0

    def __call__(self, line: str, final: bool) -> None:
        now = time.monotonic()
        if self.tty:
            sys.stderr.write("\r" + line + ("\n" if final else ""))
        elif final or now - self.last >= 5.0:
            sys.stderr.write(line + "\n")
        else:
            return
        self.last = now
        sys.stderr.flush()


class _NotebookBar:
    """In a Jupyter kernel, a ``tqdm.auto`` bar of the runs to run (a widget where
    ipywidgets is installed, a text bar otherwise), and the sweep's messages printed."""

    def __init__(self, tqdm: Any) -> None:
        self.tqdm = tqdm
        self.bar: Any = None

    @classmethod
    def make(cls) -> _NotebookBar | None:
        """A bar, in a Jupyter kernel with tqdm installed; else None."""
        get_ipython = getattr(sys.modules.get("IPython"), "get_ipython", None)
        shell = get_ipython() if get_ipython is not None else None
        if getattr(shell, "kernel", None) is None:  # not in a Jupyter kernel
            return None
        try:
            with warnings.catch_warnings():  # no ipywidgets: the text bar, without a warning
                warnings.simplefilter("ignore")
                from tqdm.auto import tqdm
        except ImportError:
            return None
        return cls(tqdm)

    def say(self, line: str, final: bool) -> None:
        print(line, flush=True)

    def tally(self, done: int, failed: int, total: int) -> None:
        if self.bar is None:
            self.bar = self.tqdm(total=total, unit="run", desc="runs")
        self.bar.update(done + failed - self.bar.n)
        self.bar.set_postfix(done=done, failed=failed, refresh=False)
        if done + failed >= total:
            self.bar.close()
