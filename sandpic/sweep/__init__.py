"""Parameter sweeps: a sweep file is planned into runs, run on Dask, stored in HDF5.

:mod:`~sandpic.sweep.spec` reads sweep files, :mod:`~sandpic.sweep.plan` expands them
into identified runs, :mod:`~sandpic.sweep.task` is what a worker does for one run (with
:mod:`~sandpic.sweep.limits` for a run's timeout and memory limit),
:mod:`~sandpic.sweep.store` keeps run files and the consolidated dataset, and
:mod:`~sandpic.sweep.runner` drives a Dask cluster through the runs still missing. Reading
results: :mod:`~sandpic.sweep.browse` (tables, filters, ids), :mod:`~sandpic.sweep.compare`
(one run's summary, two runs side by side) and :mod:`~sandpic.sweep.catalog` (contact
sheets, HTML catalogs, seamless tiles).
"""
