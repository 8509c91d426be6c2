"""The ``ds.sandpic`` accessor of a sweep's dataset (:func:`sandpic.open_results`): its runs
as a DataFrame, a run's picture, a contact sheet, two runs compared, a catalog written,
and a grid of thumbnails as the accessor's own display in a notebook.

Registered with xarray when this module is imported, which :func:`sandpic.open_results`
and :func:`sandpic.run_sweep` do (so does ``import sandpic.api.accessor``, for a dataset
opened otherwise). Every method works on
the runs of the dataset it is called on: select first (``ds.sel({"colours": "sunset"})
.sandpic.runs()``), and the results folder it was read from gives what the dataset does
not hold (statuses, run files, the plan). Pictures come from the dataset's ``image``
(pictures of different sizes are padded there to the largest).
"""

from __future__ import annotations

import base64
import html
import io
import json
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import xarray as xr
from numpy.typing import NDArray
from PIL import Image

from sandpic.api.results import browse, compare_runs, make_catalog, store_of, where_texts
from sandpic.scene import SceneError
from sandpic.sweep.spec import palette_name
from sandpic.sweep.store import METRICS

if TYPE_CHECKING:
    import pandas as pd

    from sandpic.sweep.catalog_entries import Grid
    from sandpic.sweep.store import Store

__all__ = ["Comparison", "SandpicAccessor"]

#: Runs the accessor's display shows at most, and the width of its thumbnails, px.
SHOWN = 36
THUMB = 120

#: A run: an id (or an unambiguous prefix of one), or a selection of one point of the
#: dataset by axis key (``{"physics.friction": 0.4, "colours": "sunset"}``).
RunRef = str | Mapping[str, Any]


@dataclass(frozen=True, repr=False)
class Comparison:
    """Two runs compared (:meth:`SandpicAccessor.compare`): the report ``sandpic compare
    --json`` prints, and its pictures.

    Attributes
    ----------
    report : dict
        Run ids, the parameters that differ, the metrics of both and B over A, the
        height profiles' difference, the fraction of pixels that differ, warnings.
    side_by_side, difference, profiles : PIL.Image.Image
        The two pictures headed by their labels; the per-pixel difference; both height
        profiles plotted.
    folder : pathlib.Path or None
        Where the files were written (``out``), or None (they were kept in memory only).
    """

    report: dict[str, Any]
    side_by_side: Image.Image
    difference: Image.Image
    profiles: Image.Image
    folder: Path | None = field(default=None)

    def __repr__(self) -> str:
        p = self.report["pixels"]["differing_fraction"]
        return f"<Comparison {self.report['a']} / {self.report['b']}: {p:.1%} of pixels differ>"

    def _repr_html_(self) -> str:
        r = self.report
        rows = [("run", r["a"], r["b"], "")]
        for key, pair in r["parameters"].items():
            rows.append((key, _text(pair["a"]), _text(pair["b"]), ""))
        for name, m in r["metrics"].items():
            ratio = f"{m['b_over_a']:.3g}" if m["b_over_a"] is not None else ""
            rows.append((name, _text(m["a"]), _text(m["b"]), ratio))
        table = "".join(
            "<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>"
            for row in rows
        )
        warnings = "".join(f"<p>warning: {html.escape(w)}</p>" for w in r["warnings"])
        return (
            f"<div>{warnings}{_img(self.side_by_side, width=None)}"
            f"<table><thead><tr><th></th><th>A</th><th>B</th><th>B/A</th></tr></thead>"
            f"<tbody>{table}</tbody></table>"
            f"<p>height profiles: relative L1 {r['profiles']['relative_l1']:.4f}; pixels "
            f"differing: {r['pixels']['differing_fraction']:.1%}</p></div>"
        )


