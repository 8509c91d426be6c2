"""One stored run on its own (``show``) or two side by side (``compare``).

:func:`summary` is a run's grain-state summary, metrics and provenance, as plain data.
:func:`compare` writes the two pictures side by side, a difference picture, both height
profiles in one plot, and a report of what differs: parameters, metrics, profiles, pixels.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import NDArray

from sandpic.grains import Layer
from sandpic.render import save_png
from sandpic.sweep.store import METRICS

__all__ = ["compare", "flatten", "summary"]

#: Gap between the two pictures of ``side-by-side.png``, px.
GAP = 8


def summary(ds: xr.Dataset) -> dict[str, Any]:
    """A run's grains (counts by class, colour and layer; extent), metrics, provenance.
    A run of a sweep that kept no grain states (``keep``) has only its grain count, and
    its pile height when it kept the surface."""
    attrs = dict(ds.attrs)
    if "grain_x" not in ds:
        grains: dict[str, Any] = {"count": int(ds["grains"].item()), "kept": attrs.get("keep")}
        if "surface" in ds:
            grains["pile_height_max"] = float(ds.surface.max()) if ds.surface.size else 0.0
        return _summary(ds, attrs, grains)
    x, y = ds.grain_x.values, ds.grain_y.values

    def counts(name: str, labels: list[str]) -> dict[str, int]:
        found = np.bincount(ds[name].values, minlength=len(labels))
        return {label: int(n) for label, n in zip(labels, found, strict=False)}

    grains = {
        "count": int(x.shape[0]),
        "by_class": counts("grain_class", ["S1", "S2", "S3", "S4"]),
        "by_colour": counts("grain_colour", ["C1", "C2", "C3", "C4"]),
        "by_layer": counts("grain_layer", [layer.name.lower() for layer in Layer]),
        "x_range": [float(x.min()), float(x.max())] if x.size else [],
        "y_range": [float(y.min()), float(y.max())] if y.size else [],
        "pile_height_max": float(ds.surface.max()) if ds.surface.size else 0.0,
    }
    return _summary(ds, attrs, grains)


def _summary(ds: xr.Dataset, attrs: dict[str, Any], grains: dict[str, Any]) -> dict[str, Any]:
    return {
        "id": attrs.get("run_id"),
        "values": json.loads(attrs.get("values", "{}")),
        "grains": grains,
        "metrics": {name: ds[name].item() for name in METRICS},
        "provenance": {
            key: json.loads(v) if key in ("params", "libraries") else _plain(v)
            for key, v in attrs.items()
            if key not in ("run_id", "values")
        },
    }


def compare(a: xr.Dataset, b: xr.Dataset, out: Path) -> dict[str, Any]:
    """Write ``side-by-side.png``, ``difference.png``, ``profiles.png`` and
    ``report.json`` into ``out``; returns the report."""
    out.mkdir(parents=True, exist_ok=True)
    pa, pb = _padded(a.image.values, b.image.values)
    gap = np.full((pa.shape[0], GAP, 3), 255, np.uint8)
    save_png(np.concatenate([pa, gap, pb], axis=1), out / "side-by-side.png")
    magnitude = np.abs(pa.astype(np.int16) - pb.astype(np.int16)).max(axis=2).astype(np.uint8)
    save_png(_difference_picture(magnitude), out / "difference.png")
    none = np.zeros(0)  # a run of a sweep that kept no surface
    sa = a.surface.values if "surface" in a else none
    sb = b.surface.values if "surface" in b else none
    _plot_profiles(sa, sb, str(a.attrs["run_id"]), str(b.attrs["run_id"]), out / "profiles.png")
    pa_params = flatten(json.loads(a.attrs["params"]))
    pb_params = flatten(json.loads(b.attrs["params"]))
    width = min(sa.shape[0], sb.shape[0])
    report = {
        "a": a.attrs["run_id"],
        "b": b.attrs["run_id"],
        "parameters": {
            key: {"a": pa_params.get(key), "b": pb_params.get(key)}
            for key in sorted(set(pa_params) | set(pb_params))
            if pa_params.get(key) != pb_params.get(key)
        },
        "metrics": {
            name: {"a": a[name].item(), "b": b[name].item(), "b_over_a": _ratio(a, b, name)}
            for name in METRICS
        },
        "profiles": {
            "relative_l1": float(
                np.abs(sa[:width] - sb[:width]).sum() / max(np.abs(sa[:width]).sum(), 1e-12)
            ),
            "max_abs_px": float(np.abs(sa[:width] - sb[:width]).max()) if width else 0.0,
            "mean_height_px": {
                "a": float(sa.mean()) if sa.size else None,
                "b": float(sb.mean()) if sb.size else None,
            },
        },
        "pixels": {"differing_fraction": float((magnitude > 0).mean())},
    }
    (out / "report.json").write_text(json.dumps(report, indent=1) + "\n")
    return report


def flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested parameters as dotted keys (list elements by index: ``regions.0.x0``)."""
    out: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            if set(value) == {"path", "sha256"}:  # an input file: its content is what counts
                out[name] = value["sha256"]
            else:
                out.update(flatten(value, f"{name}."))
        elif isinstance(value, list) and value and all(isinstance(v, Mapping) for v in value):
            for i, item in enumerate(value):
                out.update(flatten(item, f"{name}.{i}."))
        else:
            out[name] = value
    return out


def _padded(a: NDArray[np.uint8], b: NDArray[np.uint8]) -> tuple[NDArray[np.uint8], ...]:
    """Both pictures on white canvases of the larger one's size."""
    h, w = max(a.shape[0], b.shape[0]), max(a.shape[1], b.shape[1])
    out = []
    for p in (a, b):
        canvas = np.full((h, w, 3), 255, np.uint8)
        canvas[: p.shape[0], : p.shape[1]] = p
        out.append(canvas)
    return out[0], out[1]


def _difference_picture(magnitude: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """White where the pictures agree, red as deep as the largest channel difference."""
    out = np.full((*magnitude.shape, 3), 255, np.uint8)
    fade = (255 - magnitude.astype(np.int16) // 2 - 127 * (magnitude > 0)).astype(np.uint8)
    out[..., 1] = fade
    out[..., 2] = fade
    return out


def _plot_profiles(
    sa: NDArray[np.float64], sb: NDArray[np.float64], a: str, b: str, path: Path
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 3), dpi=100)
    ax.plot(sa, label=f"a {a}", lw=1)
    ax.plot(sb, label=f"b {b}", lw=1)
    ax.set_xlabel("column (px)")
    ax.set_ylabel("pile height (px)")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _ratio(a: xr.Dataset, b: xr.Dataset, name: str) -> float | None:
    va, vb = float(a[name].item()), float(b[name].item())
    return vb / va if va else None


def _plain(v: Any) -> Any:
    return v.item() if isinstance(v, np.generic) else v
