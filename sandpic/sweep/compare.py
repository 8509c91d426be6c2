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
from sandpic.sweep.spec import value_text
from sandpic.sweep.store import METRICS

__all__ = ["at_flip", "compare", "flatten", "formations", "summary"]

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


def at_flip(ds: xr.Dataset, flip: int) -> xr.Dataset:
    """A run as it stood after flip ``flip`` (from 1): that flip's picture and surface as
    ``image`` and ``surface`` (a run of one flip is its own flip 1). The grain states and
    metrics stay the run's."""
    if "flip" not in ds.dims:
        return ds
    view = ds.assign(image=ds.flip_image.sel(flip=flip, drop=True))
    if "flip_surface" in ds:
        view = view.assign(surface=ds.flip_surface.sel(flip=flip, drop=True))
    view.attrs = {**ds.attrs, "flip": flip}
    return view


def formations(ds: xr.Dataset) -> list[tuple[NDArray[np.uint8], NDArray[np.uint8]]]:
    """A run's formation as :func:`sandpic.frames.write_animation` animates it: a run of one
    flip, its recorded frames and its picture; a run of several, each flip's frames (none
    where the run recorded none) and that flip's picture."""
    if "flip" not in ds.dims:
        return [(ds.frames.values, ds.image.values)]
    pictures = ds.flip_image.values
    if "frames" not in ds:
        empty = np.zeros((0, *pictures.shape[1:]), np.uint8)
        return [(empty, picture) for picture in pictures]
    owner = ds.frame_flip.values
    return [(ds.frames.values[owner == k + 1], p) for k, p in enumerate(pictures)]


def compare(a: xr.Dataset, b: xr.Dataset, out: Path) -> dict[str, Any]:
    """Write ``side-by-side.png``, ``difference.png``, ``profiles.png`` and
    ``report.json`` into ``out``; returns the report.

    The runs are A and B: each picture of ``side-by-side.png`` is headed by its letter,
    its run id and its values of the parameters that differ, and so is each profile in the
    legend of ``profiles.png`` (both PNGs also carry those labels as their ``Description``
    text). The report's ``warnings`` say when A and B are the same run, or runs of
    different windows (their pictures are then padded to the larger, their profiles
    compared over the columns they share)."""
    out.mkdir(parents=True, exist_ok=True)
    pa_params = flatten(json.loads(a.attrs["params"]))
    pb_params = flatten(json.loads(b.attrs["params"]))
    parameters = {
        key: {"a": pa_params.get(key), "b": pb_params.get(key)}
        for key in sorted(set(pa_params) | set(pb_params))
        if pa_params.get(key) != pb_params.get(key)
    }
    labels = {
        side: [f"{side.upper()}  run {ds.attrs['run_id']}" + _flip_label(ds)]
        + [f"{key} = {value_text(pair[side])}" for key, pair in parameters.items()]
        for side, ds in (("a", a), ("b", b))
    }
    none = np.zeros(0)  # a run of a sweep that kept no surface
    sa = a.surface.values if "surface" in a else none
    sb = b.surface.values if "surface" in b else none
    width = min(sa.shape[0], sb.shape[0])
    warnings = []
    if a.attrs["run_id"] == b.attrs["run_id"]:
        warnings.append(f"A and B are the same run ({a.attrs['run_id']}): nothing differs")
    ha, wa = a.image.shape[:2]
    hb, wb = b.image.shape[:2]
    if (ha, wa) != (hb, wb):
        warnings.append(
            f"the runs have different windows (A {wa} x {ha}, B {wb} x {hb} px): the "
            f"pictures are padded to the larger, the profiles compared over the first "
            f"{width} columns"
        )
    pa, pb = _padded(a.image.values, b.image.values)
    _side_by_side(pa, pb, labels, out / "side-by-side.png")
    magnitude = np.abs(pa.astype(np.int16) - pb.astype(np.int16)).max(axis=2).astype(np.uint8)
    save_png(_difference_picture(magnitude), out / "difference.png")
    _plot_profiles(sa, sb, labels, out / "profiles.png")
    report = {
        "a": a.attrs["run_id"],
        "b": b.attrs["run_id"],
        "labels": {side: "; ".join(lines) for side, lines in labels.items()},
        "warnings": warnings,
        "parameters": parameters,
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


def _flip_label(ds: xr.Dataset) -> str:
    return f", flip {ds.attrs['flip']}" if "flip" in ds.attrs else ""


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


#: Height of a line of the labels above the pictures of ``side-by-side.png``, px.
LINE = 14
#: Parameters named in a picture's label; more are counted ("and 3 more").
LABELLED = 4


def _side_by_side(
    pa: NDArray[np.uint8], pb: NDArray[np.uint8], labels: dict[str, list[str]], path: Path
) -> None:
    """Both pictures side by side, :data:`GAP` apart, each under its label (letter, run
    id, the values that differ; lines cut to the picture's width), written atomically
    with the labels as the PNG's ``Description``."""
    from PIL import Image, ImageDraw, ImageFont
    from PIL.PngImagePlugin import PngInfo

    from sandpic.files import write_atomic

    shown = {side: _shortened(lines) for side, lines in labels.items()}
    top = LINE * max(len(lines) for lines in shown.values()) + GAP
    h, w = pa.shape[:2]
    canvas = Image.new("RGB", (2 * w + GAP, top + h), (255, 255, 255))
    canvas.paste(Image.fromarray(pa), (0, top))
    canvas.paste(Image.fromarray(pb), (w + GAP, top))
    draw = ImageDraw.Draw(canvas)
    font = ImageFont.load_default()
    for left, side in ((0, "a"), (w + GAP, "b")):
        for i, line in enumerate(shown[side]):
            text = _fitted(font, line, w)
            draw.text((left, GAP // 2 + i * LINE), text, fill=(30, 30, 30), font=font)
    info = PngInfo()
    info.add_text("Description", _description(labels))
    write_atomic(path, lambda tmp: canvas.save(tmp, format="PNG", pnginfo=info))


def _shortened(lines: list[str]) -> list[str]:
    """A label's first line and at most :data:`LABELLED` parameters."""
    if len(lines) <= LABELLED + 1:
        return lines
    return [*lines[: LABELLED + 1], f"and {len(lines) - LABELLED - 1} more"]


def _fitted(font: Any, text: str, width: int) -> str:
    """``text`` cut short with an ellipsis to fit ``width`` px."""

    def size(t: str) -> float:
        box = font.getbbox(t)
        return float(box[2] - box[0])

    if size(text) <= width:
        return text
    while text and size(text + "...") > width:
        text = text[:-1]
    return text + "..."


def _description(labels: dict[str, list[str]]) -> str:
    return "\n".join("; ".join(lines) for lines in labels.values())


def _plot_profiles(
    sa: NDArray[np.float64], sb: NDArray[np.float64], labels: dict[str, list[str]], path: Path
) -> None:
    from matplotlib.figure import Figure  # not pyplot: no backend chosen, no figure kept

    fig = Figure(figsize=(8, 3), dpi=100)
    ax = fig.subplots()
    for side, profile in (("a", sa), ("b", sb)):
        ax.plot(profile, label=", ".join(_shortened(labels[side])), lw=1)
    ax.set_xlabel("column (px)")
    ax.set_ylabel("pile height (px)")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, metadata={"Description": _description(labels)})


def _ratio(a: xr.Dataset, b: xr.Dataset, name: str) -> float | None:
    va, vb = float(a[name].item()), float(b[name].item())
    return vb / va if va else None


def _plain(v: Any) -> Any:
    return v.item() if isinstance(v, np.generic) else v
