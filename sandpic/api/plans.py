"""Planning a sweep from Python: :func:`plan_sweep`, and the :class:`SweepPlan` it returns.

A sweep is a sweep file (TOML, :mod:`sandpic.sweep.spec`) or the same tables as a dict;
planning it resolves, checks, identifies and costs every run, and runs nothing
(``sandpic sweep plan`` prints the same plan).
"""

from __future__ import annotations

import html
import json
import math
import os
import tomllib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sandpic.scene import SceneError
from sandpic.sweep.plan import Plan, Run
from sandpic.sweep.plan import plan_sweep as expand
from sandpic.sweep.spec import load_sweep, palette_name, sweep_of
from sandpic.sweep.store import disk_bytes, size_text

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["SweepPlan", "plan_sweep", "sweep_toml"]

#: The name a sweep given as a dict goes by in messages.
DICT_LABEL = "<sweep dict>"
#: Runs a plan's HTML table shows at most (the first and last halves of a larger plan).
SHOWN = 40


@dataclass(frozen=True, repr=False)
class SweepPlan:
    """Every run of a sweep, resolved and identified, with its estimated cost and disk.

    Made by :func:`plan_sweep`; :func:`sandpic.run_sweep` runs it. In a notebook it shows
    as a table of its runs (ids, axis values, grains, estimated seconds).

    Attributes
    ----------
    plan : sandpic.sweep.plan.Plan
        The runs in the order of the sweep's grid (the last axis varies fastest).
    tables : dict or None
        The sweep's tables when it was given as a dict or with values to set, its
        ``set`` holding them (written out as the results folder's ``sweep.toml`` when it
        runs, the sweep file the folder records); None for a sweep file as it is.
    """

    plan: Plan
    tables: dict[str, Any] | None = None

    @property
    def name(self) -> str:
        """The sweep's name: its file's stem (``results/<name>`` is where it runs by
        default)."""
        return self.plan.sweep.name

    @property
    def path(self) -> Path:
        """The sweep file (for a dict, :data:`DICT_LABEL`)."""
        return self.plan.sweep.path

    @property
    def runs(self) -> tuple[Run, ...]:
        """The runs, in grid order."""
        return self.plan.runs

    @property
    def ids(self) -> list[str]:
        """The run ids, in grid order."""
        return [r.id for r in self.plan.runs]

    @property
    def keys(self) -> list[str]:
        """The dotted keys of the sweep's axes, in the sweep's order."""
        return [k for axis in self.plan.sweep.axes for k in axis.keys]

    @property
    def estimate(self) -> float:
        """Estimated CPU-seconds of every run (:func:`sandpic.sweep.cost.estimate_seconds`)."""
        return self.plan.estimate

    @property
    def disk(self) -> int:
        """Bytes the run files and ``sweep.h5`` take at most, as the sweep's ``keep``
        keeps them."""
        files, dataset = disk_bytes(self.plan.runs, self.plan.sweep.keep)
        return files + dataset

    def __len__(self) -> int:
        return len(self.plan.runs)

    def __iter__(self) -> Iterator[Run]:
        return iter(self.plan.runs)

    def summary(self, cores: int | None = None) -> str:
        """One line: runs, estimated CPU-seconds and minutes on ``cores`` workers (default:
        this machine's), disk, as ``sandpic sweep plan`` ends."""
        cores = cores or os.cpu_count() or 1
        files, dataset = disk_bytes(self.plan.runs, self.plan.sweep.keep)
        return (
            f"{len(self)} runs; estimated {self.estimate:,.0f} CPU-seconds "
            f"(~{self.estimate / cores / 60:.1f} min on {cores} workers); disk up to "
            f"{size_text(files + dataset)} (keep = {json.dumps(self.plan.sweep.keep)}: run "
            f"files {size_text(files)}, sweep.h5 {size_text(dataset)})"
        )

    def table(self) -> pd.DataFrame:
        """The runs as a DataFrame indexed by run id: each axis key's value (a palette by
        its short name), ``grains`` and ``estimate`` (seconds on one core)."""
        import pandas as pd

        rows = [
            {**{k: _cell(r.values[k]) for k in self.keys}, "grains": r.grains,
             "estimate": r.estimate}
            for r in self.plan.runs
        ]  # fmt: skip
        frame = pd.DataFrame(rows, index=pd.Index(self.ids, name="id"))
        return frame if rows else frame.reindex(columns=[*self.keys, "grains", "estimate"])

    def __repr__(self) -> str:
        return f"<SweepPlan {self.path}: {self.summary()}>"

    def _repr_html_(self) -> str:
        runs = list(self.plan.runs)
        hidden = 0 if len(runs) <= SHOWN else len(runs) - SHOWN
        if hidden:
            runs = runs[: SHOWN // 2] + runs[-SHOWN // 2 :]
        head = "".join(f"<th>{html.escape(h)}</th>" for h in ["id", *self.keys, "grains",
                                                             "est. s"])  # fmt: skip
        body = []
        for i, r in enumerate(runs):
            if hidden and i == SHOWN // 2:
                body.append(
                    f'<tr><td colspan="{len(self.keys) + 3}">... {hidden:,} more runs</td></tr>'
                )
            cells = [r.id, *(str(_cell(r.values[k])) for k in self.keys), f"{r.grains:,}",
                     f"{r.estimate:.1f}"]  # fmt: skip
            body.append("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in cells) + "</tr>")
        return (
            f"<div><b>sweep {html.escape(self.name)}</b> ({html.escape(str(self.path))}): "
            f"{html.escape(self.summary())}<table><thead><tr>{head}</tr></thead>"
            f"<tbody>{''.join(body)}</tbody></table></div>"
        )


def _cell(v: Any) -> Any:
    """An axis value in a table: a scalar as it is, a palette by its short name, anything
    else as compact JSON."""
    if isinstance(v, str | int | float | bool):
        return v
    return palette_name(v) or json.dumps(v, separators=(",", ":"))


def plan_sweep(sweep: str | os.PathLike[str] | Mapping[str, Any], /, **set: Any) -> SweepPlan:
    """Plan a sweep: every run resolved, checked, identified and costed; nothing runs.

    Parameters
    ----------
    sweep : str, path or dict
        A sweep file (TOML), or its tables as a dict (``{"scene": ..., "grid": {...}}``,
        the ``scene`` relative to the current folder).
    **set
        Values every run shares, by scene key, over the sweep's own ``[set]``: a dotted
        key through a dict, ``**{"window.width": 120}``, or a top-level one,
        ``seed=4``. A key may not also be an axis. A sweep file with values set is
        run as a dict is (:func:`sandpic.run_sweep` needs its ``out``).

    Returns
    -------
    SweepPlan
        The runs with their ids, estimated cost and disk.

    Raises
    ------
    SceneError
        Bad input, in the one line ``sandpic sweep plan`` prints: the file and the place
        in it, and what is wrong.

    Examples
    --------
    >>> import sandpic
    >>> plan = sandpic.plan_sweep({"scene": "sweeps/scenes/fig14-mountains.toml",
    ...                            "grid": {"physics.friction": [0.2, 0.9]}},
    ...                           **{"window.width": 100, "window.init_height": 20})
    >>> len(plan), plan.keys, plan.ids == [r.id for r in plan.runs]
    (2, ['physics.friction'], True)
    >>> sandpic.plan_sweep({"scene": "sweeps/scenes/fig14-mountains.toml",
    ...                     "grid": {"physics.friction": [-1]}})
    Traceback (most recent call last):
    sandpic.scene.SceneError: <sweep dict>: grid.physics.friction[0]: physics.friction: must be >= 0.0, got -1
    """  # noqa: E501
    if isinstance(sweep, Mapping):
        path, tables = Path(DICT_LABEL), _plain(sweep, Path.cwd())
    elif isinstance(sweep, str | os.PathLike):
        spec = load_sweep(os.fspath(sweep))
        if not set:
            return SweepPlan(expand(spec))
        path, tables = spec.path, _plain(_read(spec.path), spec.path.parent)
    else:
        raise SceneError(f"plan_sweep: a sweep file or a dict, got {type(sweep).__name__}")
    spec = sweep_of(tables, path, set)
    if spec.fixed:  # the set values, of the tables and given, as one table
        tables["set"] = dict(spec.fixed)
    return SweepPlan(expand(spec), tables)


def _plain(tables: Mapping[str, Any], base: Path) -> dict[str, Any]:
    """A sweep's tables as plain dicts, its ``scene`` made absolute (from ``base``)."""
    out: dict[str, Any] = json.loads(json.dumps(dict(tables), default=_unknown))
    scene = tables.get("scene")
    if isinstance(scene, str | os.PathLike):
        out["scene"] = str((base / os.fspath(scene)).absolute())
    return out


def _unknown(v: Any) -> Any:
    if isinstance(v, os.PathLike):
        return os.fspath(v)
    if isinstance(v, Mapping):
        return dict(v)
    raise SceneError(f"{DICT_LABEL}: {v!r}: not a value a sweep file can hold")


def _read(path: Path) -> dict[str, Any]:
    from sandpic.scene_file import read_scene_file

    return read_scene_file(path)


def sweep_toml(tables: Mapping[str, Any]) -> str:
    """A sweep's tables as the text of a sweep file (TOML) that reads back as the same
    tables; :class:`SceneError` for a value TOML has no form for.

    >>> print(sweep_toml({"scene": "s.toml", "grid": {"physics.friction": [0.2, 0.9]}}))
    "scene" = "s.toml"
    ["grid"]
    "physics.friction" = [0.2, 0.9]
    <BLANKLINE>
    """
    text = "\n".join(_toml_lines(tables, ())) + "\n"
    if tomllib.loads(text) != tables:
        raise SceneError(f"{DICT_LABEL}: cannot be written as a sweep file (TOML)")
    return text


def _toml_lines(table: Mapping[str, Any], prefix: tuple[str, ...]) -> list[str]:
    lines = [f"{json.dumps(k)} = {_inline(v)}" for k, v in table.items() if not _is_table(v)]
    for k, v in table.items():
        if _is_table(v):
            lines.append("[" + ".".join(json.dumps(p) for p in (*prefix, k)) + "]")
            lines.extend(_toml_lines(v, (*prefix, k)))
    return lines


def _is_table(v: Any) -> bool:
    return isinstance(v, Mapping)


def _inline(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | str):
        return json.dumps(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if v != v else ("inf" if v > 0 else "-inf"))
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_inline(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{" + ", ".join(f"{json.dumps(k)} = {_inline(x)}" for k, x in v.items()) + "}"
    raise SceneError(f"{DICT_LABEL}: {v!r}: not a value a sweep file can hold")