@xr.register_dataset_accessor("sandpic")
class SandpicAccessor:
    """``ds.sandpic``: the runs of a sweep's dataset, browsed, pictured, compared and
    catalogued (module docstring). In a notebook it shows as a grid of the runs'
    thumbnails, labelled by their axis values."""

    def __init__(self, ds: xr.Dataset) -> None:
        self._ds = ds

    # ------------------------------------------------------------------ the runs

    def runs(
        self,
        *,
        where: Mapping[str, Any] | Sequence[str] | None = None,
        sort: str | None = None,
        reverse: bool = False,
    ) -> pd.DataFrame:
        """The runs of this dataset as ``sandpic browse`` lists them, one row each, with
        every metric (as ``--json`` has them).

        Parameters
        ----------
        where : dict or list of str, optional
            Keep the runs with these values: ``{key: value}``, ``{key: slice(lo, hi)}``
            (inclusive; either end None), or ``--where`` texts (``"key=lo..hi"``), on any
            axis key, ``status``, ``model`` or metric.
        sort : str, optional
            Sort by this key (runs without a value for it last).
        reverse : bool, default False
            Sort in descending order.

        Returns
        -------
        pandas.DataFrame
            Indexed by run id: the axis values (palettes by their short name),
            ``status``, ``error``, ``model`` and the metrics (NaN where not stored), and
            the key sorted by when it is none of them (a value every run shares).
        """
        import pandas as pd

        store = self._store()
        rows, _ = browse(store, where_texts(where), sort, reverse=reverse, ids=self._ids())
        axes = [k for axis in store.plan_runs().axes for k in axis["keys"]]
        sorted_by = [sort] if sort else []
        fields = list(
            dict.fromkeys(["id", *axes, "status", "error", "model", *METRICS, *sorted_by])
        )
        frame = pd.DataFrame([{k: _cell(r.get(k)) for k in fields} for r in rows], columns=fields)
        return frame.set_index("id")

    def picture(self, run: RunRef | None = None, /) -> Image.Image:
        """One run's picture.

        Parameters
        ----------
        run : str or dict, optional
            A run id (or an unambiguous prefix of one), or a selection of one point by
            axis key (``{"physics.friction": 0.4, "colours": "sunset"}``). Default: the
            one run of a dataset selected down to one.

        Returns
        -------
        PIL.Image.Image
            The picture, RGB.

        Raises
        ------
        SceneError
            No such run in this dataset, or one not stored (failed, missing).
        """
        return Image.fromarray(self._picture(self._one(run)))

    def contact_sheet(
        self,
        *,
        rows: str | None = None,
        cols: str | None = None,
        where: Mapping[str, Any] | Sequence[str] | None = None,
        width: int = 240,
    ) -> Image.Image:
        """The runs' pictures on a grid with labelled rows and columns, as ``sandpic
        catalog`` draws its contact sheet.

        Parameters
        ----------
        rows, cols : str, optional
            The axes along the rows and the columns (default: the last axis that varies
            along the columns, the others along the rows).
        where : dict or list of str, optional
            Only these runs (as :meth:`runs` takes it).
        width : int, default 240
            Width of a cell, px.

        Returns
        -------
        PIL.Image.Image
            The sheet; a run not stored is a grey cell with its status.
        """
        from sandpic.sweep.catalog_sheet import contact_sheet

        grid = self._grid(rows, cols, where)
        shape = self._ds.image.shape
        aspect = shape[-3] / shape[-2] if shape[-2] else 1.0
        pictures = self._pictures_of(grid)
        return Image.fromarray(contact_sheet(grid, pictures.get, aspect, cell_width=width))

    def compare(
        self,
        a: RunRef,
        b: RunRef,
        /,
        *,
        out: str | Path | None = None,
        flip: int | None = None,
    ) -> Comparison:
        """Two runs side by side, and what differs, as ``sandpic compare A B`` does.

        Parameters
        ----------
        a, b : str or dict
            The runs, as :meth:`picture` takes them.
        out : str or path, optional
            Also write ``side-by-side.png``, ``difference.png``, ``profiles.png`` and
            ``report.json`` there (outside the results folder).
        flip : int, optional
            Compare this flip of each run (from 1; default the last).

        Returns
        -------
        Comparison
            The report and the pictures.
        """
        root = self._store().root
        ids = self._one(a), self._one(b)
        if out is not None:
            folder = Path(out)
            report = compare_runs(*ids, folder, results=[root], flip=flip)
            return _comparison(report, folder, keep=folder)
        with tempfile.TemporaryDirectory() as tmp:
            report = compare_runs(*ids, Path(tmp), results=[root], flip=flip)
            return _comparison(report, Path(tmp), keep=None)

    def catalog(
        self,
        out: str | Path,
        /,
        *,
        rows: str | None = None,
        cols: str | None = None,
        where: Mapping[str, Any] | Sequence[str] | None = None,
        pdf: bool = False,
    ) -> Path:
        """Write the catalog of these runs into ``out``, as ``sandpic catalog`` does: a
        contact sheet, an offline HTML catalog, pattern tiles, formation animations, and
        with ``pdf`` a pattern book.

        Parameters
        ----------
        out : str or path
            The folder to write (outside the results folder).
        rows, cols, where
            As :meth:`contact_sheet` takes them.
        pdf : bool, default False
            Also write ``pattern-book.pdf``.

        Returns
        -------
        pathlib.Path
            The catalog's ``index.html``.
        """
        out = Path(out)
        make_catalog(
            self._store(), out, rows=rows, cols=cols, where=where_texts(where), pdf=pdf,
            ids=self._ids(),
        )  # fmt: skip
        return out / "index.html"

    # ------------------------------------------------------------------ display

    def __repr__(self) -> str:
        try:
            return f"<sandpic results {self._store().name}: {len(self._ids())} runs>"
        except SceneError as exc:
            return f"<sandpic accessor: {exc}>"

    def _repr_html_(self) -> str | None:
        try:
            return self._thumbnails()
        except SceneError:  # not a sweep's dataset: the plain repr says why
            return None

    def _thumbnails(self) -> str:
        """The runs' thumbnails on the grid of their axes (at most :data:`SHOWN`)."""
        store = self._store()
        grid = self._grid(None, None, None)
        cells = [c for row in grid.cells for c in row if c is not None]
        states: dict[str, int] = {}
        for c in cells:
            states[c["status"]] = states.get(c["status"], 0) + 1
        counts = ", ".join(f"{n} {s}" for s, n in states.items())
        head = (
            f"<p><b>sandpic results</b> {html.escape(store.name)}: {len(cells)} runs "
            f"({html.escape(counts)})</p>"
        )
        shown = 0
        body = []
        cols = "".join(f"<th>{html.escape(label)}</th>" for label in grid.col_labels)
        body.append(f"<tr><th></th>{cols}</tr>")
        for label, row in zip(grid.row_labels, grid.cells, strict=True):
            if shown >= SHOWN:
                break
            tds = []
            for record in row:
                if record is None:
                    tds.append("<td></td>")
                    continue
                shown += 1
                if record["status"] == "done":
                    thumb = _img(Image.fromarray(self._picture(record["id"])), width=THUMB)
                else:
                    thumb = html.escape(record["status"])
                tds.append(
                    f'<td style="text-align:center">{thumb}<br><code>'
                    f"{html.escape(record['id'][:8])}</code></td>"
                )
            body.append(f"<tr><th>{html.escape(label)}</th>{''.join(tds)}</tr>")
        more = f"<p>... {len(cells) - shown} more runs</p>" if shown < len(cells) else ""
        return f"<div>{head}<table>{''.join(body)}</table>{more}</div>"

    # ------------------------------------------------------------------ helpers

    def _store(self) -> Store:
        return store_of(self._ds)

    def _ids(self) -> list[str]:
        """The ids of this dataset's runs."""
        if "run_id" not in self._ds:
            raise SceneError("this dataset has no run_id: not a sweep's dataset")
        return [str(i) for i in np.asarray(self._ds.run_id.values).ravel().tolist() if i]

    def _one(self, run: RunRef | None) -> str:
        """The id of the one run ``run`` names in this dataset (:meth:`picture`)."""
        if run is None or isinstance(run, Mapping):
            ds = self._ds if run is None else _selected(self._ds, run)
            ids = [str(i) for i in np.asarray(ds.run_id.values).ravel().tolist() if i]
            if len(ids) != 1:
                given = "the dataset" if run is None else f"the selection {_shown(run)}"
                raise SceneError(f"{given} holds {len(ids)} runs; pick one")
            return ids[0]
        if not isinstance(run, str):
            raise SceneError(f"{run!r}: not a run id or a selection")
        found = [i for i in self._ids() if i.startswith(run)] if run else []
        if not found:
            raise SceneError(f"{run}: no run of this dataset has this id")
        if len(found) > 1:
            raise SceneError(f"{run}: ambiguous prefix: {', '.join(sorted(found))}")
        return found[0]

    def _place(self, run_id: str) -> dict[str, int]:
        """Where the run is on this dataset's dimensions."""
        ids = np.asarray(self._ds.run_id.values)
        at = np.argwhere(ids == run_id)
        return {str(d): int(i) for d, i in zip(self._ds.run_id.dims, at[0], strict=True)}

    def _picture(self, run_id: str) -> NDArray[np.uint8]:
        point = self._ds.isel(self._place(run_id))
        status = str(point.status.values)
        if status != "done":
            error = str(point.error.values)
            why = f" ({error})" if error else ""
            raise SceneError(f"run {run_id}: {status}, no picture{why}")
        return np.asarray(point.image.values, dtype=np.uint8)

    def _grid(
        self, rows: str | None, cols: str | None, where: Mapping[str, Any] | Sequence[str] | None
    ) -> Grid:
        from sandpic.sweep.catalog import layout

        store = self._store()
        records, _ = browse(store, where_texts(where), ids=self._ids())
        if not records:
            raise SceneError(f"{store.name}: no run matches {' '.join(where_texts(where))}")
        axes = {axis["name"]: tuple(axis["keys"]) for axis in store.read_plan()["axes"]}
        return layout(records, axes, row=rows, col=cols)

    def _pictures_of(self, grid: Grid) -> dict[str, NDArray[np.uint8]]:
        return {
            c["id"]: self._picture(c["id"])
            for row in grid.cells
            for c in row
            if c is not None and c["status"] == "done"
        }


