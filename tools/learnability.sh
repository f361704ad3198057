#!/usr/bin/env bash
# The learnability benchmark (issue 30; docs/EVAL.md "Timing score"): synthetic speech whose
# stressed syllables start arm strokes 50 ms later, each phrase's stroke form drawn at random
# (tools/make_synthetic_gestures.py). Trains a casg-small model with the main job's budget and
# settings (tools/demo.sh: 250 SEM and 800 generator iterations, CPU backend) on about 30 minutes
# of it, generates every held-out take and scores it against its recording with `casg eval`;
# prints the timing score (margin) and the speed ratio, the held-out takes' mean beside the
# recording's own. A model that learned when to gesture scores near the recording's timing; one
# that also kept the strokes' size has a speed ratio near 1.
#
#   tools/learnability.sh [LABEL]          writes build/learnability/LABEL/ (default: default)
#
# Environment: TAKES (30) and TAKE_SECONDS (60) size the training set, HELD_OUT (4) the held-out
# takes (as long); SEED (1) seeds the data, both trainings and generation; SEM_ITERATIONS (250),
# GEN_ITERATIONS (800); GEN_OPTIONS, extra `train gen` options (e.g. "--head mdn");
# GENERATE_OPTIONS, extra `generate` options (e.g. "--temperature 1"); MODEL, a model trained
# before (e.g. build/learnability/default/model) to generate with instead of training one;
# CASG (./build/casg).
set -euo pipefail
cd "$(dirname "$0")/.."
label=${1:-default}
[[ $label =~ ^[A-Za-z0-9._-]+$ ]] || { echo "learnability.sh: label '$label': letters, digits, . _ - only" >&2; exit 2; }
casg=${CASG:-./build/casg}
takes=${TAKES:-30} seconds=${TAKE_SECONDS:-60} held=${HELD_OUT:-4} seed=${SEED:-1}
out=build/learnability/$label
# Shared by the runs of the same data (and the same generator).
data=build/learnability/data-$takes-$seconds-$held-$seed-$(sha1sum tools/make_synthetic_gestures.py | cut -c1-8)
start=$(date +%s)
mkdir -p "$out"
if [ ! -f "$data/cache/index.json" ]; then
  rm -rf "$data"
  /usr/bin/python3 tools/make_synthetic_gestures.py --out "$data/train" --takes "$takes" \
    --seconds "$seconds" --seed "$seed"
  # Held-out takes from another seed: speech and strokes the model never saw.
  /usr/bin/python3 tools/make_synthetic_gestures.py --out "$data/held_out" --takes "$held" \
    --seconds "$seconds" --seed "$((seed + 1000))"
  # The same held-out speech with other stroke forms and sway at the same times: the score of a
  # model that times every stroke right and samples its form.
  /usr/bin/python3 tools/make_synthetic_gestures.py --out "$data/other_forms" --takes "$held" \
    --seconds "$seconds" --seed "$((seed + 1000))" --form-seed 1
  "$casg" data prepare --data "$data/train" --out "$data/cache" --val-seconds 5 --quiet
fi
model=${MODEL:-$out/model}
if [ -z "${MODEL:-}" ]; then
  rm -rf "$model"
  "$casg" train sem --cache "$data/cache" --out "$model" --device cpu --iterations "${SEM_ITERATIONS:-250}" \
    --batch 32 --val-every 50 --seed "$seed" --quiet
  # shellcheck disable=SC2086  # the options are words
  "$casg" train gen --cache "$data/cache" --model "$model" --device cpu --iterations "${GEN_ITERATIONS:-800}" \
    --batch 16 --window 64 --val-every 50 --seed "$seed" --quiet ${GEN_OPTIONS:-} | tee "$out/train.txt"
fi
list=$out/eval.list
: > "$list"
for wav in "$data"/held_out/*.wav; do
  name=$(basename "$wav" .wav)
  # shellcheck disable=SC2086
  "$casg" generate --model "$model" --audio "$wav" --out "$out/$name.bvh" --seed "$seed" \
    ${GENERATE_OPTIONS:-} > /dev/null
  echo "$wav $out/$name.bvh ${wav%.wav}.bvh" >> "$list"
done
"$casg" eval --list "$list" --json "$out/eval.json" > "$out/eval.txt"
for wav in "$data"/held_out/*.wav; do
  echo "$wav $data/other_forms/$(basename "$wav" .wav).bvh ${wav%.wav}.bvh"
done > "$out/other_forms.list"
"$casg" eval --list "$out/other_forms.list" --json "$out/other_forms.json" > /dev/null
/usr/bin/python3 - "$out/eval.json" "$out/other_forms.json" "$label" "$(($(date +%s) - start))" <<'PY' | tee "$out/summary.md"
import json, statistics, sys
def column(clips, role, key):
    return [c["timing"][role]["margin"] if key == "timing" else
            c["stats"][role]["speed_cm_s"] / c["stats"]["reference"]["speed_cm_s"] for c in clips]
def cell(xs, sign="+"):
    return f"{statistics.mean(xs):{sign}.2f} ± {statistics.pstdev(xs):.2f}"
generated, other = (json.load(open(p))["clips"] for p in sys.argv[1:3])
print(f"{len(generated)} held-out takes, run '{sys.argv[3]}', {sys.argv[4]} s\n")
print("| motion | timing score | speed (× recording's) |\n|---|---|---|")
for clips, role, name in ((generated, "reference", "the recording"),
                          (other, "generated", "the right times, other forms"),
                          (generated, "generated", sys.argv[3])):
    print(f"| {name} | {cell(column(clips, role, 'timing'))} | {cell(column(clips, role, 'speed'), '')} |")
PY
