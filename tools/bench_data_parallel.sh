#!/usr/bin/env bash
# Data-parallel training's scaling on this machine (docs/TRAINING.md "On several GPUs"): seconds
# a training step on 1 rank and on 2 ranks (mpirun), the CPU backend, casg-small on a synthetic
# BEAT-layout dataset (tools/make_synthetic_beat.py). A step's time is the difference between a
# 25- and a 5-iteration run over 20, so start-up, cache loading and the first validation cancel.
#   bash tools/bench_data_parallel.sh [build/casg] [hours of data, default 0.1]
set -euo pipefail
casg=$(realpath "${1:-build/casg}")
hours=${2:-0.1}
here=$(dirname "$(realpath "$0")")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
ranks="mpirun --allow-run-as-root --oversubscribe -np 2"
/usr/bin/python3 "$here/make_synthetic_beat.py" --hours "$hours" --out "$work/data" > /dev/null
"$casg" data prepare --data "$work/data" --out "$work/cache" --quiet > /dev/null
"$casg" train sem --cache "$work/cache" --out "$work/model" --device cpu --iterations 2 --quiet > /dev/null

# seconds <launcher> <casg arguments>: wall time of one run
seconds() {
  local t0 t1
  t0=$(date +%s.%N)
  $1 "$casg" $2 --quiet --val-every 100000 --checkpoint-every 100000 > "$work/out" 2>&1 || { cat "$work/out"; exit 1; }
  t1=$(date +%s.%N)
  awk "BEGIN { print $t1 - $t0 }"
}
# row <label> <launcher> <global batch> <casg arguments>
row() {
  local a b step
  a=$(seconds "$2" "$4 --iterations 5")
  b=$(seconds "$2" "$4 --iterations 25")
  step=$(awk "BEGIN { print ($b - $a) / 20 }")
  printf "| %-34s | %7.4f | %4d | %6.0f | %s |\n" "$1" "$step" "$3" "$(awk "BEGIN { print $3 / $step }")" \
    "$(grep -o '[0-9.]* MB a step' "$work/out" || echo -)"
}
echo "| $(nproc) CPUs, $hours h of data | s / step | global batch | windows / s | allreduce |"
echo "|---|---:|---:|---:|---|"
for stage in gen sem; do
  if [ $stage = gen ]; then args="train gen --model $work/model --cache $work/cache --device cpu --window 64"
  else args="train sem --out $work/sem --overwrite --cache $work/cache --device cpu"; fi
  row "$stage: 1 rank, --batch 16 -t 1" "" 16 "$args --batch 16 -t 1"
  row "$stage: 1 rank, --batch 16" "" 16 "$args --batch 16"
  row "$stage: 2 ranks x --batch 8" "$ranks" 16 "$args --batch 8"
  row "$stage: 1 rank, --batch 32" "" 32 "$args --batch 32"
  row "$stage: 2 ranks x --batch 16" "$ranks" 32 "$args --batch 16"
done
