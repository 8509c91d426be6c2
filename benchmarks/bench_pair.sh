#!/bin/bash
# A run alone, then two of the same run at once (one per core), of the 45,000-grain bench
# scene for each body model on the numba engine, one engine thread each: what a two-worker
# sweep's runs cost against a lone run. Run from the repository root on a quiet machine:
#     benchmarks/bench_pair.sh > benchmarks/results/engines-pair.log
export PYTHONPATH=. NUMBA_NUM_THREADS=1
run() { .venv/bin/python benchmarks/bench_ab.py benchmarks/scenes/bench45.toml "$1" "{\"physics.model\": \"$2\"}"; }
out=$(mktemp -d)
echo "# benchmarks/bench_pair.sh, code $(git rev-parse --short HEAD), $(date -u +%FT%TZ)"
for model in three_layer bcre full; do
  echo "$model alone: $(run "$out/a.h5" "$model")"
  run "$out/b.h5" "$model" > "$out/b.out" &
  run "$out/c.h5" "$model" > "$out/c.out"
  wait
  echo "$model pair: $(cat "$out/b.out") $(cat "$out/c.out")"
done
rm -r "$out"
