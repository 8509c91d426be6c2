"""Parameter sweeps: a sweep file is planned into runs, run on Dask, stored in HDF5.

:mod:`~sandpic.sweep.spec` reads sweep files, :mod:`~sandpic.sweep.plan` expands them
into identified runs, :mod:`~sandpic.sweep.task` is what a worker does for one run,
:mod:`~sandpic.sweep.store` keeps run files and the consolidated dataset, and
:mod:`~sandpic.sweep.runner` drives a Dask cluster through the runs still missing.
"""
