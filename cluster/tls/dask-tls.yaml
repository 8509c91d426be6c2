# Dask over TLS, for a cluster whose machines talk across a network: every connection
# encrypted and authenticated by certificates of one certificate authority.
# Make the files with tls/make-certs.sh, copy them to every machine (same paths), then
#   export DASK_CONFIG=cluster/tls/dask-tls.yaml
#   dask scheduler --host 0.0.0.0 --protocol tls --dashboard-address 127.0.0.1:8787
#   dask worker tls://SCHEDULER_HOST:8786 --nthreads 1 --dashboard-address 127.0.0.1:0
#   sandpic sweep run FILE --scheduler tls://SCHEDULER_HOST:8786
distributed:
  comm:
    require-encryption: true
    default-scheme: tls
    tls:
      min-version: 1.2
      ca-file: /etc/sandpic/tls/ca.pem
      scheduler:
        cert: /etc/sandpic/tls/node.pem
        key: /etc/sandpic/tls/node-key.pem
      worker:
        cert: /etc/sandpic/tls/node.pem
        key: /etc/sandpic/tls/node-key.pem
      client:
        cert: /etc/sandpic/tls/node.pem
        key: /etc/sandpic/tls/node-key.pem
  nanny:
    # As cluster/dask.yaml: MALLOC_TRIM_THRESHOLD_ not set in the workers' environment, where
    # it made a full-size run take 1.6 times as long (benchmarks/results/alone_sweep.md).
    pre-spawn-environ:
      MALLOC_TRIM_THRESHOLD_: null
