"""plan.json, the plan as a results folder records it: its text, the check that a
parsed one is a plan as written, and what browsing takes of it (:class:`PlanRuns`)."""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sandpic.sweep.plan import Plan


@dataclass(frozen=True)
class PlanRuns:
    """What browsing needs of a plan: its axes (as plan.json has them), and its runs'
    ids and places on the axes (``places[i, k]``: run ``i``'s point on axis ``k``), in
    plan order."""

    axes: list[dict[str, Any]]
    ids: list[str]
    places: np.ndarray
    fixed: dict[str, Any]  # the sweep's ``set`` values, which every run has

    def values(self, i: int) -> dict[str, Any]:
        """Run ``i``'s values, as plan.json has them: the set ones, then each axis's."""
        values = dict(self.fixed)
        for axis, at in zip(self.axes, self.places[i].tolist(), strict=True):
            values.update(zip(axis["keys"], axis["values"][at], strict=True))
        return values


def _fixed(doc: dict[str, Any]) -> dict[str, Any]:
    """The values every run of plan ``doc`` has beside its axes' (the sweep's ``set``:
    a key is set once, in ``set`` or on one axis), in plan.json's order."""
    runs = doc["runs"]
    keys = {key for axis in doc["axes"] for key in axis["keys"]}
    return {k: v for k, v in runs[0]["values"].items() if k not in keys} if runs else {}


def plan_text(plan: Plan, root: Path) -> str:
    """The text of plan.json for ``plan`` in the results folder ``root``
    (:meth:`Store.write_plan`)."""
    from sandpic.sweep.plan import file_digest

    sweep = plan.sweep
    doc = {
        "sweep": str(sweep.path),
        "scene": str(sweep.scene),
        "description": sweep.description,
        "files": _portable_files(root, sweep.path, sweep.scene, file_digest),
        "axes": [
            {
                "name": a.name,
                "keys": list(a.keys),
                "values": [list(v) for v in a.values],
                "zipped": a.zipped,
            }
            for a in sweep.axes
        ],
    }
    runs = (json.dumps({"id": r.id, "index": list(r.index), "values": r.values}) for r in plan.runs)
    # one line a run: readable, and written by the C encoder (100,000 runs in about 1 s)
    return (
        "{\n"
        + "".join(f" {json.dumps(k)}: {json.dumps(v)},\n" for k, v in doc.items())
        + ' "runs": [\n  '
        + ",\n  ".join(runs)
        + "\n ]\n}\n"
    )


def _portable_files(
    root: Path, sweep: Path, scene: Path, digest: Callable[[Path], str] | None = None
) -> dict[str, str]:
    """Where a sweep's files are, with no path of the machine that ran it: the sweep file
    relative to the results folder ``root``, the base scene relative to the sweep file,
    and (with ``digest``, while the files are there) their contents' hashes."""
    out = {
        "sweep": os.path.relpath(sweep.absolute(), root.absolute()),
        "scene": os.path.relpath(scene.absolute(), sweep.absolute().parent),
    }
    if digest is not None:
        out["sweep_sha256"], out["scene_sha256"] = digest(sweep), digest(scene)
    return out


#: What :meth:`Store.write_plan` writes: the plan's fields, an axis's, a run's, and their types.
_PLAN: dict[str, type] = {
    "sweep": str,
    "scene": str,
    "description": str,
    "axes": list,
    "runs": list,
}
_AXIS: dict[str, type] = {"name": str, "keys": list, "values": list, "zipped": bool}
_RUN: dict[str, type] = {"id": str, "index": list, "values": dict}
_JSON_NAMES = {str: "a string", list: "a list", dict: "an object", bool: "true or false"}


def _plan_problem(doc: Any) -> str | None:
    """What keeps ``doc`` (a parsed plan.json) from being a plan as written, or None."""
    if not isinstance(doc, dict):
        return f"must be an object, got {type(doc).__name__}"
    for key, kind in _PLAN.items():
        if not isinstance(doc.get(key), kind):
            return f"{key}: must be {_JSON_NAMES[kind]}"
    for name, fields in (("axes", _AXIS), ("runs", _RUN)):
        for i, item in enumerate(doc[name]):
            for key, kind in fields.items():
                if not isinstance(item, dict) or not isinstance(item.get(key), kind):
                    return f"{name}[{i}].{key}: must be {_JSON_NAMES[kind]}"
    sizes = [len(axis["values"]) for axis in doc["axes"]]
    if _indices_fit(doc["runs"], sizes):
        return None
    for i, run in enumerate(doc["runs"]):
        index = run["index"]
        if len(index) != len(sizes) or not all(
            type(k) is int and 0 <= k < n for k, n in zip(index, sizes, strict=True)
        ):
            return f"runs[{i}].index: must be a place on the axes, got {index}"
    return None


def _indices_fit(runs: list[dict[str, Any]], sizes: list[int]) -> bool:
    """Whether every run's index is a place on axes of ``sizes`` (whole numbers, one an
    axis, in range), checked as one array; :func:`_plan_problem` names the first that is
    not."""
    if not runs or not sizes:
        return all(r["index"] == [] for r in runs)
    try:
        index = np.array([r["index"] for r in runs])
    except ValueError:  # ragged
        return False
    if index.dtype.kind != "i" or index.shape != (len(runs), len(sizes)):
        return False
    return bool(((index >= 0) & (index < np.array(sizes))).all())
