"""The results folder of a sweep: run files, failures, the plan and the consolidated dataset.

::

    DIR/plan.json             the sweep's axes and runs (ids, indices, values), JSON
    DIR/runs/<id>.h5          one finished run (netCDF-4/HDF5, written through xarray)
    DIR/runs/<id>.error.json  why the last attempt at a run failed
    DIR/sweep.h5              every run on the sweep's axes, and the index of the runs
    DIR/delivery.json         how the last sweep run's run files came: written by the
                              workers, or shipped back to the sweep's process

Every file has one writer: a run file the worker process that ran it
(:mod:`sandpic.sweep.task`) when that worker shares the folder, else the process running
the sweep, to which the worker ships it whole (:class:`Shipped`); the others the process
running the sweep. Every file is written to a temporary name of its writer's in the same
folder and renamed when complete, so a reader sees a whole file or none, and no HDF5
file is ever open for writing in two processes. A store may be the local copy of a
results folder at a URL (:mod:`sandpic.sweep.remote`): each file it writes or removes is
then written or removed there too (a sweep's store holds in the copy what it cannot send,
for the next sweep to send). Files here
are data: JSON and HDF5, never unpickled or evaluated; a run id is 16 hex digits, so it
cannot name a path outside the folder.

A run file holds the picture ``image (y, x, rgb)``; the pile height profile
``surface (column)``; the grain states ``grain_x``, ``grain_y``, ``grain_class``,
``grain_colour``, ``grain_layer``, ``release_index`` along ``grain``; ``frames (frame, y,
x, rgb)`` of its formation when the scene records them (``rendering.frame_cycles``; of
every flip in turn, ``frame_flip (frame)`` saying whose); with ``flips`` > 1, every
flip's picture and surface, ``flip_image (flip, y, x, rgb)`` and ``flip_surface (flip,
column)`` (``image``, ``surface`` and the grain states are the last flip's, the times and
steps summed over the flips); the metrics
``wall_time``, ``deposit_time``, ``steps``, ``body_steps``, ``grains``, ``peak_memory_mib``;
and its provenance as attributes (``run_id``, ``values``, ``params``, ``seed``, ``model``,
``keep``, versions, commit, host, start and end times).
A sweep's ``keep`` leaves out the grain states (``surface``) or the surface too
(``image``). Input files are recorded in ``params`` by their path relative to the base
scene file and their content's hash.

The consolidated dataset has one dimension per sweep axis (a grid key, or a zip group
with one coordinate per key), with ``image``, ``surface``, the metrics, ``status``
(``done``, ``failed``, ``corrupt`` or ``missing``), ``error``, ``model`` and ``run_id`` on
them. Missing points are filled (black picture, NaN metrics), not dropped; pictures of
different sizes are padded to the largest. Each run's picture is one compressed chunk
(:meth:`Store.open_dataset` opens it lazily). Beside the netCDF variables, the HDF5 group
:data:`INDEX` (which xarray does not read) holds one row per run in plan order: id,
place, status, error, model, metrics, sizes, and what its status was read from (the run
file or failure record, by inode, size and modification time). Bringing the dataset up
to date (:meth:`Store.write_dataset`) and reading the runs' states (:meth:`Store.table`:
``browse``, ``status``, resuming) list the runs folder once and read only the files that
are not the ones the index records; the rest comes from the index, and the pictures are
copied as their compressed chunks. The index also records the plan it was made from
(plan.json's inode, size and modification time, the axes and the ``set`` values, in its
``plan`` attribute): while plan.json is that file, browsing takes the plan from there and
does not parse plan.json (:meth:`Store.plan_runs`).

Both kinds of file follow the CF conventions that other tools read (``ncdump -h``,
``h5ls -r``): every variable has a ``long_name``, every quantity its ``units`` and every
code its ``flag_values`` and ``flag_meanings`` (:data:`VARIABLES`, the axes by
:func:`key_units`). ``sweep.h5``'s global attributes name the sweep file relative to the
results folder and the base scene relative to the sweep file, with their contents'
hashes (``sweep_sha256``, ``scene_sha256``): no absolute path of the machine that ran it.

The package holds, a module each: :mod:`~sandpic.sweep.store.folder` the
:class:`Store` and where its files are; :mod:`~sandpic.sweep.store.variables` the
metrics and CF attributes; :mod:`~sandpic.sweep.store.runs` run files and their
reports; :mod:`~sandpic.sweep.store.plan_file` plan.json;
:mod:`~sandpic.sweep.store.table` and :mod:`~sandpic.sweep.store.status` the runs'
states and how they are read; :mod:`~sandpic.sweep.store.index` the index;
:mod:`~sandpic.sweep.store.dataset` the consolidated dataset;
:mod:`~sandpic.sweep.store.disk` the disk a sweep takes.
"""

from sandpic.sweep.store.disk import DATASET_RUN_BYTES as DATASET_RUN_BYTES
from sandpic.sweep.store.disk import GRAIN_BYTES as GRAIN_BYTES
from sandpic.sweep.store.disk import RUN_FILE_BYTES as RUN_FILE_BYTES
from sandpic.sweep.store.disk import disk_bytes, size_text
from sandpic.sweep.store.folder import Remote, Store
from sandpic.sweep.store.index import INDEX as INDEX
from sandpic.sweep.store.plan_file import PlanRuns as PlanRuns
from sandpic.sweep.store.runs import SHIPPED_IMAGE_BYTES as SHIPPED_IMAGE_BYTES
from sandpic.sweep.store.runs import RunFile, Shipped, Stored, ship
from sandpic.sweep.store.table import CORRUPT as CORRUPT
from sandpic.sweep.store.table import DONE as DONE
from sandpic.sweep.store.table import FAILED as FAILED
from sandpic.sweep.store.table import MISSING as MISSING
from sandpic.sweep.store.table import STATES, Table
from sandpic.sweep.store.variables import METRICS, VARIABLES, describe, key_units
from sandpic.sweep.store.variables import metric_text as metric_text

__all__ = [
    "METRICS",
    "STATES",
    "VARIABLES",
    "Remote",
    "RunFile",
    "Shipped",
    "Store",
    "Stored",
    "Table",
    "describe",
    "disk_bytes",
    "key_units",
    "ship",
    "size_text",
]