def _selected(ds: xr.Dataset, where: Mapping[str, Any]) -> xr.Dataset:
    """``ds.sel(where)``, or one line naming what is not in it."""
    for key in where:
        if key not in ds.dims and key not in ds.coords:
            axes = ", ".join(map(str, ds.run_id.dims))
            raise SceneError(f"{key}: not an axis of this dataset (axes: {axes})")
    try:
        return ds.sel(dict(where))
    except (KeyError, ValueError) as exc:
        raise SceneError(f"selection {_shown(where)}: not in this dataset ({exc})") from None


def _shown(where: Mapping[str, Any]) -> str:
    return ", ".join(f"{k}={_text(v)}" for k, v in where.items())


def _cell(v: Any) -> Any:
    """A record's value in a DataFrame: a palette by its short name, None as NaN for
    numbers, anything else not scalar as compact JSON."""
    if v is None:
        return np.nan
    if isinstance(v, str | int | float | bool):
        return v
    return palette_name(v) or json.dumps(v, separators=(",", ":"))


def _text(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if v is None:
        return ""
    return str(_cell(v))


def _img(image: Image.Image, *, width: int | None) -> str:
    """An ``<img>`` holding the picture as PNG, ``width`` px wide (None: as it is)."""
    if width is not None and image.width > width:
        image = image.resize((width, max(1, round(image.height * width / image.width))))
    buffer = io.BytesIO()
    image.save(buffer, format="PNG")
    data = base64.b64encode(buffer.getvalue()).decode()
    return f'<img src="data:image/png;base64,{data}" alt="run picture">'


def _comparison(report: dict[str, Any], folder: Path, *, keep: Path | None) -> Comparison:
    def load(name: str) -> Image.Image:
        with Image.open(folder / name) as image:
            return image.convert("RGB")

    return Comparison(
        report, load("side-by-side.png"), load("difference.png"), load("profiles.png"), keep
    )
