#!/bin/bash
# The shipped figures at full size under one body model on numba, and fig14 under numba
# full at the same seed, for looking at side by side; wall seconds of each render (start-up
# included) into OUT. Two renders at a time (full's on one core, the others' on the other).
# From the repository root:
#   benchmarks/render_figures.sh MODEL NAME OUT.txt [--set KEY=VALUE ...]
# Pictures: benchmarks/results/figures/<scene>-<NAME>.png and fig14-mountains-full.png.
set -u
usage="usage: render_figures.sh MODEL NAME OUT.txt [--set KEY=VALUE ...]"
model=${1:?$usage}; name=${2:?$usage}; out=${3:?$usage}
shift 3
dir=benchmarks/results/figures; mkdir -p $dir; : > "$out"
S=.venv/bin/sandpic
render() {  # scene model name [--set ...]
  local sc=$1 m=$2 as=$3; shift 3
  local t
  t=$( { /usr/bin/time -f "%e s wall, %U s user, %M KiB" $S render sweeps/scenes/$sc.toml --model $m \
        --set physics.engine=numba "$@" -o $dir/$sc-$as.png -q ; } 2>&1 | tail -1)
  echo "$sc $as: $t" >> "$out"
}
render fig14-mountains full full &
for sc in fig14-mountains fig15-sunset fig16-desert fig17-clouds fig18-patterns; do
  render $sc $model $name "$@"
done
wait
