# Dask configuration for sandpic sweeps: the scheduler, the workers and the process that
# runs the sweep read it when DASK_CONFIG points at this folder's file, e.g.
#   export DASK_CONFIG=$PWD/cluster/dask.yaml
# Validated against distributed's own schema by tests/cluster/test_configs.py.
distributed:
  scheduler:
    # A run whose worker died more than this many times (three times) is given up and
    # recorded as failed, "worker died" (KilledWorker); sandpic's --retries cover a run
    # that raised.
    allowed-failures: 2
    # Workers that stop answering for this long are presumed dead; their runs go elsewhere.
    worker-ttl: 5 minutes
    # Runs are seconds to an hour each: no work stealing of long tasks mid-way.
    work-stealing: false
  worker:
    # Worker processes may start children (a run's own process, for its limits).
    daemon: false
    # Memory per worker process (also --memory-limit on `dask worker`): spill is useless
    # for sandpic (a run's data is one picture), so pause, then restart the worker.
    memory:
      target: false
      spill: false
      pause: 0.85
      terminate: 0.95
    # A worker that loses its scheduler for this long shuts itself down.
    lifetime:
      duration: null
  nanny:
    # Not set in the workers' environment (Dask's nanny sets it to 65536 by default, to hand
    # freed memory back to the system at once): under it glibc stops raising its mmap
    # threshold, and every large array a run frees and allocates again is mapped and
    # page-faulted in afresh (a full-size run took 1.6 times as long as alone;
    # benchmarks/results/alone_sweep.md).
    pre-spawn-environ:
      MALLOC_TRIM_THRESHOLD_: null
    # Thread pools of the numerical libraries: one thread per worker process.
    environ:
      OMP_NUM_THREADS: 1
      MKL_NUM_THREADS: 1
      OPENBLAS_NUM_THREADS: 1
  comm:
    timeouts:
      connect: 30s
      tcp: 120s
    retry:
      count: 3
  dashboard:
    link: "http://{host}:{port}/status"
