"""Sketch files: the ridge lines and arcs that guide a region's segmentation, read and checked.

A sketch file is JSON::

    {"ridges": [[[x, y], [x, y], ...], ...],
     "arcs":   [[[x, y], [x, y], ...], ...]}

Both keys are required (either list may be empty) and no other key is allowed.
Each entry is a polyline of at least two ``[x, y]`` points in *window* pixels
(origin top-left, ``y`` down). Ridge lines are the long lines suggesting mountain
ridges (drawn from the bottom of the initialization region upward, often
slanted); arcs are the short arc-like curves crossing them, one mountain's profile
each.

The segmentation places its ellipses from them (:mod:`sandpic.segment.sketch`); the scene
checks a scene's sketch files with the same reader when it reads the scene.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

__all__ = ["Sketch", "load_sketch", "parse_sketch"]


@dataclass(frozen=True, eq=False)
class Sketch:
    """Ridge lines and arcs of a sketch, each polyline an ndarray of float64, shape (k, 2)."""

    ridges: tuple[NDArray[np.float64], ...]
    arcs: tuple[NDArray[np.float64], ...]


def parse_sketch(data: object, *, source: str = "sketch") -> Sketch:
    """Validate decoded sketch JSON (see the module docstring); ``source`` names it in errors.

    Examples
    --------
    >>> s = parse_sketch({"ridges": [[[0, 10], [5, 0]]], "arcs": []})
    >>> s.ridges[0].shape, len(s.arcs)
    ((2, 2), 0)
    """
    if not isinstance(data, dict):
        raise ValueError(f"{source}: expected a JSON object with 'ridges' and 'arcs'")
    unknown = sorted(set(data) - {"ridges", "arcs"})
    if unknown:
        raise ValueError(f"{source}: unknown key {unknown[0]!r} (expected 'ridges' and 'arcs')")
    parts: dict[str, tuple[NDArray[np.float64], ...]] = {}
    for key in ("ridges", "arcs"):
        if key not in data:
            raise ValueError(f"{source}: missing key {key!r}")
        lines = data[key]
        if not isinstance(lines, list):
            raise ValueError(f"{source}: {key} must be a list of polylines")
        parts[key] = tuple(_polyline(line, f"{source}: {key}[{i}]") for i, line in enumerate(lines))
    return Sketch(ridges=parts["ridges"], arcs=parts["arcs"])


def _polyline(line: object, where: str) -> NDArray[np.float64]:
    if not isinstance(line, list) or len(line) < 2:
        raise ValueError(f"{where}: expected a list of at least two [x, y] points")
    for j, point in enumerate(line):
        if not (
            isinstance(point, list)
            and len(point) == 2
            and all(
                isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
                for v in point
            )
        ):
            raise ValueError(
                f"{where}[{j}]: expected [x, y] with two finite numbers, got {point!r}"
            )
    return np.array(line, np.float64)


def load_sketch(path: str | Path) -> Sketch:
    """Read a sketch file; any problem raises ValueError naming the file and what is wrong."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"{path}: cannot read sketch: {exc.strerror or exc}") from exc
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(
            f"{path}: invalid JSON at line {exc.lineno} column {exc.colno}: {exc.msg}"
        ) from exc
    return parse_sketch(data, source=str(path))
