# dask-jobqueue settings for a SLURM cluster (read by slurm/cluster.py through DASK_CONFIG,
# or copied to ~/.config/dask/jobqueue.yaml). One single-threaded worker process per core.
jobqueue:
  slurm:
    name: sandpic-worker
    cores: 4               # cores per job
    processes: 4           # worker processes per job: one thread each
    memory: 8GiB           # per job
    walltime: "04:00:00"
    queue: null            # your partition, e.g. "compute"
    account: null          # your project account, if the site needs one
    interface: null        # network interface between nodes, e.g. "ib0"
    local-directory: $TMPDIR
    death-timeout: 120
    job-extra-directives: []
    job-script-prologue:
      - source ~/sandpic/.venv/bin/activate   # the same sandpic on every node
