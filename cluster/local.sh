#!/usr/bin/env bash
# A Dask scheduler and workers on this machine, started by hand with the `dask` command
# line, on 127.0.0.1 only. For local use and for the fault tests.
#
#   cluster/local.sh start [WORKERS] [STATE_DIR]   # default: one worker per core, .dask-local
#   sandpic sweep run sweeps/demo.toml --scheduler tcp://127.0.0.1:8786
#   cluster/local.sh stop [STATE_DIR]
#
# Environment: SCHEDULER_PORT (8786), DASHBOARD_PORT (8787), MEMORY_LIMIT per worker
# (default 2GiB), DASK_CONFIG (default: cluster/dask.yaml next to this script).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
command="${1:-}"
state="${3:-.dask-local}"
[ "$command" = stop ] && state="${2:-.dask-local}"
port="${SCHEDULER_PORT:-8786}"
export DASK_CONFIG="${DASK_CONFIG:-$here/dask.yaml}"

case "$command" in
start)
    workers="${2:-$(nproc)}"
    mkdir -p "$state"
    dask scheduler --host 127.0.0.1 --port "$port" \
        --dashboard-address "127.0.0.1:${DASHBOARD_PORT:-8787}" \
        > "$state/scheduler.log" 2>&1 &
    echo $! > "$state/scheduler.pid"
    for i in $(seq 1 "$workers"); do
        dask worker "tcp://127.0.0.1:$port" --host 127.0.0.1 --dashboard-address 127.0.0.1:0 \
            --nthreads 1 --memory-limit "${MEMORY_LIMIT:-2GiB}" --name "local-$i" \
            > "$state/worker-$i.log" 2>&1 &
        echo $! > "$state/worker-$i.pid"
    done
    echo "scheduler tcp://127.0.0.1:$port, $workers workers; logs and pids in $state"
    ;;
stop)
    for pidfile in "$state"/worker-*.pid "$state"/scheduler.pid; do
        [ -f "$pidfile" ] || continue
        kill "$(cat "$pidfile")" 2>/dev/null || true
        rm -f "$pidfile"
    done
    echo "stopped the cluster of $state"
    ;;
*)
    echo "usage: $0 start [WORKERS] [STATE_DIR] | stop [STATE_DIR]" >&2
    exit 2
    ;;
esac
