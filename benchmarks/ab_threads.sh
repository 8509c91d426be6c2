#!/bin/bash
# Two checkouts side by side on 1 and 2 numba threads, one run after another (keep the
# machine otherwise quiet): fig14 at 400 px under three_layer, three_layer with sleeping
# grains and bcre, and at 250 px under full; OLD on 1 thread, NEW on 1 and 2, OLD on 2.
# Prints each run's JSON line (bench_ab.py) and whether its bytes are OLD's on 1 thread
# (bench_ab.py --same).
#
#   benchmarks/ab_threads.sh OLD NEW OUT   # e.g. /tmp/old . /tmp/ab > benchmarks/results/x.log
set -u
old=$1 new=$2 out=$3
mkdir -p "$out"
here=$(cd "$(dirname "$0")/.." && pwd)
scene=$here/sweeps/scenes/fig14-mountains.toml
run() {  # tree threads name sets
  echo "{\"tree\": \"$1\", \"threads\": $2, \"name\": \"$3\", \"run\": $(NUMBA_NUM_THREADS=$2 PYTHONPATH=$1 python "$here/benchmarks/bench_ab.py" "$scene" "$out/$3.h5" "$4" | tail -1)}"
}
for model in three_layer sleep bcre full; do
  case $model in
    sleep) sets='{"window.width": 400, "physics.model": "three_layer", "physics.sleep": true}' ;;
    full) sets='{"window.width": 250, "physics.model": "full"}' ;;
    *) sets="{\"window.width\": 400, \"physics.model\": \"$model\"}" ;;
  esac
  run "$old" 1 "$model-old-1" "$sets"
  run "$new" 1 "$model-new-1" "$sets"
  run "$new" 2 "$model-new-2" "$sets"
  run "$old" 2 "$model-old-2" "$sets"
  for b in new-1 new-2 old-2; do
    python "$here/benchmarks/bench_ab.py" --same "$out/$model-old-1.h5" "$out/$model-$b.h5"
  done
done
