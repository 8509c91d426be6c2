"""The variables of run files and of ``sweep.h5``: the metrics a run records, the CF
attributes that describe every variable, and the units of the sweep axes' scene keys."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # imported where used: browsing reads no dataset
    import xarray as xr

#: Scalar metrics of a run, as stored.
METRICS = ("wall_time", "deposit_time", "steps", "body_steps", "grains", "peak_memory_mib")

#: The CF attributes of the variables of run files and of ``sweep.h5``
#: (:func:`describe`): ``long_name`` on every one; ``units`` on every number that is a
#: quantity (px for surfaces and positions, s for times, MiB for memory, 1 for counts
#: and colour values); ``flag_values`` and ``flag_meanings`` on the code variables
#: instead; text variables carry only their ``long_name`` (CF gives text no units).
VARIABLES: dict[str, dict[str, Any]] = {
    "image": {"long_name": "picture of the window, 8-bit red, green, blue", "units": "1"},
    "frames": {"long_name": "the window during the pile's formation, 8-bit RGB", "units": "1"},
    "flip": {"long_name": "pour of the run, 1 the first (the frame turned over between)"},
    "frame_flip": {"long_name": "flip a frame of the formation belongs to", "units": "1"},
    "flip_image": {"long_name": "picture of the window after each flip, 8-bit RGB", "units": "1"},
    "flip_surface": {
        "long_name": "pile surface height per window column after each flip, above the floor",
        "units": "px",
    },
    "y": {"long_name": "window row, down from the top edge", "units": "px"},
    "x": {"long_name": "window column, right from the left edge", "units": "px"},
    "rgb": {"long_name": "colour channel: red, green, blue"},
    "grain_x": {"long_name": "grain centre at rest, from the window's left edge", "units": "px"},
    "grain_y": {
        "long_name": "grain centre at rest, down from the window's top edge",
        "units": "px",
    },
    "grain_class": {
        "long_name": "grain class (size and density, Sec. 4.1)",
        "flag_values": [0, 1, 2, 3],
        "flag_meanings": "S1 S2 S3 S4",
    },
    "grain_colour": {
        "long_name": "grain colour, index into the scene's palette",
        "flag_values": [0, 1, 2, 3],
        "flag_meanings": "C1 C2 C3 C4",
    },
    "grain_layer": {
        "long_name": "layer the grain ended in (Sec. 8)",
        "flag_values": [0, 1, 2],
        "flag_meanings": "dynamic static fixed",
    },
    "release_index": {"long_name": "position of the grain in the release order", "units": "1"},
    "surface": {
        "long_name": "pile surface height per window column, above the floor",
        "units": "px",
    },
    "wall_time": {"long_name": "wall time of the run, initialization to picture", "units": "s"},
    "deposit_time": {"long_name": "wall time of the deposit model alone", "units": "s"},
    "steps": {"long_name": "solver steps", "units": "1"},
    "body_steps": {"long_name": "grains simulated, summed over the solver steps", "units": "1"},
    "grains": {"long_name": "grains in the picture", "units": "1"},
    "peak_memory_mib": {"long_name": "peak resident memory of the run's process", "units": "MiB"},
    "status": {"long_name": "state of the run: done, failed, corrupt or missing"},
    "error": {"long_name": "why the run failed, or why its file is unreadable"},
    "run_id": {"long_name": "run id: hash of the run's resolved scene"},
    "model": {"long_name": "deposit model that made the run"},
}
#: Units of scene keys (the last part of a dotted key) that are not plain numbers; a
#: key ending in ``_mm`` is in mm, one in ``_deg`` in degrees, the rest have units 1.
_KEY_UNITS = {
    **dict.fromkeys(
        ("width", "height", "init_height", "x", "y", "cell_width", "cell_height"), "px"
    ),
    **dict.fromkeys(("semi_major", "min_semi_major", "separator"), "px"),
    "mm_per_px": "mm",
    "density": "g cm-3",
    "gravity": "m s-2",
    "step_seconds": "s",
    "static_speed": "m s-1",
}


def key_units(key: str) -> str:
    """The units of a dotted scene key's values: ``key_units("physics.outlet_width_mm")
    == "mm"``, ``key_units("segmentation.semi_major") == "px"``, and ``"1"`` for plain
    numbers (friction, seed)."""
    last = key.rsplit(".", 1)[-1]
    if last.endswith("_mm"):
        return "mm"
    if last.endswith("_deg"):
        return "degree"
    return _KEY_UNITS.get(last, "1")


def describe(ds: xr.Dataset) -> xr.Dataset:
    """Put the CF attributes of :data:`VARIABLES` on the variables of ``ds`` that it
    names (in place; returns ``ds``), the flag values in each variable's own type."""
    for name, attrs in VARIABLES.items():
        if name in ds.variables:
            var = ds[name]
            var.attrs.update(attrs)
            if "flag_values" in attrs:
                var.attrs["flag_values"] = np.array(attrs["flag_values"], dtype=var.dtype)
    return ds


def metric_text(name: str, v: float | None) -> str:
    """A metric of :data:`METRICS` with its units (:data:`VARIABLES`), rounded as a reader
    wants it: ``metric_text("wall_time", 0.0683) == "0.07 s"``, ``"1,200"`` grains,
    ``"212 MiB"``, ``"-"`` for none."""
    if v is None or not math.isfinite(v):
        return "-"
    units = VARIABLES[name]["units"]
    if units == "1":
        return f"{round(v):,}"
    if units == "s":
        digits = 2 if abs(v) < 10 else 1 if abs(v) < 100 else 0
        return f"{v:,.{digits}f} s"
    return f"{v:,.{1 if abs(v) < 10 else 0}f} {units}"
