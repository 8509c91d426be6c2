#!/bin/bash
# Full-size renders of the shipped scenes, heightfield against surface_flow, alternating
# scene by scene (two rounds), then the demo sweep (nine full-size runs, 2 workers) with
# each model: wall seconds, start-up included. Keep the other core quiet. From the
# repository root: benchmarks/bench_fast_renders.sh benchmarks/results/fast_renders.txt [DIR]
# (DIR keeps the pictures and the demo results; a temporary folder by default).
set -u
out=${1:?usage: bench_fast_renders.sh OUT.txt [PICTURES_DIR]}; : > "$out"
pics=${2:-$(mktemp -d)}
S=.venv/bin/sandpic
$S render sweeps/scenes/fig18-patterns.toml --model surface_flow -o $pics/warm.png -q  # fills the numba cache
for rep in 1 2; do
  for sc in fig14-mountains fig15-sunset fig16-desert fig17-clouds fig18-patterns; do
    for m in heightfield surface_flow; do
      t=$( { /usr/bin/time -f %e $S render sweeps/scenes/$sc.toml --model $m -o $pics/render-$sc-$m.png -q ; } 2>&1 | tail -1)
      echo "$rep $sc $m $t" >> "$out"
    done
  done
done
for m in heightfield surface_flow; do
  rm -rf $pics/demo-$m
  if [ $m = surface_flow ]; then
    { cat sweeps/demo.toml; printf '\n[set]\n"physics.model" = "surface_flow"\n'; } > sweeps/demo-surface-flow-tmp.toml
    sweep=sweeps/demo-surface-flow-tmp.toml
  else
    sweep=sweeps/demo.toml
  fi
  t=$( { /usr/bin/time -f %e $S sweep run $sweep --out $pics/demo-$m > /dev/null ; } 2>&1 | tail -1)
  echo "demo $m $t" >> "$out"
done
rm -f sweeps/demo-surface-flow-tmp.toml
